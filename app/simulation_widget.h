// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The craniotomy trainer's view (Simulation mode): the patient's skull as the refined bone
/// isosurface, the drill casting its shadow, the planned craniotomy outline, and an overlay
/// (burr, drill on/off, force gauge, bone removed, time, warnings). The haptic loop runs in its
/// own thread at 1 kHz; this widget renders at ~30 Hz from what the loop hands over.
///
/// Devices: a SpaceMouse when one is plugged in and readable (docs/devices.md), else mouse and
/// keyboard (any laptop): move the mouse over the skull to place the burr, wheel to press in (or
/// lift), Space drill on/off. Either way: Tab (or the SpaceMouse's right button) opens the burr
/// menu (Fig. 5.5: turn it with the wheel, arrows or the cap's twist, take with a click, Enter or
/// releasing the button), 1–9 or [ ] choose directly, F lifts the bone flap once the outline is
/// cut through, K shows the skin translucent or hides it, R resumes after a pause, F11 full
/// screen, End finish (report), Esc back to planning.
#include <memory>
#include <optional>
#include <string>

#include <QWidget>

#include "simulation/drill/session.h"

class QLabel;
class QTimer;

namespace trephine {
class Image;
namespace viewer {
class VtkViewWidget;
class VolumeScene;
} // namespace viewer
namespace devices {
class InputDevice;
class ManualDevice;
class SpaceMouseDevice;
class HidBackend;
} // namespace devices
namespace haptics {
class HapticLoop;
}
} // namespace trephine

namespace trephine::app {

struct CraniotomySetup;
class BurrMenu;

class SimulationWidget : public QWidget {
    Q_OBJECT
  public:
    explicit SimulationWidget(QWidget* parent = nullptr);
    ~SimulationWidget() override;

    /// Starts a session on `setup` (the haptic loop starts; bone from the CT). `reportPath`:
    /// where finish() writes the report (JSON).
    void start(const CraniotomySetup& setup, const std::string& reportPath);
    /// Stops the session, writes and returns the report.
    drill::SessionReport finish();
    bool running() const;

    /// Choose the burr (index into viewer::standardBurrs()).
    void setBurr(std::size_t index);
    std::size_t burr() const { return m_burr; }
    void setDrillOn(bool on);
    /// Puts the burr over the skull where the view's pixel (x, y from the bottom left) shows it,
    /// pressed `depthMm` into it (negative: above). Returns false when that pixel shows no bone.
    bool aimAt(int x, int y, double depthMm);
    /// Bone removed so far (mm³), as the last handed-over tick says.
    double boneRemovedMm3() const;
    viewer::VtkViewWidget* view() const { return m_view; }
    QString overlayText() const;
    /// Asks the haptic loop to lift the bone flap (the result shows in the overlay).
    void liftFlap();
    /// Skin shown translucent over the bone (CT-Skin) or hidden (CT-Bone, the default).
    void setSkinVisible(bool on);
    bool skinVisible() const { return m_skin; }
    BurrMenu* burrMenu() const { return m_menu; }
    /// The HID backend the next start() looks for a SpaceMouse with (default: hidapi; tests give
    /// a scripted one; nullptr: mouse and keyboard only).
    void setHidBackend(std::unique_ptr<devices::HidBackend> b);
    /// The device the session runs with ("SpaceMouse …" or "mouse and keyboard").
    QString deviceName() const;

  signals:
    void finished(const QString& reportText);
    void backToPlanning();

  protected:
    bool eventFilter(QObject* watched, QEvent* event) override;

  private:
    void frame();
    void publishDevice();
    void openMenu();
    void closeMenu(bool take);

    viewer::VtkViewWidget* m_view = nullptr;
    QLabel* m_overlay = nullptr;
    QTimer* m_timer = nullptr;
    std::unique_ptr<viewer::VolumeScene> m_scene;
    std::unique_ptr<CraniotomySetup> m_setup;
    std::unique_ptr<Image> m_work;
    std::unique_ptr<drill::BoneField> m_bone;
    std::unique_ptr<drill::DrillSimulator> m_sim;
    std::unique_ptr<devices::ManualDevice> m_device;
    std::unique_ptr<devices::SpaceMouseDevice> m_spaceMouse;
    std::unique_ptr<devices::HidBackend> m_hid;
    bool m_hidSet = false;
    BurrMenu* m_menu = nullptr;
    bool m_menuByDevice = false;
    bool m_skin = false;
    QString m_flapMessage;
    int m_flapFrames = 0;
    std::unique_ptr<haptics::HapticLoop> m_loop;
    std::string m_reportPath;
    std::size_t m_burr = 3;
    bool m_drillOn = false;
    double m_depthMm = 0.0;
    glm::dvec3 m_target{0.0}, m_axis{0, 0, 1};
    glm::dvec3 m_force{0.0};
    double m_removed = 0, m_time = 0;
    bool m_paused = false, m_brainWarning = false, m_breach = false;
    std::optional<QPoint> m_mouse;
};

} // namespace trephine::app
