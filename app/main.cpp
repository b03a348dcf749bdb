// SPDX-License-Identifier: GPL-2.0-or-later
#include <QApplication>
#include <QSurfaceFormat>
#include <QTimer>

#include <vtkGenericOpenGLRenderWindow.h>

#include "app/cli.h"
#include "app/main_window.h"
#include "app/simulation_widget.h"
#include "simulation/drill/trajectory.h"

#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
    // Started by the portable package's launcher: it put the package's lib/ on LD_LIBRARY_PATH
    // (the loader has read it by now). Programs we start (the web browser for a report) get the
    // caller's value back, so that they do not load our copies of Qt and its family.
    if (const char* caller = std::getenv("TREPHINE_CALLER_LD_LIBRARY_PATH")) {
        if (*caller) setenv("LD_LIBRARY_PATH", caller, 1);
        else unsetenv("LD_LIBRARY_PATH");
        unsetenv("TREPHINE_CALLER_LD_LIBRARY_PATH");
    }
    trephine::app::GuiRequest gui;
    const int rc = trephine::app::runCli(argc, argv, gui);
    if (rc >= 0) return rc;

    // VTK needs a 3.2 core-profile context (OpenGL 4.5 on Mesa llvmpipe is fine).
    QSurfaceFormat fmt;
    fmt.setRenderableType(QSurfaceFormat::OpenGL);
    fmt.setVersion(3, 2);
    fmt.setProfile(QSurfaceFormat::CoreProfile);
    fmt.setDepthBufferSize(24);
    fmt.setStencilBufferSize(8);
    QSurfaceFormat::setDefaultFormat(fmt);
    QApplication qapp(argc, argv);
    QApplication::setApplicationName("Trephine");
    QApplication::setApplicationVersion(TREPHINE_VERSION);

    trephine::app::MainWindow w;
    w.show();
    using Answer = trephine::app::MainWindow::UnfinishedAnswer;
    w.setUnfinishedAnswer(gui.unfinished == "resume" ? Answer::Resume : gui.unfinished == "set-aside" ? Answer::SetAside : Answer::Ask);
    w.simulationWidget()->setPrintSessionClock(gui.printSessionClock);
    w.simulationWidget()->setPrintFrameTimes(gui.printFrameTimes);
    w.simulationWidget()->setBrainRegionRadius(gui.femRadiusMm);
    if (!gui.caseFolder.empty() && w.openCase(QString::fromStdString(gui.caseFolder))) {
        if (w.resumedAt() >= 0 && gui.printSessionClock) {
            const auto* s = w.simulationWidget()->session();
            std::printf("resumed %.3f removed %.3f\n", w.resumedAt(), s ? s->drill().stats().removedMm3 : 0.0);
            std::fflush(stdout);
        }
        if (gui.simulate && w.resumedAt() < 0) {
            try {
                if (!gui.script.empty()) w.simulationWidget()->setScript(trephine::drill::readTrajectoryCsv(gui.script));
            } catch (const std::exception& e) {
                std::fprintf(stderr, "trephine: error: %s\n", e.what());
                return 1;
            }
            if (!w.startSimulation()) return 1;
        }
    } else if (!gui.caseFolder.empty() && gui.simulate)
        return 1; // openCase said why
    if (!gui.screenshot.empty()) {
        QTimer::singleShot(int(gui.screenshotAfterS * 1000), &w, [&] {
            const bool ok = w.saveScreenshot(QString::fromStdString(gui.screenshot));
            QApplication::exit(ok ? 0 : 1);
        });
    }
    return QApplication::exec();
}
