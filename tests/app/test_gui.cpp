// SPDX-License-Identifier: GPL-2.0-or-later
// The real main window under Xvfb: modes, the four panes, VTK rendering inside Qt6, event
// forwarding to VTK's interactor, error dialogs and screenshots.
#include <QApplication>
#include <QDir>
#include <QAbstractButton>
#include <QMessageBox>
#include <QMouseEvent>
#include <QSurfaceFormat>
#include <QTemporaryDir>
#include <QLabel>
#include <QRegularExpression>
#include <QFile>

#include <filesystem>
#include <chrono>
#include <thread>
#include <random>
#include <mutex>
#include <map>
#include <atomic>
#include <QTest>
#include <QWheelEvent>
#include <QDialog>
#include <QComboBox>
#include <QMenu>
#include <QMenuBar>
#include <QTimer>

#include <vtkCamera.h>
#include <vtkRenderer.h>

#include "planning/brain/risk_structures.h"
#include "app/clearance_plot.h"
#include "app/burr_menu.h"
#include "app/main_window.h"
#include "app/quality_control.h"
#include <QSlider>
#include "app/report_view.h"
#include "app/training/history.h"
#include "app/simulation.h"
#include "app/simulation_widget.h"
#include "app/unfinished_session.h"
#include "app/session/craniotomy_setup.h"
#include "simulation/brain/brain_sim.h"
#include "simulation/drill/trajectory.h"
#include "stylefx/io/library_io.h"
#include "stylefx/ui/designer_widget.h"
#include "viewer/core/brain_layer.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/scenes.h"
#include "tests/support/fake_hid.h"
#include "tests/support/test_data.h"
#include "viewer/qt/vtk_view_widget.h"

using trephine::app::MainWindow;
using trephine::app::Mode;
namespace plan = trephine::plan;

namespace {
/// Fraction of pixels brighter than `lum` (0..255).
double brightFraction(const QImage& im, int lum) {
    if (im.isNull()) return 0;
    int n = 0;
    for (int y = 0; y < im.height(); ++y)
        for (int x = 0; x < im.width(); ++x) n += qGray(im.pixel(x, y)) > lum ? 1 : 0;
    return double(n) / (im.width() * im.height());
}
/// A left click (press and release) at widget position p.
void click(QWidget* w, QPoint p) {
    QMouseEvent press(QEvent::MouseButtonPress, p, w->mapToGlobal(p), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
    QApplication::sendEvent(w, &press);
    QMouseEvent rel(QEvent::MouseButtonRelease, p, w->mapToGlobal(p), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
    QApplication::sendEvent(w, &rel);
}
} // namespace

class TestGui : public QObject {
    Q_OBJECT
  private slots:
    void initTestCase() {
        m_case = QString::fromStdString(trephine::test::defaultCaseDir());
        QVERIFY2(!m_case.isEmpty(), "TREPHINE_TEST_CASE must name the default case (ctest fixture)");
        m_window = std::make_unique<MainWindow>();
        m_window->resize(900, 700);
        m_window->show();
        QVERIFY(QTest::qWaitForWindowExposed(m_window.get()));
    }

    void startsWithThreeModes() {
        QCOMPARE(m_window->modeNames(), QStringList({"Planning", "Simulation", "Style designer"}));
        QCOMPARE(int(m_window->mode()), int(Mode::Planning));
        m_window->setMode(Mode::StyleDesigner);
        QCOMPARE(int(m_window->mode()), int(Mode::StyleDesigner));
        m_window->setMode(Mode::Simulation);
        QCOMPARE(int(m_window->mode()), int(Mode::Simulation));
        m_window->setMode(Mode::Planning);
    }

    void threeDViewRendersTheCase() {
        QVERIFY(m_window->openCase(m_case));
        QVERIFY(m_window->ct() != nullptr);
        auto* v = m_window->view3d();
        QTRY_VERIFY_WITH_TIMEOUT(v->renderCount() > 0, 30000);
        const QImage img = v->grabFramebuffer();
        QVERIFY(!img.isNull());
        QCOMPARE(img.size(), v->deviceSize());
        img.save(QDir::temp().filePath("trephine-test-gui-3d.png"));
        const double bright = brightFraction(img, 90);
        QVERIFY2(bright > 0.10, qPrintable(QString("3D view bright fraction %1").arg(bright)));
        // The slice panes render the CT too.
        for (int i = 0; i < 3; ++i) {
            const QImage s = m_window->sliceView(i)->grabFramebuffer();
            QVERIFY2(brightFraction(s, 40) > 0.05, qPrintable(QString("slice pane %1 is empty").arg(i)));
        }
    }

    void mouseDragRotatesAndWheelZooms() {
        auto* v = m_window->view3d();
        vtkCamera* cam = v->renderer()->GetActiveCamera();
        double p0[3], p1[3];
        cam->GetPosition(p0);
        const QPoint a(v->width() / 2, v->height() / 2), b = a + QPoint(60, 10);
        QMouseEvent press(QEvent::MouseButtonPress, a, v->mapToGlobal(a), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(v, &press);
        QMouseEvent move(QEvent::MouseMove, b, v->mapToGlobal(b), Qt::NoButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(v, &move);
        QMouseEvent release(QEvent::MouseButtonRelease, b, v->mapToGlobal(b), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
        QApplication::sendEvent(v, &release);
        cam->GetPosition(p1);
        const double moved = std::hypot(p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]);
        QVERIFY2(moved > 1.0, qPrintable(QString("camera moved %1 mm after a drag").arg(moved)));

        const double d0 = cam->GetDistance();
        QWheelEvent wheel(QPointF(a), QPointF(v->mapToGlobal(a)), QPoint(), QPoint(0, 120), Qt::NoButton, Qt::NoModifier,
                          Qt::NoScrollPhase, false);
        QApplication::sendEvent(v, &wheel);
        QVERIFY2(cam->GetDistance() < d0, "wheel forward zooms in");
    }

    void badFileShowsADialogAndKeepsTheCase() {
        const QString bad = "/nonexistent/scan.nii.gz";
        QVERIFY(!m_window->openCt(bad));
        QVERIFY(m_window->lastError().contains(bad));
        QVERIFY(m_window->lastError().contains("not found"));
        auto* box = m_window->findChild<QMessageBox*>("errorDialog");
        QVERIFY(box != nullptr);
        QVERIFY(box->isVisible());
        QVERIFY(box->text().contains(bad));
        box->accept();
        QVERIFY(m_window->ct() != nullptr); // the loaded case stays
        QVERIFY(!m_window->openCase("/nonexistent/case"));
        if (auto* b = m_window->findChild<QMessageBox*>("errorDialog")) b->accept();
    }

    void screenshotIsWritten() {
        QTemporaryDir dir;
        const QString f = dir.filePath("shot.png");
        QVERIFY(m_window->saveScreenshot(f));
        QImage img(f);
        QVERIFY(!img.isNull());
        QVERIFY(img.width() >= 800);
        QVERIFY(brightFraction(img, 90) > 0.03);
        QVERIFY(!m_window->saveScreenshot("/nonexistent-dir/shot.png"));
        if (auto* b = m_window->findChild<QMessageBox*>("errorDialog")) b->accept();
    }

    void brainVolumeIsDrawnByTheTetrahedralRayCaster() {
        QVERIFY(m_window->openCase(m_case));
        auto* v = m_window->view3d();
        const int before = v->renderCount();
        QVERIFY2(m_window->showBrainVolume(true), qPrintable(m_window->lastError()));
        QTRY_VERIFY_WITH_TIMEOUT(v->renderCount() > before, 30000);
        QTRY_VERIFY_WITH_TIMEOUT(m_window->brainLayer()->lastFrame().pixelsTraced > 0, 30000);
        const QImage img = v->grabFramebuffer();
        img.save(QDir::temp().filePath("trephine-test-gui-brain.png"));
        // The brain shows through the cut: rose pixels (red well above blue) in the pane.
        int rose = 0;
        for (int y = 0; y < img.height(); y += 2)
            for (int x = 0; x < img.width(); x += 2) {
                const QColor c = img.pixelColor(x, y);
                rose += c.red() > c.blue() + 30 && c.red() > 90;
            }
        const double frac = double(rose) / (double(img.width() / 2) * double(img.height() / 2));
        QVERIFY2(frac > 0.05, qPrintable(QString("rose fraction %1").arg(frac)));
        QVERIFY(m_window->brainLayer()->lastFrame().pixelsSkipped > 0); // the skull hides part of it
        QVERIFY(m_window->showBrainVolume(false));
        QVERIFY(m_window->brainLayer() == nullptr);
    }

    void planningPlacesTargetAndEntryByClicksAndUndoes() {
        // A fresh copy of the default case folder so the autosaved plan does not leak into others.
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        std::filesystem::remove(std::filesystem::path(folder.toStdString()) / "plan.json");
        QVERIFY(m_window->openCase(folder));
        QVERIFY(m_window->planDocument().plan().trajectories.empty());
        auto* axial = m_window->sliceView(0);
        auto* coronal = m_window->sliceView(2);
        QTRY_VERIFY_WITH_TIMEOUT(axial->renderCount() > 0 && coronal->renderCount() > 0, 30000);
        // Target: a click right of centre in the axial pane (patient left, LPS +x).
        m_window->setPlacing(trephine::app::Placing::Target);
        const QPoint ta(axial->width() / 2 + 30, axial->height() / 2 - 10);
        click(axial, ta);
        const auto& p1 = m_window->planDocument().plan();
        QCOMPARE(int(p1.trajectories.size()), 1);
        QVERIFY(p1.trajectories[0].target.has_value());
        const glm::dvec3 target = *p1.trajectories[0].target;
        QVERIFY2(target.x > 5.0, qPrintable(QString("target x %1 (screen right = patient left)").arg(target.x)));
        // The linked crosshair: the sagittal and coronal slices now pass through the target.
        QVERIFY(std::abs(m_window->sliceScene(1).cursor().x - target.x) < 1e-6);
        QVERIFY(std::abs(m_window->sliceScene(2).cursor().y - target.y) < 1e-6);
        QCOMPARE(int(m_window->placing()), int(trephine::app::Placing::Entry)); // target first, then the entry
        // Entry: high up in the coronal pane (superior), same side.
        // (35 mm above and 12 mm lateral to the target, mapped through the coronal pane's transform)
        const glm::dvec3 ed = m_window->sliceScene(2).patientToDisplay(target + glm::dvec3(12.0, 0.0, 35.0));
        const double dpr = coronal->devicePixelRatioF();
        const QPoint en(int(ed.x / dpr), int((coronal->deviceSize().height() - ed.y) / dpr));
        click(coronal, en);
        const plan::Trajectory t = m_window->planDocument().plan().trajectories[0];
        QVERIFY(t.complete());
        QVERIFY2(t.entry->z > target.z + 20.0, "the entry is superior to the target");
        QVERIFY(t.lengthMm() > 20.0);
        // Autosaved to the case folder, exactly.
        const std::string saved = (std::filesystem::path(folder.toStdString()) / "plan.json").string();
        QVERIFY(plan::loadPlan(saved) == m_window->planDocument().plan());
        // The trajectory is drawn: cyan pixels in the coronal pane.
        QTRY_VERIFY_WITH_TIMEOUT(coronal->renderCount() > 2, 30000);
        const QImage img = coronal->grabFramebuffer();
        img.save(QDir::temp().filePath("trephine-test-gui-plan-coronal.png"));
        int cyan = 0;
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x) {
                const QColor c = img.pixelColor(x, y);
                cyan += c.blue() > 180 && c.green() > 180 && c.red() < 140;
            }
        QVERIFY2(cyan > 15, qPrintable(QString("cyan pixels %1").arg(cyan)));
        // The along-trajectory view renders.
        QTRY_VERIFY_WITH_TIMEOUT(m_window->trajectoryView()->renderCount() > 0, 30000);
        // Undo twice: back to no points; redo restores the entry.
        m_window->undo();
        QVERIFY(!m_window->planDocument().plan().trajectories[0].entry.has_value());
        m_window->undo();
        QVERIFY(m_window->planDocument().plan().trajectories.empty() || !m_window->planDocument().plan().trajectories[0].target);
        m_window->redo();
        m_window->redo();
        QVERIFY(m_window->planDocument().plan().trajectories[0] == t);
        // Markups out, a bad plan in (the open plan stays), and the hand-over to Simulation.
        QVERIFY(m_window->exportMarkups(dir.filePath("plan.mrk.json")));
        QVERIFY(plan::importMarkups(dir.filePath("plan.mrk.json").toStdString()).trajectories[0].entry == t.entry);
        {
            QFile bad(dir.filePath("bad.json"));
            QVERIFY(bad.open(QIODevice::WriteOnly));
            bad.write("{ nope");
        }
        QVERIFY(!m_window->openPlan(dir.filePath("bad.json")));
        QVERIFY(m_window->lastError().contains("bad.json"));
        if (auto* b = m_window->findChild<QMessageBox*>("errorDialog")) b->accept();
        QVERIFY(m_window->planDocument().plan().trajectories[0] == t);
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-plan.png"));
        QVERIFY(m_window->startSimulation());
        QCOMPARE(int(m_window->mode()), int(Mode::Simulation));
        QVERIFY(m_window->simulationTrajectory().has_value());
        QVERIFY(*m_window->simulationTrajectory() == t);
        {
            // The craniotomy trainer: aim at the skull in the middle of the view, press 2 mm in
            // with the drill on; bone goes, the session report lands in the case folder.
            trephine::app::SimulationWidget* sim = m_window->simulationWidget();
            QVERIFY(sim && sim->running());
            QTRY_VERIFY_WITH_TIMEOUT(sim->view()->renderCount() > 0, 30000);
            const QSize vs = sim->view()->size() * sim->view()->devicePixelRatioF();
            bool aimed = false;
            for (int dy = 0; dy < 60 && !aimed; dy += 6) aimed = sim->aimAt(vs.width() / 2, vs.height() / 2 + dy, 2.0);
            QVERIFY2(aimed, "the middle of the simulation view shows bone");
            sim->view()->grabFramebuffer().save(QDir::temp().filePath("trephine-test-gui-sim-start.png"));
            sim->setDrillOn(true);
            QTRY_VERIFY_WITH_TIMEOUT(sim->boneRemovedMm3() > 1.0, 20000);
            QVERIFY(sim->overlayText().contains("drill ON"));
            sim->setBurr(1);
            QVERIFY(sim->overlayText().contains("mm"));
            QTest::qWait(300);
            sim->view()->grabFramebuffer().save(QDir::temp().filePath("trephine-test-gui-sim-drilled.png"));
            // The burr menu (Fig. 5.5): Tab opens it on the current burr, the wheel turns it, Enter takes it.
            auto key = [&](int k) {
                QKeyEvent e(QEvent::KeyPress, k, Qt::NoModifier);
                QApplication::sendEvent(sim->view(), &e);
            };
            key(Qt::Key_Tab);
            QVERIFY(sim->burrMenu()->isOpen());
            QCOMPARE(sim->burrMenu()->selected(), 1);
            const QPoint mid(sim->view()->width() / 2, sim->view()->height() / 2);
            for (int i = 0; i < 2; ++i) {
                QWheelEvent w(QPointF(mid), QPointF(sim->view()->mapToGlobal(mid)), QPoint(), QPoint(0, -120), Qt::NoButton,
                              Qt::NoModifier, Qt::NoScrollPhase, false);
                QApplication::sendEvent(sim->view(), &w);
            }
            QCOMPARE(sim->burrMenu()->selected(), 3);
            sim->view()->grabFramebuffer().save(QDir::temp().filePath("trephine-test-gui-sim-menu.png"));
            m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-sim-menu-window.png"));
            key(Qt::Key_Return);
            QVERIFY(!sim->burrMenu()->isOpen());
            QCOMPARE(int(sim->burr()), 3);
            key(Qt::Key_Tab);
            key(Qt::Key_Right);
            key(Qt::Key_Escape); // Esc keeps the old burr
            QVERIFY(!sim->burrMenu()->isOpen());
            QCOMPARE(int(sim->burr()), 3);
            // A 2 mm groove does not free the flap: F says so and removes nothing (the drill is
            // off first; the overlay's total settles within a few frames).
            sim->setDrillOn(false);
            QTest::qWait(300);
            const double removed = sim->boneRemovedMm3();
            key(Qt::Key_F);
            QTRY_VERIFY_WITH_TIMEOUT(sim->overlayText().contains("still attached"), 5000);
            QTest::qWait(200);
            QVERIFY2(sim->boneRemovedMm3() < removed + 0.01,
                     qPrintable(QString("%1 mm³ before the lift attempt, %2 after").arg(removed).arg(sim->boneRemovedMm3())));
            // Skin translucent over the bone, and hidden again.
            key(Qt::Key_K);
            QVERIFY(sim->skinVisible());
            QTest::qWait(200);
            sim->view()->grabFramebuffer().save(QDir::temp().filePath("trephine-test-gui-sim-skin.png"));
            key(Qt::Key_K);
            QVERIFY(!sim->skinVisible());
            const trephine::drill::SessionReport r = sim->finish();
            QVERIFY(!sim->running());
            QVERIFY(r.boneRemovedMm3 > 1.0);
            QVERIFY(r.hasPlan);
            QVERIFY(r.ticks > 100);
            QVERIFY(!r.flapLifted);
            QFile rep(QDir(folder).filePath("session_report.json"));
            QVERIFY(rep.open(QIODevice::ReadOnly));
            QVERIFY(rep.readAll().contains("bone_removed_mm3"));

            // The same session with a SpaceMouse (a scripted HID bus): it is chosen over the mouse,
            // its cap moves the burr, the right button holds the menu open and the twist turns it.
            auto bus = std::make_shared<trephine::testing_support::FakeBus>();
            bus->devices = {trephine::testing_support::kSpaceMouse};
            sim->setHidBackend(std::make_unique<trephine::testing_support::FakeBackend>(bus));
            const trephine::app::CraniotomySetup setup = trephine::app::makeCraniotomySetup(*m_window->ct(), folder.toStdString(), &t, true);
            sim->start(setup, QDir(folder).filePath("session_report_spacemouse.json").toStdString());
            QVERIFY(sim->deviceName().contains("SpaceMouse Compact"));
            QTRY_VERIFY_WITH_TIMEOUT(sim->overlayText().contains("using SpaceMouse Compact"), 5000);
            bus->push({3, 2, 0}); // right button down
            QTRY_VERIFY_WITH_TIMEOUT(sim->burrMenu()->isOpen(), 5000);
            const int first = sim->burrMenu()->selected();
            bus->push(trephine::testing_support::sixAxis(0, 0, 0, 0, 0, 350)); // twist
            QTRY_VERIFY_WITH_TIMEOUT(sim->burrMenu()->selected() != first, 5000);
            bus->push(trephine::testing_support::sixAxis(0, 0, 0, 0, 0, 0));
            QTest::qWait(100);
            const int chosen = sim->burrMenu()->selected();
            bus->push({3, 0, 0}); // released: taken
            QTRY_VERIFY_WITH_TIMEOUT(!sim->burrMenu()->isOpen(), 5000);
            QCOMPARE(int(sim->burr()), chosen);
            {
                std::lock_guard<std::mutex> l(bus->m);
                bus->unplugged = true;
            }
            QTRY_VERIFY_WITH_TIMEOUT(sim->overlayText().contains("PAUSED"), 5000);
            QVERIFY(sim->overlayText().contains("unplugged"));
            sim->finish();

            // A recording drives the tool first (a demo, a teacher's recording), then the mouse
            // takes over where it left the tool: 2 s of a shallow groove, then the pointer aims.
            sim->setHidBackend(nullptr);
            sim->setScript(trephine::drill::makeCraniotomyTrajectory(setup.entry, setup.outward, 0.5 * setup.flap.radiusMm, 1.5, 2.0));
            sim->start(setup, QDir(folder).filePath("session_report_script.json").toStdString());
            QVERIFY(sim->scriptRunning());
            QVERIFY(sim->deviceName().contains("mouse"));
            QTRY_VERIFY_WITH_TIMEOUT(!sim->scriptRunning(), 60000);
            QTRY_VERIFY_WITH_TIMEOUT(sim->boneRemovedMm3() > 0.5, 20000);
            QCOMPARE(sim->pressMm(), 0.0); // the mouse starts at the surface
            {
                QMouseEvent mv(QEvent::MouseMove, QPointF(mid), sim->view()->mapToGlobal(QPointF(mid)), Qt::NoButton, Qt::NoButton, Qt::NoModifier);
                QApplication::sendEvent(sim->view(), &mv);
            }
            QVERIFY2(sim->lastAim().has_value(), "after the script the pointer aims the burr");
            const trephine::drill::SessionReport rs = sim->finish();
            sim->setScript(std::nullopt);
            QVERIFY2(rs.boneRemovedMm3 > 0.5, qPrintable(QString("%1 mm³ removed by the script").arg(rs.boneRemovedMm3)));
        }
        m_window->setMode(Mode::Planning);
        // Reopening the case restores the plan exactly.
        QVERIFY(m_window->openCase(folder));
        QVERIFY(m_window->planDocument().plan().trajectories.size() == 1);
        QVERIFY(m_window->planDocument().plan().trajectories[0] == t);
        QVERIFY(m_window->openCase(m_case)); // leave the shared case open for the other tests
    }

    void monkeyRandomInputInEveryMode() {
        // Random but reproducible input (seed 20261218): keys, clicks, drags and wheel turns on
        // whatever widget lies under a random point, menu actions, mode switches and window
        // resizes, on a copy of the default case, for TREPHINE_MONKEY_SECONDS (default 60; the
        // full tier runs 300). The app must not crash nor hang (a watchdog aborts with the last
        // events when no event completes for 120 s), and the plan and style files it writes must
        // load afterwards. Blocking dialogs (file and colour pickers) are closed by a timer, as a
        // user cancelling them.
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        QVERIFY(m_window->openCase(folder));
        const double budget = qEnvironmentVariableIsSet("TREPHINE_MONKEY_SECONDS") ? qEnvironmentVariable("TREPHINE_MONKEY_SECONDS").toDouble() : 60.0;
        std::mt19937 rng(20261218u);
        auto uni = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
        std::vector<QAction*> actions;
        for (QAction* a : m_window->menuBar()->actions())
            if (a->menu())
                for (QAction* b : a->menu()->actions()) {
                    const QString t = b->text();
                    if (b->isSeparator() || b->menu() || t.contains("…") || t.contains("...") || t.contains("Quit") || t.contains("E&xit") ||
                        t.contains("Exit"))
                        continue; // file pickers block; quitting ends the test
                    actions.push_back(b);
                }
        QVERIFY(actions.size() > 10);
        QTimer closer;
        QObject::connect(&closer, &QTimer::timeout, [] {
            if (QWidget* m = QApplication::activeModalWidget())
                if (auto* d = qobject_cast<QDialog*>(m)) d->reject();
            for (QWidget* w : QApplication::topLevelWidgets())
                if (auto* b = qobject_cast<QMessageBox*>(w); b && b->isVisible()) b->close();
        });
        closer.start(300);
        std::atomic<long long> done{0};
        std::atomic<bool> finished{false};
        std::string last[8];
        std::mutex lastMutex;
        std::thread watchdog([&] {
            long long seen = -1;
            auto since = std::chrono::steady_clock::now();
            while (!finished.load()) {
                std::this_thread::sleep_for(std::chrono::milliseconds(500));
                const long long d = done.load();
                if (d != seen) seen = d, since = std::chrono::steady_clock::now();
                else if (std::chrono::steady_clock::now() - since > std::chrono::seconds(120)) {
                    std::lock_guard<std::mutex> lock(lastMutex);
                    std::fprintf(stderr, "monkey: no event completed for 120 s (a hang); the last events:\n");
                    for (const std::string& e : last) std::fprintf(stderr, "  %s\n", e.c_str());
                    std::abort();
                }
            }
        });
        const int keys[] = {Qt::Key_T, Qt::Key_E, Qt::Key_Escape, Qt::Key_Tab, Qt::Key_Space, Qt::Key_Home, Qt::Key_Left, Qt::Key_Right,
                            Qt::Key_Up, Qt::Key_Down, Qt::Key_F, Qt::Key_R, Qt::Key_End, Qt::Key_S, Qt::Key_Plus, Qt::Key_Minus, Qt::Key_Z,
                            Qt::Key_Return, Qt::Key_Delete, Qt::Key_1, Qt::Key_3};
        std::map<std::string, int> kinds;
        const auto t0 = std::chrono::steady_clock::now();
        long long n = 0;
        // At least kMinEvents whatever the machine's speed (a loaded CI machine draws a software
        // frame in seconds): the budget is a duration, the events are what the test is about.
        constexpr long long kMinEvents = 80;
        auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
        while ((elapsed() < budget || n < kMinEvents) && elapsed() < budget + 180.0) { // within Qt's 300 s per test function
            const int kind = uni(0, 99);
            std::string what;
            const QPoint at(uni(0, std::max(1, m_window->width() - 1)), uni(0, std::max(1, m_window->height() - 1)));
            QWidget* w = m_window->childAt(at);
            if (!w) w = m_window.get();
            const QPoint local = w->mapFrom(m_window.get(), at);
            if (kind < 25) { // a key
                const int k = keys[uni(0, int(std::size(keys)) - 1)];
                const Qt::KeyboardModifiers mod = uni(0, 9) == 0 ? Qt::ControlModifier : Qt::NoModifier;
                what = "key " + std::to_string(k) + (mod ? " with Ctrl" : "") + " on " + w->metaObject()->className();
                QTest::keyClick(w, Qt::Key(k), mod);
            } else if (kind < 50) { // a click
                what = "click at " + std::to_string(local.x()) + "," + std::to_string(local.y()) + " on " + w->metaObject()->className();
                QTest::mouseClick(w, uni(0, 4) == 0 ? Qt::RightButton : Qt::LeftButton, Qt::NoModifier, local);
            } else if (kind < 65) { // a drag
                const QPoint to = local + QPoint(uni(-80, 80), uni(-80, 80));
                what = "drag on " + std::string(w->metaObject()->className());
                QTest::mousePress(w, Qt::LeftButton, Qt::NoModifier, local);
                QMouseEvent mv(QEvent::MouseMove, QPointF(to), w->mapToGlobal(QPointF(to)), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
                QApplication::sendEvent(w, &mv);
                QTest::mouseRelease(w, Qt::LeftButton, Qt::NoModifier, to);
            } else if (kind < 78) { // wheel notches
                const int notches = uni(-3, 3);
                what = "wheel " + std::to_string(notches) + " on " + w->metaObject()->className();
                QWheelEvent we(QPointF(local), w->mapToGlobal(QPointF(local)), QPoint(), QPoint(0, 120 * notches), Qt::NoButton, Qt::NoModifier,
                               Qt::NoScrollPhase, false);
                QApplication::sendEvent(w, &we);
            } else if (kind < 90) { // a menu action
                QAction* a = actions[std::size_t(uni(0, int(actions.size()) - 1))];
                what = "menu " + a->text().toStdString();
                if (a->isEnabled()) a->trigger();
            } else if (kind < 96) { // a mode
                const int m = uni(0, 2);
                what = "mode " + std::to_string(m);
                m_window->setMode(Mode(m));
            } else { // a resize
                const QSize sz(uni(700, 1500), uni(500, 1100));
                what = "resize " + std::to_string(sz.width()) + "x" + std::to_string(sz.height());
                m_window->resize(sz);
            }
            {
                std::lock_guard<std::mutex> lock(lastMutex);
                for (int i = 7; i > 0; --i) last[i] = last[i - 1];
                last[0] = what;
            }
            ++kinds[what.substr(0, what.find(' '))];
            QApplication::processEvents(QEventLoop::AllEvents, 50);
            done.fetch_add(1);
            ++n;
        }
        finished.store(true);
        watchdog.join();
        closer.stop();
        m_window->setMode(Mode::Planning);
        QApplication::processEvents();
        qInfo("monkey: %lld events in %.0f s (keys %d, clicks %d, drags %d, wheels %d, menus %d, modes %d, resizes %d)", n, elapsed(), kinds["key"],
              kinds["click"], kinds["drag"], kinds["wheel"], kinds["menu"], kinds["mode"], kinds["resize"]);
        QVERIFY2(n >= kMinEvents, qPrintable(QString("only %1 events in %2 s").arg(n).arg(elapsed(), 0, 'f', 0)));
        // What it wrote loads: the plan (autosaved after every edit) and a style library saved now.
        const std::string planPath = m_window->planDocument().autosavePath();
        if (std::filesystem::exists(planPath)) {
            try {
                (void)plan::loadPlan(planPath);
            } catch (const std::exception& e) {
                QFAIL(qPrintable(QString("the plan the monkey left does not load: %1").arg(e.what())));
            }
        }
        const QString styles = dir.filePath("styles.json");
        QVERIFY(m_window->styleDesigner()->saveAs(styles));
        QVERIFY(m_window->styleDesigner()->open(styles));
        QVERIFY(m_window->openCase(m_case)); // leave the shared case open for the other tests
    }

    void anUnfinishedSessionIsOfferedAndNotLostWhenDeclined() {
        // What a killed session leaves (the record and a journal of 0.3 s), found on opening.
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        plan::Trajectory tr;
        tr.name = "Killed";
        tr.entry = glm::dvec3(-40, -45, 62);
        tr.target = glm::dvec3(-18, 0, 12);
        const std::string journal = trephine::app::beginSessionRecord(folder.toStdString(), tr, 2);
        trephine::drill::Trajectory rec;
        for (int i = 0; i < 300; ++i) {
            trephine::drill::TrajectorySample smp;
            smp.t = i * 1e-3;
            smp.tip = *tr.entry + glm::dvec3(0, 0, 5.0 - 0.01 * i);
            rec.samples.push_back(smp);
        }
        QFile f(QString::fromStdString(journal));
        QVERIFY(f.open(QIODevice::WriteOnly));
        f.write(QByteArray::fromStdString(trephine::drill::trajectoryToCsv(rec) + "0.300000,-40.0")); // cut mid-line
        f.close();
        QVERIFY(m_window->openCase(folder));
        QVERIFY(m_window->unfinishedSession().has_value());
        QCOMPARE(m_window->unfinishedSession()->trajectory.name, std::string("Killed"));
        QCOMPARE(m_window->unfinishedSession()->recording.samples.size(), std::size_t(300));
        QVERIFY(m_window->unfinishedSession()->end.truncated);
        auto* box = m_window->findChild<QMessageBox*>("unfinishedSessionDialog");
        QVERIFY2(box && box->isVisible(), "the unfinished session is offered");
        QVERIFY(box->text().contains("Killed"));
        QVERIFY(!box->isModal());
        // No: its recording is kept beside the case (sim replay reads it), the record goes.
        box->button(QMessageBox::No)->click();
        QTRY_VERIFY(!m_window->unfinishedSession().has_value());
        QVERIFY(!std::filesystem::exists(trephine::app::unfinishedSessionFolder(folder.toStdString())));
        int kept = 0;
        for (const auto& e : std::filesystem::directory_iterator(folder.toStdString()))
            if (e.path().filename().string().find("_unfinished_trajectory.csv") != std::string::npos) {
                ++kept;
                trephine::drill::RecordingEnd end;
                QCOMPARE(trephine::drill::readRecordingCsv(e.path().string(), end).samples.size(), std::size_t(300));
            }
        QCOMPARE(kept, 1);
        QVERIFY(m_window->openCase(m_case)); // leave the shared case open for the other tests
    }

    void planningShowsClearanceAndSuggestsAnEntry() {
        // A copy of the default case with its structures at risk and the README's example plan.
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        trephine::brain::segmentRiskStructures(folder.toStdString());
        plan::Plan p;
        plan::Trajectory tr;
        tr.name = "Right frontal";
        tr.entry = glm::dvec3(-40, -45, 62);
        tr.target = glm::dvec3(-18, 0, 12);
        p.trajectories.push_back(tr);
        p.selected = 0;
        plan::savePlan(p, (std::filesystem::path(folder.toStdString()) / "plan.json").string());
        QVERIFY(m_window->openCase(folder));
        QCOMPARE(int(m_window->riskStructures().size()), 2);
        // The dock's plot holds the selected path's profile: both structures, the sulcus grazed.
        const auto* plot = m_window->clearancePlot();
        QVERIFY(plot && plot->profile().has_value());
        QCOMPARE(int(plot->profile()->names.size()), 2);
        const double before = plot->profile()->worst().clearanceMm;
        QVERIFY2(before < 3.0, qPrintable(QString("worst clearance %1 mm").arg(before)));
        // Red where the path comes within 3 mm: red pixels in the coronal pane.
        auto* coronal = m_window->sliceView(2);
        QTRY_VERIFY_WITH_TIMEOUT(coronal->renderCount() > 0, 30000);
        const QImage img = coronal->grabFramebuffer();
        int red = 0;
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x) {
                const QColor c = img.pixelColor(x, y);
                red += c.red() > 200 && c.green() < 60 && c.blue() < 60;
            }
        QVERIFY2(red > 10, qPrintable(QString("red pixels %1").arg(red)));
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-plan-risk.png"));
        // Plan > Risk map: every skull point within 40 mm scored, coloured on the 3D pane.
        QVERIFY2(m_window->showRiskMap(true), qPrintable(m_window->lastError()));
        const trephine::risk::RiskGrid* map = m_window->riskMapShown();
        QVERIFY(map);
        int cells = 0, clear = 0, hit = 0;
        for (std::size_t i = 0; i < map->points.size(); ++i) {
            if (!map->valid[i]) continue;
            ++cells;
            clear += map->clearanceMm[i] >= trephine::risk::kMarginMm;
            hit += map->clearanceMm[i] < 0.0;
            if (i % 97 == 0) // each the clearance of its own straight path to the target
                QCOMPARE(map->clearanceMm[i], float(trephine::risk::pathClearance(map->points[i], *tr.target, m_window->riskStructures(),
                                                                                     trephine::risk::kToolRadiusMm).clearanceMm));
        }
        QVERIFY2(cells > 2000 && clear > 0 && hit > 0, qPrintable(QString("%1 cells, %2 clear, %3 into a structure").arg(cells).arg(clear).arg(hit)));
        const int before3d = m_window->view3d()->renderCount();
        QTRY_VERIFY_WITH_TIMEOUT(m_window->view3d()->renderCount() > before3d, 30000);
        auto countColours = [](const QImage& im, int& green, int& red) {
            green = red = 0;
            for (int y = 0; y < im.height(); ++y)
                for (int x = 0; x < im.width(); ++x) {
                    const QColor c = im.pixelColor(x, y);
                    // Yellow to green: saturated, green-bright, little blue (the bone is a pale beige).
                    green += c.green() > 150 && c.blue() < 100 && std::max(c.red(), c.green()) - c.blue() > 120;
                    red += c.red() > 200 && c.green() < 60 && c.blue() < 60;
                }
        };
        int green = 0, red3d = 0;
        countColours(m_window->view3d()->grabFramebuffer(), green, red3d);
        QVERIFY2(green > 200 && red3d > 20, qPrintable(QString("3D pane: %1 green, %2 red pixels").arg(green).arg(red3d)));
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-plan-risk-map.png"));
        {
            // The 3D pane maximised, for a closer look at the map (README).
            const int n = m_window->view3d()->renderCount();
            m_window->setLayout(MainWindow::Layout::Maximised, 3);
            QTRY_VERIFY_WITH_TIMEOUT(m_window->view3d()->renderCount() > n, 30000);
            m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-plan-risk-map-3d.png"));
            m_window->setLayout(MainWindow::Layout::FourUp);
        }
        // Suggest entry: one undoable edit that does not lower the clearance.
        m_window->suggestEntry(15.0);
        const plan::Trajectory moved = m_window->planDocument().plan().trajectories[0];
        QVERIFY(moved.entry != tr.entry);
        QVERIFY(plot->profile().has_value());
        const double after = plot->profile()->worst().clearanceMm;
        QVERIFY2(after >= before, qPrintable(QString("clearance %1 -> %2 mm").arg(before).arg(after)));
        // The map follows the entry: centred on the suggested one now.
        QVERIFY(m_window->riskMapShown());
        const auto& g = *m_window->riskMapShown();
        const std::size_t centre = std::size_t(g.n) * std::size_t(2 * g.n + 1) + std::size_t(g.n);
        QVERIFY(g.valid[centre]);
        const glm::dvec3 axis = glm::normalize(*moved.target - *moved.entry), off = g.points[centre] - *moved.entry;
        QVERIFY2(glm::length(off - glm::dot(off, axis) * axis) < 0.5, "the map's centre lies on the new path");
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-plan-risk-suggested.png"));
        m_window->undo();
        QVERIFY(m_window->planDocument().plan().trajectories[0].entry == tr.entry);
        QVERIFY(m_window->showRiskMap(false));
        QVERIFY(!m_window->riskMapShown());
        QVERIFY(m_window->openCase(m_case)); // leave the shared case open for the other tests
    }

  private:
    // The trainee's hand in the simulation view: keys, pointer moves, wheel notches, and where a
    // patient point shows on the screen (widget pixels).
    static void keyTo(QWidget* view, int k) {
        QKeyEvent e(QEvent::KeyPress, k, Qt::NoModifier);
        QApplication::sendEvent(view, &e);
    }
    static void moveTo(QWidget* view, QPointF at) {
        QMouseEvent mv(QEvent::MouseMove, at, view->mapToGlobal(at), Qt::NoButton, Qt::NoButton, Qt::NoModifier);
        QApplication::sendEvent(view, &mv);
    }
    static void wheelAt(QWidget* view, QPointF at, int notches) {
        for (int i = 0; i < std::abs(notches); ++i) {
            QWheelEvent w(at, view->mapToGlobal(at), QPoint(), QPoint(0, notches > 0 ? 120 : -120), Qt::NoButton, Qt::NoModifier,
                          Qt::NoScrollPhase, false);
            QApplication::sendEvent(view, &w);
        }
    }
    static QPointF screenPoint(trephine::app::SimulationWidget* sim, const glm::dvec3& p) {
        vtkRenderer* ren = sim->view()->renderer();
        const double dpr = sim->view()->devicePixelRatioF();
        ren->SetWorldPoint(p.x, p.y, p.z, 1.0);
        ren->WorldToDisplay();
        const double* dp = ren->GetDisplayPoint();
        return QPointF(dp[0] / dpr, sim->view()->height() - dp[1] / dpr);
    }

    /// A copy of the default case with a plan at the top of the head (at lateral entries the bone
    /// runs on beyond the flap's search cylinder), the trainer started on it; nullptr on failure.
    trephine::app::SimulationWidget* startAtTheTopOfTheHead(const QString& folder, trephine::app::CraniotomySetup& setup) {
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        if (!m_window->openCase(folder)) return nullptr;
        const glm::dvec3 top = trephine::viewer::topOfHead(*m_window->ct());
        plan::Plan p;
        plan::Trajectory tr;
        tr.entry = top + glm::dvec3(0, 0, 3);
        tr.target = top - glm::dvec3(0, 0, 60);
        p.trajectories.push_back(tr);
        p.selected = 0;
        plan::savePlan(p, (std::filesystem::path(folder.toStdString()) / "plan.json").string());
        if (!m_window->openCase(folder)) return nullptr;
        const plan::Trajectory t = m_window->planDocument().plan().trajectories.at(0);
        if (!t.complete() || !m_window->startSimulation()) return nullptr;
        trephine::app::SimulationWidget* sim = m_window->simulationWidget();
        if (!sim || !sim->running()) return nullptr;
        setup = trephine::app::makeCraniotomySetup(*m_window->ct(), folder.toStdString(), &t, true);
        return setup.brainMask ? sim : nullptr;
    }

  private slots:
    /// The default tier's whole session: the craniotomy of `sim demo-trajectory --flap` replayed
    /// at full speed as the session's prelude (the mouse-drilled craniotomy is
    /// wholeSessionPlanDrillOpenAndTouchTheBrain, in scripts/test --full; the session's own
    /// behaviour is tested without a display in test_session), then live with the mouse: aiming
    /// over the opened skull, then the brain pressed through the opening.
    void sessionGoesOnFromAReplayedCraniotomyToTheBrain() {
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        trephine::app::CraniotomySetup setup;
        trephine::app::SimulationWidget* sim = startAtTheTopOfTheHead(folder, setup);
        QVERIFY(sim);
        sim->setPrelude(trephine::session::flapTrajectory(setup, trephine::drill::standardBurr(3), 20.0, false));
        sim->start(setup, QDir(folder).filePath("session_report.json").toStdString());
        QVERIFY(sim->running());
        QVERIFY2(sim->flapLifted(), "the prelude lifts the flap");
        QVERIFY2(sim->boneRemovedMm3() > 1000.0, qPrintable(QString("%1 mm³ removed").arg(sim->boneRemovedMm3())));
        QTRY_VERIFY_WITH_TIMEOUT(sim->view()->renderCount() > 0, 30000);
        // The simulator's skull is governed too: its readout, top right (clear of the session's
        // overlay), names the frame time, the budget, the predicted error and the setting.
        auto* readout = sim->view()->findChild<QLabel*>("qualityReadout");
        QVERIFY(readout);
        QTRY_VERIFY_WITH_TIMEOUT(readout->text().contains("budget") && readout->text().contains("dB") && readout->text().contains("mm"), 30000);
        QVERIFY2(readout->isVisible() && readout->x() > sim->view()->width() / 2, qPrintable(QString("readout at x %1").arg(readout->x())));
        // The mouse over the skull beside the opening aims the burr there; the wheel presses it.
        const glm::dvec3 rim = setup.entry + glm::normalize(glm::cross(setup.outward, glm::dvec3(1, 0, 0))) * (setup.flap.radiusMm + 8.0);
        const QPointF at = screenPoint(sim, rim);
        moveTo(sim->view(), at);
        QVERIFY2(sim->lastAim().has_value(), "the pointer beside the opening aims at bone");
        QVERIFY2(glm::length(sim->lastAim()->surface - rim) < 12.0, "near where the pointer is");
        wheelAt(sim->view(), at, 1);
        QCOMPARE(sim->pressMm(), 0.5);
        touchTheBrainThroughTheOpening(sim, setup, folder, "prelude");
        m_window->setMode(Mode::Planning);
        QVERIFY(m_window->openCase(m_case));
    }

    /// Training as a new user meets it: two sessions on a case, each ending with its report (a
    /// replay into the case's history, the page with the scores, the map of the cut, the
    /// timeline and three snapshots), then the history comparing them.
    void trainingTwoSessionsEachWithItsReportThenTheHistory() {
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        trephine::app::CraniotomySetup setup;
        trephine::app::SimulationWidget* sim = startAtTheTopOfTheHead(folder, setup);
        QVERIFY(sim);
        QVERIFY2(std::filesystem::exists(trephine::training::referenceFolder(folder.toStdString())), "the default case ships its reference");
        // Session 1: the mouse presses the burr into the skull beside the entry for a moment.
        QTRY_VERIFY_WITH_TIMEOUT(sim->view()->renderCount() > 0, 30000);
        const glm::dvec3 u = glm::normalize(glm::cross(setup.outward, glm::dvec3(1, 0, 0)));
        const QPointF at = screenPoint(sim, setup.entry + u * (setup.flap.radiusMm - 3.0));
        moveTo(sim->view(), at);
        wheelAt(sim->view(), at, 3);
        sim->setDrillOn(true);
        QTRY_VERIFY_WITH_TIMEOUT(sim->boneRemovedMm3() > 2.0, 30000);
        sim->finish();
        const QString first = m_window->lastReportPath();
        QVERIFY2(!first.isEmpty() && QFile::exists(first), qPrintable("no report after the first session: " + m_window->lastError()));
        auto reportShown = [&](const QString& path) -> trephine::app::ReportDialog* {
            for (auto* d : m_window->findChildren<trephine::app::ReportDialog*>())
                if (d->isVisible() && d->view()->path() == path) return d;
            return nullptr;
        };
        trephine::app::ReportDialog* d1 = reportShown(first);
        QVERIFY2(d1, "the report opens at the end of the session");
        {
            // Three snapshots in the page (two may be the same picture, which the view decodes once).
            QFile f(first);
            QVERIFY(f.open(QIODevice::ReadOnly));
            QCOMPARE(int(f.readAll().count("data:image/png;base64,")), 3);
        }
        QVERIFY2(d1->view()->imagesDecoded() >= 4, qPrintable(QString("%1 pictures drawn").arg(d1->view()->imagesDecoded())));
        QVERIFY(d1->view()->toPlainText().contains("Outline deviation, mean"));
        QVERIFY(d1->view()->toPlainText().contains("/ 100 overall"));
        QTest::qWait(200);
        const QImage shot1 = d1->grab().toImage();
        shot1.save(QDir::temp().filePath("trephine-test-gui-report.png"));
        int green = 0, red = 0;
        for (int y = 0; y < shot1.height(); ++y)
            for (int x = 0; x < shot1.width(); ++x) {
                const QColor c = shot1.pixelColor(x, y);
                green += c.green() > 170 && c.red() < 150 && c.blue() < 150;
                red += c.red() > 200 && c.green() < 140 && c.blue() < 120;
            }
        QVERIFY2(green > 500 && red > 500, qPrintable(QString("score cells: %1 green, %2 red pixels").arg(green).arg(red)));
        d1->close();
        // Session 2: a scripted groove on the outline (a teacher's demonstration), then the End.
        sim->setScript(trephine::drill::makeCraniotomyTrajectory(setup.entry, setup.outward, setup.flap.radiusMm - 3.0, 2.0, 4.0));
        QVERIFY(m_window->startSimulation());
        QTRY_VERIFY_WITH_TIMEOUT(!sim->scriptRunning(), 60000);
        sim->finish();
        sim->setScript(std::nullopt);
        const QString second = m_window->lastReportPath();
        QVERIFY(second != first && QFile::exists(second));
        QVERIFY(reportShown(second));
        reportShown(second)->close();
        // The history: both sessions, their trend, and the two side by side.
        const auto h = trephine::training::listHistory(folder.toStdString());
        int complete = 0;
        for (const auto& e : h) complete += e.state == trephine::training::HistoryEntry::State::Complete;
        QCOMPARE(complete, 2);
        trephine::app::HistoryDialog* hd = m_window->openHistory();
        QVERIFY(hd && hd->isVisible());
        QVERIFY(hd->view()->toPlainText().contains("Training history"));
        QVERIFY(hd->view()->imagesDecoded() >= 8);
        QVERIFY(hd->first()->currentIndex() != hd->second()->currentIndex());
        QTest::qWait(200);
        hd->grab().save(QDir::temp().filePath("trephine-test-gui-history.png"));
        QVERIFY(hd->compare());
        QVERIFY(hd->view()->toPlainText().contains("Two sessions side by side"));
        QTest::qWait(200);
        hd->grab().save(QDir::temp().filePath("trephine-test-gui-compare.png"));
        // Simulation ▸ Reports finds them too; the first session made the reference.
        QVERIFY(hd->markFirstAsReference());
        QVERIFY(trephine::training::readReference(folder.toStdString())->source == hd->first()->currentData().toString().toStdString());
        hd->close();
        m_window->setMode(Mode::Planning);
        QVERIFY(m_window->openCase(m_case));
    }

    void wholeSessionPlanDrillOpenAndTouchTheBrain() {
        // One session on the default case, all by mouse and keys as a trainee does it: a plan at
        // the top of the head (the planning clicks are tested above; at lateral entries the bone
        // runs on beyond the flap's search cylinder), the trainer, the 6 mm round burr (key 4), the
        // drill on (Space), the outline traced with the mouse lap after lap, the wheel pressing
        // deeper each lap as far as the bone under each point of the outline goes, F to lift the
        // flap (another lap where it still holds), then into the opening: the brain dents.
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        trephine::app::CraniotomySetup setup;
        trephine::app::SimulationWidget* sim = startAtTheTopOfTheHead(folder, setup);
        QVERIFY(sim);
        sim->start(setup, QDir(folder).filePath("session_report.json").toStdString());
        QTRY_VERIFY_WITH_TIMEOUT(sim->view()->renderCount() > 0, 30000);
        QWidget* view = sim->view();
        vtkRenderer* ren = sim->view()->renderer();
        auto key = [&](int k) { keyTo(view, k); };
        auto move = [&](QPointF at) { moveTo(view, at); };
        auto wheel = [&](QPointF at, int notches) { wheelAt(view, at, notches); };
        auto screenOf = [&](const glm::dvec3& p) { return screenPoint(sim, p); };
        auto isBone = [&](const glm::dvec3& p) { return setup.ct.samplePatient(p, -1000.0) >= 400.0; };
        key(Qt::Key_4);
        QCOMPARE(int(sim->burr()), 3);
        const double burrMm = trephine::viewer::standardBurrs()[3].diameterMm;
        // The burr's edge runs on the outline: its path is the outline less the burr's radius. Where
        // that path lies on the skull (under each point of the entry's plane), and how deep the bone
        // goes there along the tool (to the inner table, and 1.5 mm on: the burr lags the hand).
        const double radius = std::max(2.0, setup.flap.radiusMm - 0.5 * burrMm);
        glm::dvec3 u, v;
        trephine::drill::circleFrame(setup.outward, u, v);
        const int K = 36; // 10° apart: the hand's straight moves between them stay 0.05 mm inside the circle
        std::vector<QPointF> path(K);
        std::vector<double> need(K);
        for (int k = 0; k < K; ++k) {
            const double th = 2.0 * M_PI * k / K;
            const glm::dvec3 p0 = setup.entry + (u * std::cos(th) + v * std::sin(th)) * radius;
            double d = -15.0;
            while (d < 30.0 && !isBone(p0 - setup.outward * d)) d += 0.2;
            QVERIFY2(d < 30.0, "bone under the outline");
            path[std::size_t(k)] = screenOf(p0 - setup.outward * d);
            move(path[std::size_t(k)]); // the drill is off: only aiming
            const auto aim = sim->lastAim();
            QVERIFY2(aim.has_value(), qPrintable(QString("the mouse at (%1, %2) aims at bone").arg(path[std::size_t(k)].x()).arg(path[std::size_t(k)].y())));
            double inner = 0, soft = 0;
            for (double s = 0; s < 40.0; s += 0.1) {
                if (isBone(aim->surface - aim->axis * s)) {
                    inner = s;
                    soft = 0;
                } else if ((soft += 0.1) >= 4.0) { // past the inner table (the diploë's gaps are shorter)
                    break;
                }
            }
            need[std::size_t(k)] = inner + 1.5;
        }
        const auto [lo, hi] = std::minmax_element(need.begin(), need.end());
        qInfo("mouse craniotomy: path radius %.1f mm, press %.1f to %.1f mm", radius, *lo, *hi);
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-session-1-start.png"));
        // Laps along the outline with the drill on, the pointer a point further every quarter
        // second of the event loop's time (a frame on the software renderer holds the loop for
        // seconds: the burr then dwells where the pointer is), pressing deeper lap by lap.
        auto lap = [&](double fraction, double lift) {
            for (int k = 0; k <= K; ++k) {
                const QPointF at = path[std::size_t(k % K)];
                move(at);
                const double want = std::max(0.0, fraction * need[std::size_t(k % K)] - lift);
                wheel(at, int(std::lround((want - sim->pressMm()) / 0.5)));
                QTest::qWait(250);
            }
        };
        move(path[0]);
        key(Qt::Key_Space);
        QTRY_VERIFY_WITH_TIMEOUT(sim->overlayText().contains("drill ON"), 10000);
        for (double f : {0.25, 0.5, 0.75, 1.0}) {
            lap(f, 0.0);
            if (f == 0.5) m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-session-2-half.png"));
        }
        lap(1.0, 0.0);
        // Cleaning rounds, each a little higher (as the demo does): where the burr ran under a
        // ledge of bone that it left above it, a shallower pass takes the ledge.
        lap(1.0, 1.5);
        lap(1.0, 3.0);
        // Drill off, burr up, F: lifts the flap, or says where it still holds: another lap then.
        bool lifted = false;
        for (int attempt = 0; attempt < 4 && !lifted; ++attempt) {
            if (attempt > 0) { // where it still holds: another round, higher, deeper, then at full depth
                key(Qt::Key_Space);
                lap(1.0, attempt == 1 ? 4.5 : attempt == 2 ? -1.5 : 0.0);
            }
            key(Qt::Key_Space);
            wheel(path[0], int(std::lround((-3.0 - sim->pressMm()) / 0.5)));
            QTest::qWait(500);
            const int asked = sim->flapAttempts();
            key(Qt::Key_F);
            QTRY_VERIFY_WITH_TIMEOUT(sim->flapAttempts() > asked, 30000);
            lifted = sim->flapLifted();
            qInfo("lift attempt %d: %s", attempt + 1, qPrintable(sim->overlayText()));
        }
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-session-2b-cut.png"));
        // The session's recording (next to its report) replays headless: kept for a look when it fails.
        auto keepRecording = [&] {
            const QString rec = QDir(folder).filePath("session_report_trajectory.csv");
            QFile::remove(QDir::temp().filePath("trephine-test-gui-session-recording.csv"));
            QFile::copy(rec, QDir::temp().filePath("trephine-test-gui-session-recording.csv"));
        };
        if (!lifted) {
            const QString overlay = sim->overlayText();
            sim->finish();
            keepRecording();
            QFAIL(qPrintable("the flap did not come away (recording: /tmp/trephine-test-gui-session-recording.csv): " + overlay));
        }
        QTRY_VERIFY_WITH_TIMEOUT(!sim->overlayText().contains("drill ON"), 10000);
        QVERIFY2(sim->boneRemovedMm3() > 500.0, qPrintable(QString("%1 mm³ removed").arg(sim->boneRemovedMm3())));
        touchTheBrainThroughTheOpening(sim, setup, folder, "session");
        keepRecording();
        m_window->setMode(Mode::Planning);
        QVERIFY(m_window->openCase(m_case));
    }

  private:
    /// After the flap: the brain opens to touch, the mouse presses it 6 mm through the opening,
    /// the arrow keys turn the view to see the dent, End's report has the brain's figures.
    void touchTheBrainThroughTheOpening(trephine::app::SimulationWidget* sim, const trephine::app::CraniotomySetup& setup,
                                        const QString& folder, const QString& shots) {
        QWidget* view = sim->view();
        vtkRenderer* ren = sim->view()->renderer();
        auto key = [&](int k) { keyTo(view, k); };
        auto move = [&](QPointF at) { moveTo(view, at); };
        auto wheel = [&](QPointF at, int notches) { wheelAt(view, at, notches); };
        auto screenOf = [&](const glm::dvec3& p) { return screenPoint(sim, p); };
        // The flap came away; the brain's FEM starts only now.
        QTRY_VERIFY2_WITH_TIMEOUT(sim->brainActive(), qPrintable(sim->overlayText()), 60000);
        QVERIFY(sim->overlayText().contains("open to touch"));
        // Two frames on (the renderer takes half the time at most: seconds a frame here): the
        // picture shows the opening, the brain through it.
        auto twoFrames = [&] {
            const int frames = sim->view()->renderCount();
            QTRY_VERIFY_WITH_TIMEOUT(sim->view()->renderCount() >= frames + 2, 120000);
        };
        twoFrames();
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-3-opened.png"));
        // The mouse: over the opening's middle (the brain's surface under the flap), wheel in 6 mm.
        const auto surf = trephine::app::brainSurfaceUnderFlap(setup);
        QVERIFY(surf.has_value());
        const QPointF at = screenOf(*surf);
        wheel(at, int(std::lround(-sim->pressMm() / 0.5))); // back to the surface: press 0
        move(at);
        QTest::qWait(300);
        // Before the press, with and without the displacement tint (D): the view's own pixels.
        twoFrames();
        const QImage before = sim->view()->grabFramebuffer();
        key(Qt::Key_D);
        QCOMPARE(sim->displacementTint(), trephine::app::SimulationWidget::kTintMm);
        twoFrames();
        const QImage beforeTint = sim->view()->grabFramebuffer();
        key(Qt::Key_D);
        QCOMPARE(sim->displacementTint(), 0.0);
        for (int i = 0; i < 12; ++i) { // 0.5 mm a notch
            wheel(at, 1);
            QTest::qWait(150);
        }
        // The overlay follows at the view's next tick (a software frame can hold the loop seconds).
        QTRY_VERIFY2_WITH_TIMEOUT(sim->overlayText().contains("press 6.0 mm"), qPrintable(sim->overlayText()), 30000);
        QTRY_VERIFY_WITH_TIMEOUT(sim->brainThread()->stats().maxDisplacementMm > 2.0, 60000);
        twoFrames();
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-4-brain-dent.png"));
        const QImage after = sim->view()->grabFramebuffer();
        after.save(QDir::temp().filePath("trephine-test-gui-" + shots + "-4-brain-dent-view.png"));
        key(Qt::Key_D);
        twoFrames();
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-4b-brain-dent-tint.png"));
        const QImage afterTint = sim->view()->grabFramebuffer();
        {   // Is the dent visible? The mean change of the pixels around the tool (a ring from just
            // outside the burr's own disk to three burr radii), before against after the press,
            // without the tint and with it (#21: the tint must show it several times as clearly;
            // 10.2 against 34.9 of 255 on llvmpipe, 2026-12-22).
            const double rMm = 0.5 * trephine::viewer::standardBurrs()[sim->burr()].diameterMm;
            glm::dvec3 u, v;
            trephine::drill::circleFrame(setup.outward, u, v);
            const double dpr = sim->view()->devicePixelRatioF();
            const QPointF c = at * dpr;
            const double rPx = QLineF(c, screenOf(*surf + u * rMm) * dpr).length();
            auto ringChange = [&](const QImage& a0, const QImage& b0) {
                const QImage a = a0.convertToFormat(QImage::Format_RGB32), b = b0.convertToFormat(QImage::Format_RGB32);
                double sum = 0;
                long n = 0;
                for (int y = 0; y < std::min(a.height(), b.height()); ++y)
                    for (int x = 0; x < std::min(a.width(), b.width()); ++x) {
                        const double d = QLineF(c, QPointF(x + 0.5, y + 0.5)).length();
                        if (d < 1.5 * rPx || d > 3.0 * rPx) continue;
                        const QRgb p = a.pixel(x, y), q = b.pixel(x, y);
                        sum += (std::abs(qRed(p) - qRed(q)) + std::abs(qGreen(p) - qGreen(q)) + std::abs(qBlue(p) - qBlue(q))) / 3.0;
                        ++n;
                    }
                return n > 0 ? sum / double(n) : 0.0;
            };
            const double plain = ringChange(before, after), tinted = ringChange(beforeTint, afterTint);
            qInfo("dent around the tool (ring %.0f-%.0f px): mean change %.2f of 255 without the tint, %.2f with it (%.1fx)", 1.5 * rPx,
                  3.0 * rPx, plain, tinted, tinted / std::max(plain, 1e-9));
            QVERIFY2(rPx > 3.0, "the burr spans some pixels");
            QVERIFY2(tinted > 2.5 * plain && tinted > 4.0, // 3.4x on llvmpipe (2026-12-22)
                     qPrintable(QString("the tint shows the dent: %1 against %2 without").arg(tinted).arg(plain)));
        }
        QVERIFY(sim->overlayText().contains("brain: force"));
        // The push is along the view: the arrow keys turn the view about the entry to see the
        // dent from the side (the burr held where it is); Home goes back.
        auto eye = [&] {
            double p[3];
            ren->GetActiveCamera()->GetPosition(p);
            return glm::dvec3(p[0], p[1], p[2]);
        };
        const glm::dvec3 eye0 = eye();
        for (int i = 0; i < 7; ++i) key(Qt::Key_Left);
        key(Qt::Key_Up);
        QVERIFY2(glm::length(eye() - eye0) > 80.0, "the view turned 35° about the entry (190 mm away)");
        twoFrames();
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-5-brain-dent-side-tint.png"));
        key(Qt::Key_D); // the tint off again
        twoFrames();
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-5-brain-dent-side.png"));
        {   // View > Styles in the simulator: the skull in the bone style, the brain in the brain
            // style (contour and highlight), the dent still pressed.
            const QImage plainSide = sim->view()->grabFramebuffer();
            m_window->styleDesigner()->setLibrary(trephine::stylefx::defaultLibrary());
            m_window->stylesAction()->setChecked(true);
            QVERIFY(sim->styled());
            twoFrames();
            QVERIFY2(sim->skullStyled(), "the simulator's skull is drawn with the bone style");
            QVERIFY2(sim->brainStyled(), "the brain is drawn with the brain style");
            m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-" + shots + "-6-brain-dent-side-styles.png"));
            const QImage styledSide = sim->view()->grabFramebuffer();
            double diff = 0;
            const QImage a = plainSide.convertToFormat(QImage::Format_RGB888), b = styledSide.convertToFormat(QImage::Format_RGB888);
            for (int y = 0; y < std::min(a.height(), b.height()); ++y)
                for (int x = 0; x < std::min(a.width(), b.width()) * 3; ++x) diff += std::abs(int(a.constScanLine(y)[x]) - int(b.constScanLine(y)[x]));
            diff /= 3.0 * a.width() * a.height();
            qInfo("simulator with styles: mean |difference| %.1f of 255 against the plain frame", diff);
            QVERIFY2(diff > 2.0, qPrintable(QString("styles changed the simulator's picture by %1").arg(diff)));
            m_window->stylesAction()->setChecked(false);
            QVERIFY(!sim->styled());
        }
        {   // still pressed: turning the view moved nothing
            const QRegularExpressionMatch m = QRegularExpression("brain: force ([0-9.]+) N").match(sim->overlayText());
            QVERIFY2(m.hasMatch() && m.captured(1).toDouble() > 0.1, qPrintable(sim->overlayText()));
            QVERIFY(sim->overlayText().contains("press 6.0 mm"));
        }
        key(Qt::Key_Home);
        QVERIFY(glm::length(eye() - eye0) < 1e-6);
        const trephine::drill::SessionReport r = sim->finish();
        QVERIFY(r.flapLifted);
        QVERIFY(r.brainSimulated);
        QVERIFY2(r.brainPeakForceN > 0.01, qPrintable(QString("peak force on the brain %1 N").arg(r.brainPeakForceN)));
        QVERIFY(r.brainMaxDisplacementMm > 2.0);
        QVERIFY(r.brainTouchS > 0.5);
        QVERIFY(r.femDynamicElements > 0 && r.femDynamicElements < r.femBrainElements);
        QFile rep(QDir(folder).filePath("session_report.json"));
        QVERIFY(rep.open(QIODevice::ReadOnly));
        QVERIFY(rep.readAll().contains("\"brain\": {\"simulated\": true"));
    }

  private slots:
    void planningDragPickLayoutAndZoom() {
        QTemporaryDir dir;
        const QString folder = dir.filePath("case");
        std::filesystem::copy(m_case.toStdString(), folder.toStdString(), std::filesystem::copy_options::recursive);
        std::filesystem::remove(std::filesystem::path(folder.toStdString()) / "plan.json");
        QVERIFY(m_window->openCase(folder));
        auto* v3 = m_window->view3d();
        QTRY_VERIFY_WITH_TIMEOUT(v3->renderCount() > 0, 30000);
        // 3D placement: the entry lands on the bone surface along the view ray.
        m_window->setPlacing(trephine::app::Placing::Entry);
        click(v3, QPoint(v3->width() / 2, v3->height() / 3));
        const auto& pl = m_window->planDocument().plan();
        QCOMPARE(int(pl.trajectories.size()), 1);
        QVERIFY2(pl.trajectories[0].entry.has_value(), "a click on the head in 3D places the entry");
        const glm::dvec3 e = *pl.trajectories[0].entry;
        double eye[3];
        v3->renderer()->GetActiveCamera()->GetPosition(eye);
        const glm::dvec3 d = glm::normalize(e - glm::dvec3(eye[0], eye[1], eye[2]));
        const trephine::Image& ct = *m_window->ct();
        QVERIFY2(ct.samplePatient(e - 2.0 * d, -1024) < 250 && ct.samplePatient(e + 0.6 * d, -1024) >= 200,
                 qPrintable(QString("HU before %1, after %2").arg(ct.samplePatient(e - 2.0 * d, -1024)).arg(ct.samplePatient(e + 0.6 * d, -1024))));
        // A target in the axial slice through the crosshair, then drag it 40 px to the right.
        m_window->setPlacing(trephine::app::Placing::Target);
        auto* axial = m_window->sliceView(0);
        const QPoint tp(axial->width() / 2, axial->height() / 2);
        click(axial, tp);
        const glm::dvec3 t0 = *m_window->planDocument().plan().trajectories[0].target;
        const QPoint tp2 = tp + QPoint(40, 0);
        QMouseEvent grab(QEvent::MouseButtonPress, tp, axial->mapToGlobal(tp), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(axial, &grab);
        QMouseEvent drag(QEvent::MouseMove, tp2, axial->mapToGlobal(tp2), Qt::NoButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(axial, &drag);
        QMouseEvent drop(QEvent::MouseButtonRelease, tp2, axial->mapToGlobal(tp2), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
        QApplication::sendEvent(axial, &drop);
        const glm::dvec3 t1 = *m_window->planDocument().plan().trajectories[0].target;
        QVERIFY2(t1.x > t0.x + 5.0, qPrintable(QString("target x %1 → %2 after the drag").arg(t0.x).arg(t1.x)));
        QCOMPARE(QString::fromStdString(m_window->planDocument().undoText()), QString("move target"));
        m_window->undo();
        QVERIFY(*m_window->planDocument().plan().trajectories[0].target == t0);
        // Delete with the mouse over the marker: the target goes, undo brings it back.
        QMouseEvent hover(QEvent::MouseMove, tp, axial->mapToGlobal(tp), Qt::NoButton, Qt::NoButton, Qt::NoModifier);
        QApplication::sendEvent(axial, &hover);
        QKeyEvent del(QEvent::KeyPress, Qt::Key_Delete, Qt::NoModifier);
        QApplication::sendEvent(axial, &del);
        QVERIFY(!m_window->planDocument().plan().trajectories[0].target.has_value());
        m_window->undo();
        QVERIFY(*m_window->planDocument().plan().trajectories[0].target == t0);
        // Zoom (Ctrl+wheel) keeps the point under the view centre; layouts show and hide panes.
        auto& sc = m_window->sliceScene(0);
        const QSize ds = axial->deviceSize();
        const glm::dvec3 before = sc.displayToPatient(0.5 * ds.width(), 0.5 * ds.height());
        QWheelEvent wheel(QPointF(tp), QPointF(axial->mapToGlobal(tp)), QPoint(), QPoint(0, 120), Qt::NoButton, Qt::ControlModifier,
                          Qt::NoScrollPhase, false);
        QApplication::sendEvent(axial, &wheel);
        QVERIFY(sc.zoom() > 1.1);
        QVERIFY(glm::length(sc.displayToPatient(0.5 * ds.width(), 0.5 * ds.height()) - before) < 1e-6);
        m_window->setLayout(MainWindow::Layout::Maximised, 0);
        QVERIFY(!m_window->view3d()->isVisibleTo(m_window.get()));
        QVERIFY(axial->isVisibleTo(m_window.get()));
        m_window->setLayout(MainWindow::Layout::ThreeDPlusSlice, 2);
        QVERIFY(m_window->view3d()->isVisibleTo(m_window.get()) && m_window->sliceView(2)->isVisibleTo(m_window.get()));
        QVERIFY(!axial->isVisibleTo(m_window.get()));
        m_window->setLayout(MainWindow::Layout::FourUp);
        sc.resetView();
        // The slice planes in 3D: the axial plane's red outline appears in the 3D pane.
        const int n3 = v3->renderCount();
        m_window->showSlicePlanesIn3d(true);
        QTRY_VERIFY_WITH_TIMEOUT(v3->renderCount() > n3, 30000);
        const QImage im3 = v3->grabFramebuffer();
        im3.save(QDir::temp().filePath("trephine-test-gui-planes3d.png"));
        int red = 0;
        for (int y = 0; y < im3.height(); ++y)
            for (int x = 0; x < im3.width(); ++x) {
                const QColor q = im3.pixelColor(x, y);
                red += q.red() > 200 && q.green() < 110 && q.blue() < 110;
            }
        QVERIFY2(red > 30, qPrintable(QString("red outline pixels %1").arg(red)));
        m_window->showSlicePlanesIn3d(false);
        QVERIFY(m_window->openCase(m_case));
    }

    // View ▸ Quality: the governor sets the 3D pane's knobs from the frame budget and this
    // machine's trade tables, says what it chose in the pane's readout, steps aside for a fixed
    // menu choice, and refines when the view is still.
    void qualityGovernorSetsThe3DPaneFromTheBudget() {
        QVERIFY(m_window->openCase(m_case));
        m_window->setMode(Mode::Planning);
        trephine::app::QualityController* q = m_window->quality();
        QVERIFY(q != nullptr);
        auto* v = m_window->view3d();
        auto* label = v->findChild<QLabel*>("qualityReadout");
        QVERIFY(label != nullptr);
        q->setEnabled(true);
        q->governor().setStillDelayS(1e9); // no refinement until asked below
        // The choices below follow the trade tables alone. The feedback term follows measured
        // frame times, and on a loaded 2-core CI machine (two GUI suites side by side) a slow
        // frame made even a 1 s budget look unmeetable (fresh-clone CI, 2026-12-21). The
        // governor's own tests (tests/session/test_quality_governor.cpp) cover the feedback.
        q->governor().setFeedbackGain(0.0);
        q->governor().resetFeedback();
        const auto renderWith = [&](double budget) {
            const int n = v->renderCount();
            q->setBudgetMs(budget);
            QTRY_VERIFY_WITH_TIMEOUT(v->renderCount() > n, 60000);
        };
        const auto* table = q->governor().table(trephine::app::kSkullFvr);
        QVERIFY(table != nullptr);
        const auto front = trephine::session::paretoFront(*table);
        // 90 Hz cannot be met in software OpenGL: the cheapest, said.
        renderWith(1000.0 / 90);
        auto c = q->lastChoice();
        QCOMPARE(c.point[0], front.front());
        QVERIFY2(!c.fits && label->text().contains("no setting meets"), qPrintable(label->text()));
        const float cheapMm = m_window->volumeSceneMapper()->GetSampleDistance();
        QCOMPARE(cheapMm, float(table->points[std::size_t(front.front())].knobs.at("sample_mm")));
        // A second per frame: a finer setting, with its predicted error in the readout.
        renderWith(1000);
        c = q->lastChoice();
        QVERIFY(c.point[0] != front.front());
        QVERIFY(m_window->volumeSceneMapper()->GetSampleDistance() < cheapMm);
        QVERIFY2(label->text().contains("budget 1000 ms") && label->text().contains("dB"), qPrintable(label->text()));
        // The slider at Speed: the cheapest again.
        auto* slider = m_window->findChild<QSlider*>("qualitySpeedAccuracy");
        QVERIFY(slider != nullptr);
        int n = v->renderCount();
        slider->setValue(0);
        QTRY_VERIFY_WITH_TIMEOUT(v->renderCount() > n, 60000);
        QCOMPARE(q->lastChoice().point[0], front.front());
        slider->setValue(100);
        // Still: the budget grows frame by frame.
        n = v->renderCount();
        q->governor().setStillDelayS(0.25);
        q->setBudgetMs(500);
        QTRY_VERIFY_WITH_TIMEOUT(q->lastChoice().budgetMs > 1500, 120000);
        QVERIFY2(label->text().contains("still: refining"), qPrintable(label->text()));
        // Pictures for people: the window with the readout, and the menu.
        QVERIFY(m_window->grab().save(QDir::temp().filePath("trephine-test-gui-quality.png")));
        if (auto* menu = m_window->findChild<QMenu*>("qualityMenu")) {
            menu->popup(m_window->mapToGlobal(QPoint(120, 40)));
            QTest::qWait(300);
            QVERIFY(menu->grab().save(QDir::temp().filePath("trephine-test-gui-quality-menu.png")));
            menu->hide();
        }
        // A fixed sample distance from the View menu: the governor steps aside and says so.
        q->governor().setStillDelayS(1e9);
        QAction* fixed = nullptr;
        for (QAction* a : m_window->findChildren<QAction*>())
            if (a->text() == "2 mm") fixed = a;
        QVERIFY(fixed != nullptr);
        fixed->trigger();
        QVERIFY(!q->enabled());
        QTRY_VERIFY_WITH_TIMEOUT(label->text().contains("fixed settings"), 30000);
        QCOMPARE(m_window->volumeSceneMapper()->GetSampleDistance(), 2.0f);
        q->governor().setFeedbackGain(0.5);
        q->setEnabled(true);
    }

    void styleDesignerLightDragUpdatesEveryStyleAndThePreview() {
        QVERIFY(m_window->openCase(m_case));
        m_window->setMode(Mode::StyleDesigner);
        auto* d = m_window->styleDesigner();
        QVERIFY(d != nullptr);
        QTest::qWait(50);
        // A designer builds a three-style library from scratch.
        trephine::stylefx::StyleLibrary empty;
        empty.styles.clear();
        d->setLibrary(empty);
        d->addStyle();
        d->addStyle();
        d->addStyle();
        QCOMPARE(int(d->library().styles.size()), 3);
        d->select(1);
        d->renameStyle("bone");
        QCOMPARE(QString::fromStdString(d->library().styles[1].name), QString("bone"));
        {
            auto lib = d->library();
            lib.styles[0].colour = glm::vec3(0.9f, 0.7f, 0.6f);
            lib.styles[0].name = "skin";
            lib.styles[0].central.on = true;
            lib.styles[2].name = "metal";
            lib.styles[2].specular = 1.0f;
            lib.ct.ranges = {{"skin", -400, 100, 0.35f, 100}, {"bone", 250, 3000, 0.6f, 100}};
            d->apply(lib);
        }
        QVERIFY(d->isModified());
        std::vector<QImage> before;
        for (int i = 0; i < 3; ++i) before.push_back(d->iconImage(i));
        const glm::vec3 light0 = d->library().light;
        // Drag on the large sphere from its centre to the upper left.
        QLabel* big = d->bigSphere();
        const QPoint a(128, 128), b(40, 150);
        QMouseEvent press(QEvent::MouseButtonPress, a, big->mapToGlobal(a), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(big, &press);
        QTRY_VERIFY(d->previewCount() > 0); // opening the case previewed it
        const int previewsBefore = d->previewCount();
        const QImage previewBefore = d->previewImage();
        QMouseEvent move(QEvent::MouseMove, b, big->mapToGlobal(b), Qt::NoButton, Qt::LeftButton, Qt::NoModifier);
        QApplication::sendEvent(big, &move);
        // Mid-drag (the button still down): the preview follows through the 3D view's renderer.
        QTRY_VERIFY(d->previewCount() > previewsBefore);
        QCOMPARE(d->previewPath(), QString("GPU"));
        QVERIFY2(d->previewImage() != previewBefore, "the preview shows the moved light before the release");
        qInfo("designer preview mid-drag: %s path, %.0f ms at 256^2", qPrintable(d->previewPath()), d->lastPreviewMs());
        d->grab().save(QDir::temp().filePath("trephine-test-gui-designer-middrag.png"));
        QMouseEvent release(QEvent::MouseButtonRelease, b, big->mapToGlobal(b), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
        QApplication::sendEvent(big, &release);
        const glm::vec3 light1 = d->library().light;
        QVERIFY2(glm::length(light1 - light0) > 0.2f, "the drag moved the shared light");
        QVERIFY(light1.x < -0.5f && light1.y < 0.0f); // toward the left, slightly below the centre
        for (int i = 0; i < 3; ++i) QVERIFY2(d->iconImage(i) != before[std::size_t(i)], qPrintable(QString("style %1's sphere follows the light").arg(i)));
        QVERIFY2(!d->previewImage().isNull(), "the release rendered the case with the library");
        d->grab().save(QDir::temp().filePath("trephine-test-gui-designer.png"));
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-designer-window.png"));
        // Undo the drag (one edit), save, reopen exactly, and a bad file leaves the library.
        d->undo();
        QVERIFY(glm::length(d->library().light - light0) < 1e-6f);
        d->redo();
        // A range dragged on the histogram: the bone range's lower edge from 250 to 320 HU, as one
        // edit, the preview following.
        {
            QLabel* h = d->histogram();
            const int n0 = d->previewCount();
            const QPoint p0(trephine::stylefx::DesignerWidget::histogramX(250.0f), 40), p1(trephine::stylefx::DesignerWidget::histogramX(320.0f), 40);
            QMouseEvent hp(QEvent::MouseButtonPress, p0, h->mapToGlobal(p0), Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
            QApplication::sendEvent(h, &hp);
            for (const QPoint q : {QPoint((p0.x() + p1.x()) / 2, 40), p1}) {
                QMouseEvent hm(QEvent::MouseMove, q, h->mapToGlobal(q), Qt::NoButton, Qt::LeftButton, Qt::NoModifier);
                QApplication::sendEvent(h, &hm);
            }
            QMouseEvent hr(QEvent::MouseButtonRelease, p1, h->mapToGlobal(p1), Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
            QApplication::sendEvent(h, &hr);
            const auto& bone = d->library().ct.ranges[1];
            QVERIFY2(std::abs(bone.lo - 320.0f) < 0.01f && std::abs(bone.hi - 3000.0f) < 0.01f,
                     qPrintable(QString("bone range %1..%2 after the drag").arg(bone.lo).arg(bone.hi)));
            QTRY_VERIFY(d->previewCount() > n0);
            d->undo();
            QVERIFY2(std::abs(d->library().ct.ranges[1].lo - 250.0f) < 0.01f, "the drag is one edit");
            d->redo();
        }
        // A held material slider updates the sphere and the preview live, as one undo step.
        {
            d->select(2);
            auto* spec = d->findChild<QSlider*>("styleSpecular");
            QVERIFY(spec != nullptr);
            const float specBefore = d->library().styles[2].specular;
            const int n0 = d->previewCount();
            spec->setSliderDown(true);
            spec->setValue(10);
            spec->setValue(20);
            QTRY_VERIFY(d->previewCount() > n0);
            QVERIFY(std::abs(d->library().styles[2].specular - 0.2f) < 1e-6f);
            spec->setSliderDown(false);
            d->undo();
            QVERIFY2(std::abs(d->library().styles[2].specular - specBefore) < 1e-6f, "the held slider's moves are one edit");
            d->redo();
        }
        QTemporaryDir dir;
        QVERIFY(d->saveAs(dir.filePath("lib.json")));
        QVERIFY(!d->isModified());
        const std::string saved = trephine::stylefx::toJson(d->library());
        QVERIFY(d->open(dir.filePath("lib.json")));
        QCOMPARE(QString::fromStdString(trephine::stylefx::toJson(d->library())), QString::fromStdString(saved));
        QFile bad(dir.filePath("bad.json"));
        QVERIFY(bad.open(QIODevice::WriteOnly));
        bad.write("{]");
        bad.close();
        QVERIFY(!d->open(dir.filePath("bad.json")));
        QVERIFY(d->lastError().contains("bad.json"));
        if (auto* box = d->findChild<QMessageBox*>("styleError")) box->accept();
        QCOMPARE(QString::fromStdString(trephine::stylefx::toJson(d->library())), QString::fromStdString(saved));
        m_window->setMode(Mode::Planning);
    }

    void viewStylesShadeThe3DPaneWithTheDesignersLibrary() {
        QVERIFY(m_window->openCase(m_case));
        m_window->setMode(Mode::Planning);
        auto* v = m_window->view3d();
        m_window->styleDesigner()->setLibrary(trephine::stylefx::defaultLibrary());
        QAction* styles = m_window->stylesAction();
        QVERIFY(styles != nullptr);
        styles->setChecked(false);
        m_window->volumeScene()->resetCamera();
        auto frame = [&] {
            const int n = v->renderCount();
            v->requestRender();
            [&] { QTRY_VERIFY_WITH_TIMEOUT(v->renderCount() > n, 30000); }();
            return v->grabFramebuffer();
        };
        const QImage plain = frame();
        QVERIFY(!m_window->volumeScene()->mapper()->GetLastRenderStyled());
        styles->setChecked(true);
        const QImage styled = frame();
        QVERIFY2(m_window->volumeScene()->mapper()->GetLastRenderStyled(), "View > Styles shades the 3D pane with the library");
        styled.save(QDir::temp().filePath("trephine-test-gui-3d-styles.png"));
        m_window->saveScreenshot(QDir::temp().filePath("trephine-test-gui-planning-styles.png"));
        auto meanDiff = [](const QImage& a, const QImage& b) {
            double s = 0;
            const QImage x = a.convertToFormat(QImage::Format_RGB888), y = b.convertToFormat(QImage::Format_RGB888);
            for (int r = 0; r < x.height(); ++r)
                for (int c = 0; c < x.width() * 3; ++c) s += std::abs(int(x.constScanLine(r)[c]) - int(y.constScanLine(r)[c]));
            return s / (3.0 * x.width() * x.height());
        };
        const double dStyles = meanDiff(plain, styled);
        qInfo("View > Styles: mean |difference| %.1f of 255 over the 3D pane", dStyles);
        QVERIFY2(dStyles > 3.0, qPrintable(QString("styles changed the picture by %1").arg(dStyles)));
        // An edit in the designer reaches the 3D pane: the skin turned green.
        auto* d = m_window->styleDesigner();
        auto lib = d->library();
        lib.styles[std::size_t(lib.indexOf("skin"))].colour = glm::vec3(0.1f, 0.9f, 0.1f);
        d->apply(lib);
        const QImage green = frame();
        auto greenness = [](const QImage& im) {
            double g = 0;
            const QImage x = im.convertToFormat(QImage::Format_RGB888);
            for (int r = 0; r < x.height(); ++r)
                for (int c = 0; c < x.width(); ++c) {
                    const uchar* p = x.constScanLine(r) + 3 * c;
                    g += std::max(0, int(p[1]) - std::max(int(p[0]), int(p[2])));
                }
            return g / (x.width() * x.height());
        };
        QVERIFY2(greenness(green) > greenness(styled) + 1.0, "the designer's edit shows in the 3D pane");
        d->undo();
        styles->setChecked(false);
        frame();
        QVERIFY(!m_window->volumeScene()->mapper()->GetLastRenderStyled());
    }

    void cleanupTestCase() { m_window.reset(); }

  private:
    QString m_case;
    std::unique_ptr<MainWindow> m_window;
};

int main(int argc, char** argv) {
    QSurfaceFormat fmt;
    fmt.setVersion(3, 2);
    fmt.setProfile(QSurfaceFormat::CoreProfile);
    fmt.setDepthBufferSize(24);
    fmt.setStencilBufferSize(8);
    QSurfaceFormat::setDefaultFormat(fmt);
    QApplication app(argc, argv);
    TestGui t;
    return QTest::qExec(&t, argc, argv);
}

#include "test_gui.moc"
