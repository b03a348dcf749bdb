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
/// lift), Space drill on/off, right-drag or the arrow keys turn the view about the entry (Home:
/// back). Either way: Tab (or the SpaceMouse's right button) opens the burr
/// menu (Fig. 5.5: turn it with the wheel, arrows or the cap's twist, take with a click, Enter or
/// releasing the button), 1–9 or [ ] choose directly, F lifts the bone flap once the outline is
/// cut through, K shows the skin translucent or hides it, R resumes after a pause, F11 full
/// screen, End finish (report), Esc back to planning.
#include <chrono>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include <QElapsedTimer>
#include <QWidget>

#include "stylefx/core/style.h"
#include "viewer/tetray/packed_styles.h"

#include "app/session/simulation_session.h"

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
namespace brainsim {
class BrainThread;
}
namespace session {
class SimulationSession;
}
namespace viewer {
class BrainLayer;
}
} // namespace trephine

namespace trephine::app {

using session::CraniotomySetup;
class BurrMenu;
class QualityController;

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

    /// Choose the burr (index into drill::standardBurrs()).
    void setBurr(std::size_t index);
    std::size_t burr() const { return m_burr; }
    void setDrillOn(bool on);
    /// Puts the burr over the skull where the view's pixel (x, y from the bottom left) shows it,
    /// pressed `depthMm` into it (negative: above). Returns false when that pixel shows no bone.
    bool aimAt(int x, int y, double depthMm);
    /// Where the last aim (mouse move or wheel) put the burr: the skull's (or, once open, the
    /// brain's) surface under the pointer, the tool's axis (tip → handle) and the press.
    struct Aim {
        glm::dvec3 surface{0.0}, axis{0, 0, 1};
        double pressMm = 0;
    };
    std::optional<Aim> lastAim() const { return m_aim; }
    /// Turns the view about the entry (degrees; right-drag and the arrow keys do it), and back to
    /// the trainer's view (Home). Aiming follows the view.
    void orbit(double azimuthDeg, double elevationDeg);
    void resetView();
    /// The wheel's press (mm into the surface along the tool; negative: above it).
    double pressMm() const { return m_depthMm; }
    /// Session time (s), as the last handed-over tick says.
    double sessionTime() const { return m_time; }
    /// Bone removed so far (mm³), as the last handed-over tick says.
    double boneRemovedMm3() const;
    viewer::VtkViewWidget* view() const { return m_view; }
    /// The quality governor of the simulator's skull (follows the main window's settings).
    QualityController* quality() const { return m_quality; }
    QString overlayText() const;
    /// Asks the haptic loop to lift the bone flap (the result shows in the overlay).
    void liftFlap();
    /// Lift attempts answered so far, and whether the flap has come away.
    int flapAttempts() const { return m_flapAttempts; }
    bool flapLifted() const { return m_flapLifted; }
    /// Skin shown translucent over the bone (CT-Skin) or hidden (CT-Bone, the default).
    void setSkinVisible(bool on);
    bool skinVisible() const { return m_skin; }
    /// Training: the brain coloured by how far the tool has pushed it, red from 0 to `mm` and
    /// more (0: off; D toggles kTintMm), with a legend under the overlay.
    void setDisplacementTint(double mm);
    double displacementTint() const { return m_tintMm; }
    /// Lit-sphere styles (View ▸ Styles): the skull with the library's CT styles (each isovalue
    /// its style: bone), the brain with its MRI styles; nullopt: the presets and VTK's lighting.
    /// Applies now and to the views a later start() builds.
    void setStyles(const std::optional<stylefx::StyleLibrary>& library);
    bool styled() const { return m_styles.has_value(); }
    /// Whether the last frame drew the skull with styles, and the brain (once open).
    bool skullStyled() const;
    bool brainStyled() const;
    static constexpr double kTintMm = 4.0;
    BurrMenu* burrMenu() const { return m_menu; }
    /// The HID backend the next start() looks for a SpaceMouse with (default: hidapi; tests give
    /// a scripted one; nullptr: mouse and keyboard only).
    void setHidBackend(std::unique_ptr<devices::HidBackend> b);
    /// The device the session runs with ("SpaceMouse …" or "mouse and keyboard").
    QString deviceName() const;
    /// Whether the brain deforms under the tool: after the flap is lifted, on a case with a brain
    /// model, once its FEM is built (a second or two in the background).
    bool brainActive() const { return m_session && m_session->brainActive(); }
    brainsim::BrainThread* brainThread() const { return m_session ? m_session->brainThread() : nullptr; }
    /// When the last session started (ISO 8601 UTC; "" before any).
    const std::string& startedAt() const { return m_startedAt; }
    /// The session this view drives (nullptr before start()).
    session::SimulationSession* session() const { return m_session.get(); }
    /// A recorded or scripted trajectory that drives the next session's tool first (a demo, a
    /// teacher's recording, tests); when it ends, the mouse (or SpaceMouse) takes over where it left
    /// the tool. nullopt: none.
    void setScript(std::optional<drill::Trajectory> t) { m_script = std::move(t); }
    /// A recording replayed at full speed (deterministic, not in real time) before the next
    /// session goes live: the trainee goes on from where it ends, with its bone, its flap and
    /// the brain opened (a teacher's demonstration up to a point; tests). nullopt: none.
    void setPrelude(std::optional<drill::Trajectory> t) { m_prelude = std::move(t); }
    /// The next sessions record into `folder`/recording.csv as they happen (app/unfinished_session.h:
    /// a crash loses at most a second); a session that ends and saves its report removes the
    /// folder. Empty: in memory only.
    void setJournalFolder(std::string folder) { m_journalFolder = std::move(folder); }
    /// Prints "session T" (seconds of session time, the prelude included) on stdout, flushed, each
    /// frame: how a test that kills the app knows where the session was.
    void setPrintSessionClock(bool on) { m_printClock = on; }
    /// Prints "frame N wall W render R brain B depth D occluder O cast C blend L" (ms) on stdout for
    /// each frame the view rendered since the last tick: W the time since the previous rendered
    /// frame (what the trainee sees), R VTK's render in paintGL (the skull pass, with the brain
    /// layer's composite inside it), B and its parts the brain layer's share of R.
    void setPrintFrameTimes(bool on) { m_printFrames = on; }
    /// The session time shown (the prelude included).
    double sessionClock() const;
    /// Whether the script still drives the tool.
    bool scriptRunning() const;
    /// The brain's FEM region radius (mm; ≤ 0: the whole brain); takes effect at the next flap.
    /// The brain's FEM region (mm; 0: the whole brain); negative: measured when the brain opens
    /// (session::SessionOptions::chooseBrainRegion), the choice shown in the overlay and the report.
    void setBrainRegionRadius(double mm) { m_brainRadius = mm; }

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
    void stopSession();

    viewer::VtkViewWidget* m_view = nullptr;
    QualityController* m_quality = nullptr;
    QLabel* m_overlay = nullptr;
    QLabel* m_tintLegend = nullptr; ///< the displacement tint's colour bar (shown while it is on)
    double m_tintMm = 0.0;
    QTimer* m_timer = nullptr;
    std::unique_ptr<viewer::VolumeScene> m_scene;
    std::unique_ptr<CraniotomySetup> m_setup;
    std::unique_ptr<session::SimulationSession> m_session;
    std::unique_ptr<devices::ManualDevice> m_device;
    std::unique_ptr<devices::SpaceMouseDevice> m_spaceMouse;
    std::unique_ptr<devices::HidBackend> m_hid;
    bool m_hidSet = false;
    BurrMenu* m_menu = nullptr;
    bool m_menuByDevice = false;
    bool m_skin = false;
    QString m_flapMessage;
    int m_flapFrames = 0;
    int m_flapAttempts = 0;
    bool m_flapLifted = false;
    std::string m_journalFolder;
    bool m_printClock = false;
    bool m_printFrames = false;
    int m_printedRenders = 0;
    std::chrono::steady_clock::time_point m_lastPrintedFrame{};
    double m_brainMsPrinted[5] = {0, 0, 0, 0, 0}; ///< the brain layer's timing sums at the last printed frame
    double m_tickMs = 0, m_tickMsPrinted = 0;      ///< time in frame() itself (session update, scene, overlay), summed
    std::string m_reportPath;
    std::string m_startedAt; ///< ISO 8601 UTC
    std::size_t m_burr = 3;
    bool m_drillOn = false, m_drillRunning = false;
    double m_depthMm = 0.0;
    glm::dvec3 m_target{0.0}, m_axis{0, 0, 1};
    glm::dvec3 m_force{0.0};
    drill::ToolPose m_lastProxy; ///< the tool where the last frame drew it (motion wakes the quality governor)
    double m_removed = 0, m_time = 0;
    bool m_paused = false, m_brainWarning = false, m_breach = false;
    std::optional<QPoint> m_mouse;
    std::optional<Aim> m_aim;
    QElapsedTimer m_renderPacer;
    std::optional<QPointF> m_orbitFrom;
    double m_elevationDeg = 0;
    std::optional<drill::Trajectory> m_script, m_prelude;
    // The brain, once the session opened it: the tetrahedral ray caster's layer.
    std::unique_ptr<viewer::BrainLayer> m_brainLayer;
    std::optional<stylefx::StyleLibrary> m_styles;
    std::optional<tetray::PackedStyles> m_ctStyles, m_mriStyles; ///< packed for the skull and the brain
    void applyStyles();
    double m_brainRadius = -1.0;
    QString m_brainMessage;
    glm::dvec3 m_brainForce{0.0};
};

} // namespace trephine::app
