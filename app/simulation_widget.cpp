// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/simulation_widget.h"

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
#include "planning/brain/mesh_vtu.h"
#include "planning/case/patient_case.h"
#include "simulation/brain/brain_sim.h"
#include "viewer/core/brain_layer.h"
#include "app/simulation.h"
#include "simulation/common/atomic_file.h"
#include "simulation/devices/hid_device.h"
#include "simulation/devices/input_device.h"
#include "simulation/haptics/haptic_loop.h"
#include "viewer/core/scenes.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {

/// The script's poses until it ends, then the live device's, once the UI has put the live device
/// where the script left the tool (no jump).
class SimulationWidget::HandOverDevice : public devices::InputDevice {
  public:
    HandOverDevice(drill::Trajectory t, devices::InputDevice& live) : m_script(std::move(t)), m_live(live), m_end(m_script.trajectory().duration()) {}
    devices::DeviceState poll(double t) override {
        if (m_handedOver.load()) return m_live.poll(t);
        devices::DeviceState s = m_script.poll(std::min(t, m_end));
        if (t >= m_end) {
            s.buttons = 0; // the script let go: drill off, no flap button held
            m_ended.store(true);
        }
        return s;
    }
    void setForce(const glm::dvec3& f) override { (m_handedOver.load() ? m_live : static_cast<devices::InputDevice&>(m_script)).setForce(f); }
    std::string name() const override { return "scripted trajectory, then " + m_live.name(); }
    bool ended() const { return m_ended.load(); }
    void handOver() { m_handedOver.store(true); }
    bool handedOver() const { return m_handedOver.load(); }
    drill::ToolPose lastPose() const { return m_script.trajectory().at(m_script.trajectory().samples.front().t + m_end).pose(); }

  private:
    devices::ScriptedDevice m_script;
    devices::InputDevice& m_live;
    double m_end;
    std::atomic<bool> m_ended{false}, m_handedOver{false};
};

namespace {
/// The trainer view's up: the head's superior direction across the outward normal (anterior when
/// the entry is at the top of the head).
glm::dvec3 trainerUp(const glm::dvec3& out) {
    const glm::dvec3 ref = std::abs(out.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
    return glm::normalize(ref - out * glm::dot(ref, out));
}
} // namespace

bool SimulationWidget::scriptRunning() const { return m_handOver && !m_handOver->handedOver(); }

struct SimulationWidget::BrainBuild {
    std::unique_ptr<brainsim::BrainSimulator> sim;
    TetMesh mesh;
    Image mri;
    std::string error;
};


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
    m_menu = new BurrMenu(m_view);
    {
        std::vector<std::string> names;
        for (const viewer::BurrSpec& b : viewer::standardBurrs()) names.push_back(b.name);
        m_menu->setBurrs(names);
    }
    m_timer = new QTimer(this);
    m_timer->setInterval(33);
    connect(m_timer, &QTimer::timeout, this, [this] { frame(); });
    setFocusPolicy(Qt::StrongFocus);
}

SimulationWidget::~SimulationWidget() {
    if (m_loop) m_loop->stop();
    stopBrain();
}

void SimulationWidget::startBrain() {
    if (m_brainThread || m_brainBuild.valid() || !m_setup || m_setup->caseDir.empty()) return;
    if (!std::filesystem::exists(std::filesystem::path(m_setup->caseDir) / "brain.vtu")) {
        m_brainMessage = "The case has no brain model: the brain stays still (build it: trephine case register).";
        return;
    }
    m_brainMessage = "Opening the brain to touch: building its FEM…";
    const CraniotomySetup setup = *m_setup;
    brainsim::BrainParams p;
    p.regionRadiusMm = m_brainRadius;
    // Leave a core to the haptic loop and one to rendering where there are few.
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    p.threads = int(hw <= 4 ? 1 : hw - 2);
    m_brainBuild = std::async(std::launch::async, [setup, p] {
        auto b = std::make_shared<BrainBuild>();
        try {
            b->mesh = brain::readVtu((std::filesystem::path(setup.caseDir) / "brain.vtu").string());
            b->sim = makeBrainSimulator(b->mesh, setup, p);
            b->mri = PatientCase::open(setup.caseDir).mri();
        } catch (const std::exception& e) {
            b->error = e.what();
        }
        return b;
    });
}

void SimulationWidget::pollBrain() {
    if (m_brainBuild.valid() && m_brainBuild.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
        const std::shared_ptr<BrainBuild> b = m_brainBuild.get();
        if (!b->error.empty() || !b->sim) {
            m_brainMessage = "The brain cannot be touched: " + QString::fromStdString(b->error);
            return;
        }
        const int dyn = b->sim->dynamicElements(), all = b->sim->brainElements();
        const QString backend = b->sim->solver().backendName();
        try {
            auto layer = std::make_unique<viewer::BrainLayer>();
            layer->setBrain(b->mesh, b->mri);
            layer->attach(m_view->renderer());
            m_brainLayer = std::move(layer);
        } catch (const std::exception& e) {
            m_brainMessage = QString("The brain cannot be drawn: %1").arg(e.what());
        }
        m_brainThread = std::make_unique<brainsim::BrainThread>(std::move(b->sim));
        m_brainThread->start();
        m_sim->setBrain(m_brainThread.get());
        m_brainMessage = QString("The brain is open to touch: its FEM runs on %1 of %2 elements near the opening (%3)")
                             .arg(dyn)
                             .arg(all)
                             .arg(backend);
    }
    if (m_brainThread && m_brainLayer) {
        std::vector<glm::vec3> pos;
        if (m_brainThread->latestPositions(pos)) m_brainLayer->setPositions(pos);
    }
}

void SimulationWidget::stopBrain() {
    if (m_sim) m_sim->setBrain(nullptr);
    if (m_brainBuild.valid()) m_brainBuild.wait();
    m_brainBuild = {};
    if (m_brainThread) m_brainThread->stop();
    m_brainThread.reset();
    if (m_brainLayer) m_brainLayer->detach();
    m_brainLayer.reset();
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
    if (m_loop) m_loop->requestLiftFlap();
}

void SimulationWidget::setSkinVisible(bool on) {
    m_skin = on;
    if (m_scene) m_scene->setPreset(viewer::builtinPreset(on ? "CT-Skin" : "CT-Bone"));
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

bool SimulationWidget::running() const { return m_loop && m_loop->running(); }

void SimulationWidget::start(const CraniotomySetup& setup, const std::string& reportPath) {
    if (m_loop) m_loop->stop();
    stopBrain();
    m_brainMessage.clear();
    m_setup = std::make_unique<CraniotomySetup>(setup);
    m_reportPath = reportPath;
    m_work = std::make_unique<Image>(setup.ct);
    m_bone = std::make_unique<drill::BoneField>(setup.ct);
    m_sim = std::make_unique<drill::DrillSimulator>(*m_bone);
    configureSimulator(*m_sim, *m_setup, viewer::standardBurrs()[m_burr]);
    m_scene = std::make_unique<viewer::VolumeScene>(m_view->renderer());
    m_scene->setImage(*m_work, viewer::builtinPreset(m_skin ? "CT-Skin" : "CT-Bone"));
    m_scene->setMode(viewer::VolumeMode::Isosurface);
    m_scene->setSampleDistance(1.0);
    if (m_setup->craniotomy) {
        viewer::TrajectoryOverlay o;
        o.entry = m_setup->craniotomy->centre;
        o.target = m_setup->craniotomy->centre - m_setup->craniotomy->normal * 60.0;
        o.craniotomyRadiusMm = m_setup->craniotomy->radiusMm;
        m_scene->setTrajectories({o});
    }
    resetView();
    vtkCamera* cam = m_view->renderer()->GetActiveCamera();
    const glm::dvec3 out = m_setup->outward, up = trainerUp(out);
    // The burr waits 10 mm outside the entry; the trainee brings it down.
    m_axis = glm::normalize(out + 0.45 * up);
    m_target = m_setup->entry + out * 10.0;
    m_depthMm = 0.0;
    m_aim.reset();
    m_flapAttempts = 0;
    m_flapLifted = false;
    m_drillOn = false;
    m_removed = 0;
    m_sim->reset({m_target, m_axis});
    m_scene->setDrill(viewer::standardBurrs()[m_burr], toolMatrix({m_target, m_axis}));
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
        m_spaceMouse = std::make_unique<devices::SpaceMouseDevice>(std::move(m_hid), drill::ToolPose{m_target, m_axis}, cfg);
        m_hidSet = false;
        // Give it a moment to open, so the session does not start paused for nothing.
        for (int i = 0; i < 50 && !m_spaceMouse->connected(); ++i) QThread::msleep(10);
    }
    devices::InputDevice& live = m_spaceMouse ? static_cast<devices::InputDevice&>(*m_spaceMouse) : *m_device;
    devices::InputDevice* dev = &live;
    m_handOver.reset();
    if (m_script && m_script->samples.size() >= 2) {
        m_handOver = std::make_unique<HandOverDevice>(std::move(*m_script), live);
        dev = m_handOver.get();
        m_sim->reset(m_handOver->poll(0.0).pose); // where the script begins
    }
    m_script.reset();
    m_loop = std::make_unique<haptics::HapticLoop>(*m_sim, *dev);
    m_loop->setRecording(true);
    m_loop->start();
    m_timer->start();
    frame();
}

drill::SessionReport SimulationWidget::finish() {
    drill::SessionReport r;
    if (!m_loop) return r;
    m_loop->stop();
    m_timer->stop();
    frame();
    const haptics::HapticTiming& tm = m_loop->timing();
    r = drill::makeReport(*m_sim, m_loop->sessionTime(), 1e-3, m_setup->craniotomy.has_value(),
                          viewer::standardBurrs()[m_burr].name);
    r.rateHz = tm.costUs.empty() ? 0.0 : 1e6 / std::max(1.0, drill::percentile(tm.periodUs, 50));
    r.periodP50Us = drill::percentile(tm.periodUs, 50);
    r.periodP99Us = drill::percentile(tm.periodUs, 99);
    r.periodMaxUs = drill::percentile(tm.periodUs, 100);
    r.costP50Us = drill::percentile(tm.costUs, 50);
    r.costP99Us = drill::percentile(tm.costUs, 99);
    if (!m_setup->note.empty()) r.warnings = m_setup->note + "; " + r.warnings;
    stopBrain(); // after the report took the brain's figures
    QString text = QString::fromStdString(r.text());
    if (!m_reportPath.empty()) {
        try {
            writeTextAtomically(m_reportPath, r.toJson());
            text += QString("Report saved to %1").arg(QString::fromStdString(m_reportPath));
            // The session's recording, next to the report: `trephine sim replay` reruns it.
            if (m_loop->recording().samples.size() >= 2) {
                const std::string rec = m_reportPath.substr(0, m_reportPath.rfind('.')) + "_trajectory.csv";
                drill::writeTrajectoryCsv(m_loop->recording(), rec);
                text += QString("; recording %1").arg(QString::fromStdString(rec));
            }
        } catch (const std::exception& e) {
            text += QString("The report could not be saved: %1").arg(e.what());
        }
    }
    m_overlay->setText(text);
    m_overlay->adjustSize();
    emit finished(text);
    return r;
}

void SimulationWidget::setBurr(std::size_t index) {
    const auto burrs = viewer::standardBurrs();
    m_burr = std::min(index, burrs.size() - 1);
    if (m_loop) m_loop->setBurr(burrGeometry(burrs[m_burr]));
    if (m_scene) m_scene->setDrill(burrs[m_burr], toolMatrix({m_target, m_axis}));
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
    if (!m_scene || !m_work) return false;
    vtkRenderer* ren = m_view->renderer();
    auto world = [&](double z) {
        ren->SetDisplayPoint(x, y, z);
        ren->DisplayToWorld();
        const double* w = ren->GetWorldPoint();
        return glm::dvec3(w[0] / w[3], w[1] / w[3], w[2] / w[3]);
    };
    const glm::dvec3 a = world(0.0), b = world(1.0);
    const glm::dvec3 dir = glm::normalize(b - a);
    // March the session's CT (this thread's copy) to the first bone, then bisect the crossing.
    double prev = -1, t = 0;
    const double len = std::min(glm::length(b - a), 2000.0);
    // Once the brain is open to touch, its surface (the brain mask, at rest) stops the aim too.
    const Image* brainMask = m_brainThread && m_setup->brainMask ? &*m_setup->brainMask : nullptr;
    // While drilling, the wheel's depth counts from the skull as it was (the original CT): the burr
    // goes as deep as the trainee presses, not on through a groove that is already through.
    const Image& bone = m_brainThread ? *m_work : m_setup->ct;
    auto solid = [&](const glm::dvec3& p) {
        return bone.samplePatient(p, -1000.0) >= 400.0 || (brainMask && brainMask->samplePatient(p, 0.0) >= 0.5);
    };
    for (t = 0; t < len; t += 0.4) {
        if (solid(a + dir * t)) break;
        prev = t;
    }
    if (t >= len || prev < 0) return false;
    double lo = prev, hi = t;
    for (int i = 0; i < 20; ++i) {
        const double mid = 0.5 * (lo + hi);
        (solid(a + dir * mid) ? hi : lo) = mid;
    }
    const glm::dvec3 surface = a + dir * hi;
    vtkCamera* cam = ren->GetActiveCamera();
    double up[3];
    cam->GetViewUp(up);
    m_axis = glm::normalize(-dir + 0.45 * glm::dvec3(up[0], up[1], up[2]));
    m_target = surface - m_axis * depthMm; // the tip pressed along the tool into the bone
    m_aim = Aim{surface, m_axis, depthMm};
    publishDevice();
    return true;
}

double SimulationWidget::boneRemovedMm3() const { return m_removed; }

QString SimulationWidget::overlayText() const { return m_overlay->text(); }

void SimulationWidget::frame() {
    if (!m_loop || !m_scene) return;
    // Bone the haptic thread removed → the session's CT copy → the 3D texture (that box only).
    drill::BoneField::Delta d;
    drill::VoxelBox box;
    while (m_loop->boneChanges().pop(d)) m_bone->writeDelta(*m_work, m_setup->ct, d, box);
    if (!box.empty()) m_scene->updateVoxels(*m_work, box.lo, box.hi);
    haptics::HapticSnapshot snap;
    if (m_loop->latest(snap)) {
        m_scene->setDrill(viewer::standardBurrs()[m_burr], toolMatrix(snap.tick.proxy));
        m_force = snap.tick.force;
        m_brainForce = snap.tick.brainForce;
        m_drillRunning = snap.drillOn; // as the device says (a script or the SpaceMouse's button)
        m_time = snap.time;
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
    drill::FlapResult flap;
    if (m_loop->lastFlap(flap)) {
        m_flapMessage = QString::fromStdString(flap.message);
        m_flapFrames = 200; // about 6 s
        ++m_flapAttempts;
        m_flapLifted = m_flapLifted || flap.lifted;
        if (flap.lifted) startBrain(); // the FEM only now: while drilling the brain only warns
    }
    pollBrain();
    if (m_handOver && m_handOver->ended() && !m_handOver->handedOver()) {
        const drill::ToolPose p = m_handOver->lastPose();
        m_target = p.tip;
        m_axis = p.axis;
        m_drillOn = false;
        m_depthMm = 0.0;
        publishDevice();
        m_handOver->handOver();
    }
    if (m_flapFrames > 0 && --m_flapFrames == 0) m_flapMessage.clear();
    const double f = glm::length(m_force);
    const int bars = int(std::lround(std::clamp(f / 4.0, 0.0, 1.0) * 20));
    QString warn;
    if (m_paused) warn += "PAUSED: the input device was lost or faulted — force is off. R resumes.\n";
    if (m_brainWarning && (m_drillOn || !m_brainThread)) warn += "WARNING: the burr touches the brain!\n";
    if (!m_brainMessage.isEmpty()) warn += m_brainMessage + "\n";
    if (m_brainThread) {
        warn += QString("brain: force %1 N, FEM at %2x real time, %3 steps\n")
                    .arg(glm::length(m_brainForce), 0, 'f', 3)
                    .arg(m_brainThread->realTimeFactor(), 0, 'f', 2)
                    .arg(m_brainThread->steps());
        if (m_brainThread->failed()) warn += "The brain's FEM stopped: " + QString::fromStdString(m_brainThread->failure()) + "\n";
    }
    if (m_breach && (m_drillOn || !m_brainThread)) warn += "WARNING: past the inner table (dura)!\n";
    if (!m_setup->note.empty()) warn += QString::fromStdString(m_setup->note) + "\n";
    if (!m_flapMessage.isEmpty()) warn += m_flapMessage + "\n";
    if (m_spaceMouse) warn += "device: " + QString::fromStdString(m_spaceMouse->status()) + "\n";
    m_overlay->setText(QString("%1  [%2]   drill %3\nforce %4 N  %5\nbone removed %9 mm³   time %6 s   press %7 mm\n"
                               "(mouse: aim, wheel: press, Space: drill, Tab/1-9: burr, F: lift flap, K: skin, "
                               "right-drag/arrows: view, Home: reset, End: finish, Esc: planning)\n%8")
                           .arg(QString::fromStdString(viewer::standardBurrs()[m_burr].name))
                           .arg(m_burr + 1)
                           .arg(m_drillOn || m_drillRunning ? "ON" : "off")
                           .arg(f, 0, 'f', 2)
                           .arg(QString(bars, QChar('|')) + QString(20 - bars, QChar('.')))
                           .arg(m_time, 0, 'f', 1)
                           .arg(m_depthMm, 0, 'f', 1)
                           .arg(warn)
                           .arg(m_removed, 0, 'f', 0));
    m_overlay->adjustSize();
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
        else if (e->key() == Qt::Key_Space) setDrillOn(!m_drillOn);
        else if (e->key() >= Qt::Key_1 && e->key() <= Qt::Key_9) setBurr(std::size_t(e->key() - Qt::Key_1));
        else if (e->key() == Qt::Key_BracketLeft) setBurr(m_burr > 0 ? m_burr - 1 : 0);
        else if (e->key() == Qt::Key_BracketRight) setBurr(m_burr + 1);
        else if (e->key() == Qt::Key_R && m_loop) m_loop->resume();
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
