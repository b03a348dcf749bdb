// SPDX-License-Identifier: GPL-2.0-or-later
#include <QApplication>
#include <QSurfaceFormat>
#include <QTimer>

#include <vtkGenericOpenGLRenderWindow.h>

#include "app/cli.h"
#include "app/main_window.h"

int main(int argc, char** argv) {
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
    if (!gui.caseFolder.empty()) w.openCase(QString::fromStdString(gui.caseFolder));
    if (!gui.screenshot.empty()) {
        QTimer::singleShot(1500, &w, [&] {
            const bool ok = w.saveScreenshot(QString::fromStdString(gui.screenshot));
            QApplication::exit(ok ? 0 : 1);
        });
    }
    return QApplication::exec();
}
