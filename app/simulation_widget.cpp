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

#include "app/burr_menu.h"
#include "app/simulation.h"
#include "simulation/common/atomic_file.h"
#include "simulation/devices/hid_device.h"
#include "simulation/devices/input_device.h"
#include "simulation/haptics/haptic_loop.h"
#include "viewer/core/scenes.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {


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
    vtkCamera* cam = m_view->renderer()->GetActiveCamera();
    const glm::dvec3 out = m_setup->outward;
    const glm::dvec3 ref = std::abs(out.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
    const glm::dvec3 up = glm::normalize(ref - out * glm::dot(ref, out));
    const glm::dvec3 eye = m_setup->entry + glm::normalize(out - 0.35 * up) * 190.0;
    cam->SetFocalPoint(m_setup->entry.x, m_setup->entry.y, m_setup->entry.z);
    cam->SetPosition(eye.x, eye.y, eye.z);
    cam->SetViewUp(up.x, up.y, up.z);
    cam->SetViewAngle(30);
    m_view->renderer()->ResetCameraClippingRange();
    // The burr waits 10 mm outside the entry; the trainee brings it down.
    m_axis = glm::normalize(out + 0.45 * up);
    m_target = m_setup->entry + out * 10.0;
    m_depthMm = 0.0;
    m_drillOn = false;
    m_removed = 0;
    m_sim->reset({m_target, m_axis});
    m_scene->setDrill(viewer::standardBurrs()[m_burr], toolMatrix({m_target, m_axis}));
    m_device = std::make_unique<devices::ManualDevice>();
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
    devices::InputDevice& dev = m_spaceMouse ? static_cast<devices::InputDevice&>(*m_spaceMouse) : *m_device;
    m_loop = std::make_unique<haptics::HapticLoop>(*m_sim, dev);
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
    for (t = 0; t < len; t += 0.4) {
        const double v = m_work->samplePatient(a + dir * t, -1000.0);
        if (v >= 400.0) break;
        prev = t;
    }
    if (t >= len || prev < 0) return false;
    double lo = prev, hi = t;
    for (int i = 0; i < 20; ++i) {
        const double mid = 0.5 * (lo + hi);
        (m_work->samplePatient(a + dir * mid, -1000.0) >= 400.0 ? hi : lo) = mid;
    }
    const glm::dvec3 surface = a + dir * hi;
    vtkCamera* cam = ren->GetActiveCamera();
    double up[3];
    cam->GetViewUp(up);
    m_axis = glm::normalize(-dir + 0.45 * glm::dvec3(up[0], up[1], up[2]));
    m_target = surface - m_axis * depthMm; // the tip pressed along the tool into the bone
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
    }
    if (m_flapFrames > 0 && --m_flapFrames == 0) m_flapMessage.clear();
    const double f = glm::length(m_force);
    const int bars = int(std::lround(std::clamp(f / 4.0, 0.0, 1.0) * 20));
    QString warn;
    if (m_paused) warn += "PAUSED: the input device was lost or faulted — force is off. R resumes.\n";
    if (m_brainWarning) warn += "WARNING: the burr touches the brain!\n";
    if (m_breach) warn += "WARNING: past the inner table (dura)!\n";
    if (!m_setup->note.empty()) warn += QString::fromStdString(m_setup->note) + "\n";
    if (!m_flapMessage.isEmpty()) warn += m_flapMessage + "\n";
    if (m_spaceMouse) warn += "device: " + QString::fromStdString(m_spaceMouse->status()) + "\n";
    m_overlay->setText(QString("%1  [%2]   drill %3\nforce %4 N  %5\nbone removed %9 mm³   time %6 s   press %7 mm\n"
                               "(mouse: aim, wheel: press, Space: drill, Tab/1-9: burr, F: lift flap, K: skin, "
                               "End: finish, Esc: planning)\n%8")
                           .arg(QString::fromStdString(viewer::standardBurrs()[m_burr].name))
                           .arg(m_burr + 1)
                           .arg(m_drillOn ? "ON" : "off")
                           .arg(f, 0, 'f', 2)
                           .arg(QString(bars, QChar('|')) + QString(20 - bars, QChar('.')))
                           .arg(m_time, 0, 'f', 1)
                           .arg(m_depthMm, 0, 'f', 1)
                           .arg(warn)
                           .arg(m_removed, 0, 'f', 0));
    m_overlay->adjustSize();
    m_view->requestRender();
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
    case QEvent::MouseButtonPress:
        if (m_menu->isOpen()) closeMenu(static_cast<QMouseEvent*>(event)->button() == Qt::LeftButton);
        return true; // the camera stays put while drilling
    case QEvent::MouseButtonRelease: case QEvent::MouseButtonDblClick:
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
        else if (e->key() == Qt::Key_F11) window()->setWindowState(window()->windowState() ^ Qt::WindowFullScreen);
        else return false;
        return true;
    }
    default: break;
    }
    return QWidget::eventFilter(watched, event);
}

} // namespace trephine::app
