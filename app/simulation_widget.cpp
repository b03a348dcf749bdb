// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/simulation_widget.h"

#include "stylefx/render/packed_styles.h"
#include "app/training/history.h"

#include <algorithm>
#include <cmath>

#include <QKeyEvent>
#include <QLabel>
#include <QMouseEvent>
#include <QThread>
#include <QTimer>
#include <QVBoxLayout>
#include <QWheelEvent>

#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <filesystem>

#include "app/burr_menu.h"
#include "app/simulation.h"
#include "simulation/brain/brain_sim.h"
#include "simulation/common/error.h"
#include "simulation/image/ray_march.h"
#include "viewer/core/brain_layer.h"
#include "simulation/devices/hid_device.h"
#include "simulation/devices/input_device.h"
#include "simulation/haptics/haptic_loop.h"
#include "app/quality_control.h"
#include "viewer/core/scenes.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {

using session::trainerUp;

bool SimulationWidget::scriptRunning() const { return m_session && m_session->scriptRunning(); }

SimulationWidget::SimulationWidget(QWidget* parent) : QWidget(parent) {
    auto* lay = new QVBoxLayout(this);
    lay->setContentsMargins(0, 0, 0, 0);
    m_view = new viewer::VtkViewWidget(this);
    m_view->setObjectName("view_simulation");
    m_view->setMouseTracking(true);
    m_view->installEventFilter(this);
    lay->addWidget(m_view);
    m_overlay = new QLabel(m_view);
    m_overlay->setObjectName("simulationOverlay");
    m_overlay->setStyleSheet("QLabel { background: rgba(10, 12, 16, 170); color: #e8ecf0; padding: 8px; "
                             "font-family: monospace; border-radius: 4px; }");
    m_overlay->move(12, 12);
    m_overlay->setText("No session: plan an entry, then Plan ▸ Start simulation.");
    m_overlay->adjustSize();
    m_tintLegend = new QLabel(m_view);
    m_tintLegend->setObjectName("displacementTintLegend");
    m_tintLegend->setStyleSheet("QLabel { background: qlineargradient(x1:0, y1:0, x2:1, y2:0, stop:0 rgba(120, 120, 120, 200), "
                                "stop:1 rgba(230, 46, 20, 230)); color: white; padding: 4px 8px; border-radius: 4px; font: 12px; }");
    m_tintLegend->hide();
    // The skull's knobs for the frame budget (the main window's View ▸ Quality settings, taken
    // at each start), the readout top right.
    m_quality = new QualityController(m_view, nullptr, nullptr, this);
    m_quality->setReadoutTopRight(true);
    m_menu = new BurrMenu(m_view);
    {
        std::vector<std::string> names;
        for (const drill::BurrSpec& b : drill::standardBurrs()) names.push_back(b.name);
        m_menu->setBurrs(names);
    }
    m_timer = new QTimer(this);
    m_timer->setInterval(33);
    connect(m_timer, &QTimer::timeout, this, [this] { frame(); });
    setFocusPolicy(Qt::StrongFocus);
}

SimulationWidget::~SimulationWidget() { stopSession(); }

void SimulationWidget::stopSession() {
    if (m_session) m_session->stop();
    if (m_brainLayer) m_brainLayer->detach();
    m_brainLayer.reset();
    if (m_tintLegend) m_tintLegend->hide();
}

void SimulationWidget::setHidBackend(std::unique_ptr<devices::HidBackend> b) {
    m_hid = std::move(b);
    m_hidSet = true;
}

QString SimulationWidget::deviceName() const {
    if (m_spaceMouse) return QString::fromStdString(m_spaceMouse->name());
    return "mouse and keyboard";
}

void SimulationWidget::liftFlap() {
    if (m_session) m_session->requestLiftFlap();
}

void SimulationWidget::setSkinVisible(bool on) {
    m_skin = on;
    if (m_scene) m_scene->setPreset(viewer::builtinPreset(on ? "CT-Skin" : "CT-Bone"));
    if (m_view) m_view->requestRender();
}

void SimulationWidget::setDisplacementTint(double mm) {
    m_tintMm = std::max(0.0, mm);
    if (m_brainLayer) m_brainLayer->params().tintMm = float(m_tintMm);
    if (m_tintMm > 0) {
        // The ray caster blends toward its tint colour by up to 80 % at kTintMm and more.
        m_tintLegend->setText(QString("brain moved:  0 mm  \u2192  %1 mm and more  (D: off)").arg(m_tintMm, 0, 'f', 0));
        m_tintLegend->adjustSize();
        m_tintLegend->move(12, m_overlay->y() + m_overlay->height() + 8);
    }
    m_tintLegend->setVisible(m_tintMm > 0 && m_brainLayer);
    if (m_view) m_view->requestRender();
}

void SimulationWidget::setStyles(const std::optional<stylefx::StyleLibrary>& library) {
    m_styles = library;
    m_ctStyles.reset();
    m_mriStyles.reset();
    try {
        if (library && !library->ct.ranges.empty()) m_ctStyles = stylefx::pack(*library, library->ct);
        if (library && !library->mri.ranges.empty()) m_mriStyles = stylefx::pack(*library, library->mri);
    } catch (const std::exception& e) {
        m_brainMessage = QString("Styles cannot be used: %1").arg(e.what());
    }
    applyStyles();
}

bool SimulationWidget::skullStyled() const { return m_scene && m_scene->mapper()->GetLastRenderStyled(); }
bool SimulationWidget::brainStyled() const { return m_brainLayer && m_brainLayer->styled(); }

void SimulationWidget::applyStyles() {
    try {
        if (m_scene) m_scene->setStyles(m_ctStyles ? &*m_ctStyles : nullptr);
        if (m_brainLayer) m_brainLayer->setStyles(m_mriStyles ? &*m_mriStyles : nullptr);
    } catch (const std::exception& e) {
        m_brainMessage = QString("Styles cannot be used: %1").arg(e.what());
    }
    if (m_view) m_view->requestRender();
}

void SimulationWidget::openMenu() {
    m_menu->open(int(m_burr));
}

void SimulationWidget::closeMenu(bool take) {
    if (!m_menu->isOpen()) return;
    m_menu->close();
    m_menuByDevice = false;
    if (take) setBurr(std::size_t(m_menu->selected()));
}

bool SimulationWidget::running() const { return m_session && m_session->running(); }

double SimulationWidget::sessionClock() const {
    const auto* j = m_session ? m_session->journal() : nullptr;
    return m_time + (j ? j->timeOffset() : 0.0);
}

void SimulationWidget::start(const CraniotomySetup& setup, const std::string& reportPath) {
    stopSession();
    m_flapAttempts = 0;
    m_flapLifted = false;
    m_session.reset();
    m_quality->setScene(nullptr);
    m_scene.reset();
    m_brainMessage.clear();
    m_setup = std::make_unique<CraniotomySetup>(setup);
    m_reportPath = reportPath;
    m_startedAt = training::isoNow();
    session::SessionOptions so;
    so.burr = m_burr;
    // A live session measures its FEM region when the brain opens; a resumed session's replayed
    // prelude (deterministic) runs on the default region and goes on with it.
    so.brainParams.regionRadiusMm = m_brainRadius >= 0 ? m_brainRadius : 35.0;
    so.chooseBrainRegion = true;
    so.regionChoice.forcedRadiusMm = m_brainRadius;
    if (!m_journalFolder.empty()) so.journalPath = (std::filesystem::path(m_journalFolder) / "recording.csv").string();
    m_session = makeCaseSession(*m_setup, so);
    if (m_prelude && m_prelude->samples.size() >= 2) {
        std::vector<drill::FlapResult> flaps;
        m_session->replay(*m_prelude, {}, &flaps);
        m_session->takeBoneChanges(); // into the drilled CT the scene is made from below
        m_flapAttempts = int(flaps.size());
        for (const drill::FlapResult& f : flaps) m_flapLifted = m_flapLifted || f.lifted;
    }
    m_prelude.reset();
    m_scene = std::make_unique<viewer::VolumeScene>(m_view->renderer());
    m_scene->setImage(m_session->drilledCt(), viewer::builtinPreset(m_skin ? "CT-Skin" : "CT-Bone"));
    m_scene->setMode(viewer::VolumeMode::Isosurface);
    m_scene->setSampleDistance(1.0);
    applyStyles();
    m_quality->setScene(m_scene.get());
    if (m_setup->craniotomy) {
        viewer::TrajectoryOverlay o;
        o.entry = m_setup->craniotomy->centre;
        o.target = m_setup->craniotomy->centre - m_setup->craniotomy->normal * 60.0;
        o.craniotomyRadiusMm = m_setup->craniotomy->radiusMm;
        m_scene->setTrajectories({o});
    }
    resetView();
    vtkCamera* cam = m_view->renderer()->GetActiveCamera();
    const glm::dvec3 up = trainerUp(m_setup->outward);
    // The burr waits 10 mm outside the entry; the trainee brings it down.
    const drill::ToolPose rest = m_session->restPose();
    m_axis = rest.axis;
    m_target = rest.tip;
    m_depthMm = 0.0;
    m_aim.reset();
    m_drillOn = false;
    m_removed = m_session->drill().stats().removedMm3;
    m_scene->setDrill(m_session->burr(), toolMatrix(rest));
    // The mouse's hand: at most 15 mm/s through bone (a burr is led slowly; the pointer jumps
    // between frames), 250 mm/s with the drill off.
    m_device = std::make_unique<devices::ManualDevice>(devices::ManualDevice::HandSpeed{15.0, 250.0});
    publishDevice();
    // A SpaceMouse when one is there and readable; mouse and keyboard otherwise (and always for
    // the camera-free aiming). The device moves in the view's frame: x right, y into the screen.
    m_spaceMouse.reset();
    if (!m_hidSet) m_hid = devices::makeHidapiBackend();
    m_flapMessage.clear();
    if (m_hid && !devices::SpaceMouseDevice::find(*m_hid).empty()) {
        double fp[3], pos[3];
        cam->GetFocalPoint(fp);
        cam->GetPosition(pos);
        const glm::dvec3 fwd = glm::normalize(glm::dvec3(fp[0] - pos[0], fp[1] - pos[1], fp[2] - pos[2]));
        const glm::dvec3 right = glm::normalize(glm::cross(fwd, up)), vup = glm::cross(right, fwd);
        devices::SpaceMouseConfig cfg;
        cfg.toPatient = glm::dmat3(right, fwd, vup);
        m_spaceMouse = std::make_unique<devices::SpaceMouseDevice>(std::move(m_hid), rest, cfg);
        m_hidSet = false;
        // Give it a moment to open, so the session does not start paused for nothing.
        for (int i = 0; i < 50 && !m_spaceMouse->connected(); ++i) QThread::msleep(10);
    }
    devices::InputDevice& live = m_spaceMouse ? static_cast<devices::InputDevice&>(*m_spaceMouse) : *m_device;
    std::optional<drill::Trajectory> script;
    if (m_script && m_script->samples.size() >= 2) script = std::move(*m_script);
    m_script.reset();
    m_session->start(live, std::move(script), rest);
    m_timer->start();
    frame();
}

drill::SessionReport SimulationWidget::finish() {
    drill::SessionReport r;
    if (!m_session || !m_session->loop()) return r;
    m_session->stop();
    m_timer->stop();
    frame();
    r = m_session->report();
    QString text = QString::fromStdString(r.text());
    if (!m_reportPath.empty()) {
        try {
            const std::string rec = m_session->save(r, m_reportPath);
            text += QString("Report saved to %1").arg(QString::fromStdString(m_reportPath));
            if (!rec.empty()) text += QString("; recording %1").arg(QString::fromStdString(rec));
            // Ended and saved: nothing is unfinished any more.
            if (!m_journalFolder.empty()) {
                std::error_code ec;
                std::filesystem::remove_all(m_journalFolder, ec);
                m_journalFolder.clear();
            }
        } catch (const std::exception& e) {
            text += QString("The report could not be saved: %1").arg(e.what());
        }
    }
    stopSession();
    m_overlay->setText(text);
    m_overlay->adjustSize();
    emit finished(text);
    return r;
}

void SimulationWidget::setBurr(std::size_t index) {
    m_burr = std::min(index, drill::standardBurrs().size() - 1);
    if (m_session) m_session->setBurr(m_burr);
    if (m_scene) m_scene->setDrill(drill::standardBurr(m_burr), toolMatrix({m_target, m_axis}));
}

void SimulationWidget::setDrillOn(bool on) {
    m_drillOn = on;
    publishDevice();
}

void SimulationWidget::publishDevice() {
    if (!m_device) return;
    devices::DeviceState s;
    s.pose = {m_target, m_axis};
    s.buttons = m_drillOn ? devices::DrillButton : 0u;
    m_device->set(s);
}

void SimulationWidget::resetView() {
    if (!m_setup) return;
    // The trainer's view: over the entry, a little from the front of the outward normal, so the
    // tool (tilted toward the view's up) does not hide its own tip.
    vtkCamera* cam = m_view->renderer()->GetActiveCamera();
    const glm::dvec3 out = m_setup->outward, up = trainerUp(out);
    const glm::dvec3 eye = m_setup->entry + glm::normalize(out - 0.35 * up) * 190.0;
    cam->SetFocalPoint(m_setup->entry.x, m_setup->entry.y, m_setup->entry.z);
    cam->SetPosition(eye.x, eye.y, eye.z);
    cam->SetViewUp(up.x, up.y, up.z);
    cam->SetViewAngle(30);
    m_elevationDeg = 0;
    m_view->renderer()->ResetCameraClippingRange();
    m_view->requestRender();
}

void SimulationWidget::orbit(double azimuthDeg, double elevationDeg) {
    if (!m_setup) return;
    vtkCamera* cam = m_view->renderer()->GetActiveCamera();
    // Not over the top: the view's up would flip.
    const double elevation = std::clamp(m_elevationDeg + elevationDeg, -75.0, 75.0);
    cam->Azimuth(azimuthDeg);
    cam->Elevation(elevation - m_elevationDeg);
    m_elevationDeg = elevation;
    cam->OrthogonalizeViewUp();
    m_view->renderer()->ResetCameraClippingRange();
    m_view->requestRender();
}

bool SimulationWidget::aimAt(int x, int y, double depthMm) {
    if (!m_scene || !m_session) return false;
    vtkRenderer* ren = m_view->renderer();
    const auto ray = viewer::viewRay(ren, x, y);
    if (!ray) return false;
    // Once the brain is open to touch, its surface (the brain mask, at rest) stops the aim too.
    const bool brainOpen = m_session->brainActive();
    const Image* brainMask = brainOpen && m_setup->brainMask ? &*m_setup->brainMask : nullptr;
    // While drilling, the wheel's depth counts from the skull as it was (the original CT): the burr
    // goes as deep as the trainee presses, not on through a groove that is already through.
    const BoneAt bone{brainOpen ? m_session->drilledCt() : m_setup->ct};
    MarchOptions m;
    m.tMax = std::min(ray->length, 2000.0);
    m.step = 0.4;
    m.bisections = 20;
    m.needOutsideFirst = true;
    const auto t = firstCrossing(ray->origin, ray->dir, m, [&](const glm::dvec3& p) {
        return bone(p) || (brainMask && InsideMask{*brainMask}(p));
    });
    if (!t) return false;
    const glm::dvec3 surface = ray->origin + ray->dir * *t;
    vtkCamera* cam = ren->GetActiveCamera();
    double up[3];
    cam->GetViewUp(up);
    m_axis = glm::normalize(-ray->dir + 0.45 * glm::dvec3(up[0], up[1], up[2]));
    m_target = surface - m_axis * depthMm; // the tip pressed along the tool into the bone
    m_aim = Aim{surface, m_axis, depthMm};
    publishDevice();
    return true;
}

double SimulationWidget::boneRemovedMm3() const { return m_removed; }

QString SimulationWidget::overlayText() const { return m_overlay->text(); }

void SimulationWidget::frame() {
    if (!m_session || !m_scene) return;
    const auto tickStart = std::chrono::steady_clock::now();
    struct TickClock { // adds this call's time to m_tickMs however it returns
        double& sum;
        std::chrono::steady_clock::time_point t0;
        ~TickClock() { sum += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(); }
    } tickClock{m_tickMs, tickStart};
    if (m_printFrames && m_view && m_view->renderCount() != m_printedRenders) {
        // The frame(s) the view rendered since the last tick (the last one's times).
        const auto now = std::chrono::steady_clock::now();
        const double wall = m_printedRenders > 0 ? std::chrono::duration<double, std::milli>(now - m_lastPrintedFrame).count() /
                                                       double(m_view->renderCount() - m_printedRenders)
                                                 : 0.0;
        double b[5] = {0, 0, 0, 0, 0};
        if (m_brainLayer) {
            const viewer::BrainLayer::Timing& t = m_brainLayer->timing();
            b[0] = t.depthMs, b[1] = t.occluderMs, b[2] = t.castMs, b[3] = t.blendMs, b[4] = double(t.frames);
        }
        const double n = std::max(1.0, b[4] - m_brainMsPrinted[4]);
        double d[4];
        for (int i = 0; i < 4; ++i) d[i] = b[4] > m_brainMsPrinted[4] ? (b[i] - m_brainMsPrinted[i]) / n : 0.0;
        // tick: this widget's own work per rendered frame (session update, voxels to the scene,
        // overlay), the ticks since the last printed frame; the rest of wall is Qt's (events,
        // painting the widgets, composing the window).
        const double tick = (m_tickMs - m_tickMsPrinted) / double(m_view->renderCount() - m_printedRenders);
        m_tickMsPrinted = m_tickMs;
        std::printf("frame %d wall %.2f render %.2f brain %.2f depth %.2f occluder %.2f cast %.2f blend %.2f tick %.2f\n", m_view->renderCount(), wall,
                    m_view->lastRenderMs(), d[0] + d[1] + d[2] + d[3], d[0], d[1], d[2], d[3], tick);
        std::fflush(stdout);
        std::copy(b, b + 5, m_brainMsPrinted);
        m_printedRenders = m_view->renderCount();
        m_lastPrintedFrame = now;
    }
    // Bone the haptic thread removed → the session's drilled CT → the 3D texture (that box only).
    const session::SessionUpdate u = m_session->update();
    if (!u.bone.empty()) m_scene->updateVoxels(m_session->drilledCt(), u.bone.lo, u.bone.hi);
    // The picture moves without input events here (a script, a haptic device, the FEM): the
    // quality governor must hold the frame budget then, not refine as for a still view.
    bool moved = !u.bone.empty() || u.brainMoved;
    if (u.tick) {
        const haptics::HapticSnapshot& snap = *u.tick;
        moved = moved || glm::length(snap.tick.proxy.tip - m_lastProxy.tip) > 0.01 ||
                std::abs(glm::dot(snap.tick.proxy.axis, m_lastProxy.axis)) < 0.99999;
        m_lastProxy = snap.tick.proxy;
        m_scene->setDrill(m_session->burr(), toolMatrix(snap.tick.proxy));
        m_force = snap.tick.force;
        m_brainForce = snap.tick.brainForce;
        m_drillRunning = snap.drillOn; // as the device says (a script or the SpaceMouse's button)
        m_time = snap.time;
        if (m_printClock) {
            std::printf("session %.3f\n", sessionClock());
            std::fflush(stdout);
        }
        m_paused = snap.paused;
        m_brainWarning = snap.tick.brainContact;
        m_breach = snap.tick.cavityDepthMm > 0;
        m_removed = snap.removedMm3;
        // The SpaceMouse's menu button holds the burr menu open; its twist turns it.
        const bool menuHeld = (snap.device.buttons & devices::MenuButton) != 0;
        if (menuHeld && !m_menu->isOpen()) {
            openMenu();
            m_menuByDevice = true;
        }
        if (menuHeld && m_menuByDevice) m_menu->twist(snap.device.twist, m_timer->interval() * 1e-3);
        if (!menuHeld && m_menuByDevice) closeMenu(true);
    }
    if (moved) m_quality->sceneChanged();
    if (u.flap) {
        m_flapMessage = QString::fromStdString(u.flap->message);
        m_flapFrames = 200; // about 6 s
        ++m_flapAttempts;
        m_flapLifted = m_flapLifted || u.flap->lifted;
    }
    if (u.brainOpened) {
        // The brain through the opening, drawn by the tetrahedral ray caster.
        const session::BrainModel* b = m_session->brainModel();
        try {
            if (!b || !b->mri) throw Error("the case has no MRI");
            auto layer = std::make_unique<viewer::BrainLayer>();
            layer->setBrain(b->mesh, *b->mri);
            layer->attach(m_view->renderer());
            // On a GPU with the whole brain stepped, the ray caster reads the FEM's device buffer
            // (no positions through the host each frame); else the positions the FEM publishes.
            const auto buffer = m_session->brainDisplacementBuffer();
            if (layer->readDisplacementBuffer(buffer.u, buffer.onDevice)) m_session->stopPublishingBrainPositions();
            layer->params().tintMm = float(m_tintMm);
            m_brainLayer = std::move(layer);
            applyStyles();
            setDisplacementTint(m_tintMm); // the legend, where the tint is on
        } catch (const std::exception& e) {
            m_brainMessage = QString("The brain cannot be drawn: %1").arg(e.what());
        }
    }
    if (u.brainMoved && m_brainLayer && !m_brainLayer->readsDisplacementBuffer()) m_brainLayer->setPositions(m_session->brainPositions());
    if (!m_session->brainMessage().empty() && !m_brainMessage.startsWith("The brain cannot be drawn")) {
        QString msg = QString::fromStdString(m_session->brainMessage());
        msg[0] = msg[0].toUpper();
        m_brainMessage = msg;
    }
    if (u.scriptEnded) {
        m_target = u.scriptEnded->tip;
        m_axis = u.scriptEnded->axis;
        m_drillOn = false;
        m_depthMm = 0.0;
        publishDevice();
        m_session->handOver();
    }
    if (m_flapFrames > 0 && --m_flapFrames == 0) m_flapMessage.clear();
    const double f = glm::length(m_force);
    const int bars = int(std::lround(std::clamp(f / 4.0, 0.0, 1.0) * 20));
    QString warn;
    if (m_paused) warn += "PAUSED: the input device was lost or faulted — force is off. R resumes.\n";
    brainsim::BrainThread* brainThread = m_session->brainThread();
    if (m_brainWarning && (m_drillOn || !brainThread)) warn += "WARNING: the burr touches the brain!\n";
    if (!m_brainMessage.isEmpty()) warn += m_brainMessage + "\n";
    if (brainThread) {
        warn += QString("brain: force %1 N, FEM at %2x real time, %3 steps\n")
                    .arg(glm::length(m_brainForce), 0, 'f', 3)
                    .arg(brainThread->realTimeFactor(), 0, 'f', 2)
                    .arg(brainThread->steps());
        if (brainThread->failed()) warn += "The brain's FEM stopped: " + QString::fromStdString(brainThread->failure()) + "\n";
    }
    if (m_breach && (m_drillOn || !brainThread)) warn += "WARNING: past the inner table (dura)!\n";
    if (!m_setup->note.empty()) warn += QString::fromStdString(m_setup->note) + "\n";
    if (!m_flapMessage.isEmpty()) warn += m_flapMessage + "\n";
    if (m_spaceMouse) warn += "device: " + QString::fromStdString(m_spaceMouse->status()) + "\n";
    m_overlay->setText(QString("%1  [%2]   drill %3\nforce %4 N  %5\nbone removed %9 mm³   time %6 s   press %7 mm\n"
                               "(mouse: aim, wheel: press, Space: drill, Tab/1-9: burr, F: lift flap, K: skin, D: brain tint, "
                               "right-drag/arrows: view, Home: reset, End: finish, Esc: planning)\n%8")
                           .arg(QString::fromStdString(drill::standardBurr(m_burr).name))
                           .arg(m_burr + 1)
                           .arg(m_drillOn || m_drillRunning ? "ON" : "off")
                           .arg(f, 0, 'f', 2)
                           .arg(QString(bars, QChar('|')) + QString(20 - bars, QChar('.')))
                           .arg(m_time, 0, 'f', 1)
                           .arg(m_depthMm, 0, 'f', 1)
                           .arg(warn)
                           .arg(m_removed, 0, 'f', 0));
    m_overlay->adjustSize();
    if (m_tintLegend->isVisible()) m_tintLegend->move(12, m_overlay->y() + m_overlay->height() + 8);
    // A slow renderer (software OpenGL: seconds a frame) would hold the GUI thread all the time
    // and the pointer's moves and keys would wait for it: render at most half the time.
    if (!m_renderPacer.isValid() || double(m_renderPacer.elapsed()) >= 2.0 * m_view->lastRenderMs()) {
        m_view->requestRender();
        m_renderPacer.restart();
    }
}

bool SimulationWidget::eventFilter(QObject* watched, QEvent* event) {
    if (watched != m_view) return QWidget::eventFilter(watched, event);
    const double dpr = m_view->devicePixelRatioF();
    switch (event->type()) {
    case QEvent::MouseMove: {
        auto* e = static_cast<QMouseEvent*>(event);
        if (m_menu->isOpen()) {
            m_menu->pointAt(m_menu->mapFrom(m_view, e->position().toPoint()));
            return true;
        }
        if (m_orbitFrom && (e->buttons() & Qt::RightButton)) { // right-drag: look from another side
            const QPointF d = e->position() - *m_orbitFrom;
            m_orbitFrom = e->position();
            orbit(-0.4 * d.x(), 0.4 * d.y());
            return true;
        }
        m_mouse = e->position().toPoint();
        aimAt(int(e->position().x() * dpr), int((m_view->height() - e->position().y()) * dpr), m_depthMm);
        return true;
    }
    case QEvent::Wheel: {
        auto* e = static_cast<QWheelEvent*>(event);
        if (m_menu->isOpen()) {
            m_menu->step(e->angleDelta().y() > 0 ? -1 : 1);
            return true;
        }
        m_depthMm = std::clamp(m_depthMm + (e->angleDelta().y() > 0 ? 0.5 : -0.5), -5.0, 15.0);
        if (m_mouse) aimAt(int(m_mouse->x() * dpr), int((m_view->height() - m_mouse->y()) * dpr), m_depthMm);
        return true;
    }
    case QEvent::MouseButtonPress: {
        auto* e = static_cast<QMouseEvent*>(event);
        if (m_menu->isOpen()) closeMenu(e->button() == Qt::LeftButton);
        else if (e->button() == Qt::RightButton) m_orbitFrom = e->position();
        return true; // the left button does not move the camera: the pointer aims the burr
    }
    case QEvent::MouseButtonRelease:
        if (static_cast<QMouseEvent*>(event)->button() == Qt::RightButton) m_orbitFrom.reset();
        return true;
    case QEvent::MouseButtonDblClick:
        return true;
    case QEvent::KeyPress: {
        auto* e = static_cast<QKeyEvent*>(event);
        if (m_menu->isOpen()) { // the menu has the keys while it is open
            switch (e->key()) {
            case Qt::Key_Left: case Qt::Key_Up: m_menu->step(-1); break;
            case Qt::Key_Right: case Qt::Key_Down: m_menu->step(1); break;
            case Qt::Key_Return: case Qt::Key_Enter: case Qt::Key_Space: case Qt::Key_Tab: closeMenu(true); break;
            case Qt::Key_Escape: closeMenu(false); break;
            default: break;
            }
            return true;
        }
        if (e->key() == Qt::Key_Tab) openMenu();
        else if (e->key() == Qt::Key_F) liftFlap();
        else if (e->key() == Qt::Key_K) setSkinVisible(!m_skin);
        else if (e->key() == Qt::Key_D) setDisplacementTint(m_tintMm > 0 ? 0.0 : kTintMm);
        else if (e->key() == Qt::Key_Space) setDrillOn(!m_drillOn);
        else if (e->key() >= Qt::Key_1 && e->key() <= Qt::Key_9) setBurr(std::size_t(e->key() - Qt::Key_1));
        else if (e->key() == Qt::Key_BracketLeft) setBurr(m_burr > 0 ? m_burr - 1 : 0);
        else if (e->key() == Qt::Key_BracketRight) setBurr(m_burr + 1);
        else if (e->key() == Qt::Key_R && m_session) m_session->resume();
        else if (e->key() == Qt::Key_End) finish();
        else if (e->key() == Qt::Key_Escape) emit backToPlanning();
        else if (e->key() == Qt::Key_Left) orbit(5.0, 0.0);
        else if (e->key() == Qt::Key_Right) orbit(-5.0, 0.0);
        else if (e->key() == Qt::Key_Up) orbit(0.0, 5.0);
        else if (e->key() == Qt::Key_Down) orbit(0.0, -5.0);
        else if (e->key() == Qt::Key_Home) resetView();
        else if (e->key() == Qt::Key_F11) window()->setWindowState(window()->windowState() ^ Qt::WindowFullScreen);
        else return false;
        return true;
    }
    default: break;
    }
    return QWidget::eventFilter(watched, event);
}

} // namespace trephine::app
