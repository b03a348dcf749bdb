// SPDX-License-Identifier: GPL-2.0-or-later
// The real main window under Xvfb: modes, the four panes, VTK rendering inside Qt6, event
// forwarding to VTK's interactor, error dialogs and screenshots.
#include <QApplication>
#include <QDir>
#include <QMessageBox>
#include <QMouseEvent>
#include <QSurfaceFormat>
#include <QTemporaryDir>
#include <QTest>

#include <vtkCamera.h>
#include <vtkRenderer.h>

#include "app/main_window.h"
#include "viewer/core/brain_layer.h"
#include "tests/support/test_data.h"
#include "viewer/qt/vtk_view_widget.h"

using trephine::app::MainWindow;
using trephine::app::Mode;

namespace {
/// Fraction of pixels brighter than `lum` (0..255).
double brightFraction(const QImage& im, int lum) {
    if (im.isNull()) return 0;
    int n = 0;
    for (int y = 0; y < im.height(); ++y)
        for (int x = 0; x < im.width(); ++x) n += qGray(im.pixel(x, y)) > lum ? 1 : 0;
    return double(n) / (im.width() * im.height());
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
