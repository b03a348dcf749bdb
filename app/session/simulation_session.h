// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// One craniotomy session, the same for every caller: the GUI's trainer view, `sim replay`,
/// `bench haptics`, `bench integrated` and `bench_integrated_core` all create a SimulationSession
/// and differ only in the device that drives it, the clock (a live 1 kHz haptic thread or a
/// deterministic replay) and what draws it. In the spirit of 3D Slicer's logic classes: the
/// session owns the bone field, the drill simulator, the haptic loop, the scripted → live device
/// hand-over, the flap, the brain's FEM (started only once the flap is off: no FEM while only
/// drilling), the report and the recording; whoever draws asks it each frame what changed (a box
/// of drilled voxels, the tool, the brain's deformation). No Qt, VTK or ITK.
#include <atomic>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/session/craniotomy_setup.h"
#include "simulation/brain/brain_sim.h"
#include "simulation/brain/region_choice.h"
#include "simulation/drill/bone_field.h"
#include "simulation/drill/session.h"
#include "simulation/haptics/haptic_loop.h"
#include "simulation/haptics/recording_journal.h"
#include "simulation/mesh/tet_mesh.h"

namespace trephine::devices {
class InputDevice;
}

namespace trephine::session {

/// The brain a session opens to touch: its mesh (positions in the CT's patient mm, volume
/// coordinates in the MRI's voxel space) and, for whoever draws it, the MRI.
struct BrainModel {
    TetMesh mesh;
    std::optional<Image> mri;
};
/// Reads the brain model (a case's brain.vtu and MRI); throws Error naming what is missing.
/// Called once, when the flap comes away (live sessions: on a worker thread).
using BrainLoader = std::function<BrainModel()>;

struct SessionOptions {
    std::size_t burr = drill::kDefaultBurr; ///< index into drill::standardBurrs()
    drill::DrillParams drill;               ///< the bone model (removal rate, force law)
    /// Once the flap is off, the brain deforms under the tool (needs a BrainLoader).
    bool brain = true;
    /// The brain's FEM: region radius, GPU or CPU, batch, guards. threads 0: one where there
    /// are ≤ 4 cores (the haptic loop and the renderer need theirs), else all but two.
    brainsim::BrainParams brainParams;
    /// The FEM region's centre; nullopt: the brain's surface under the flap (else the mesh
    /// vertex nearest the flap's centre).
    std::optional<glm::dvec3> brainCentre;
    /// Live sessions: the FEM region measured at the start (brainsim::chooseRegion: the whole
    /// brain where this machine steps it fast enough, else the largest region radius that fits),
    /// instead of brainParams.regionRadiusMm; regionChoice.forcedRadiusMm ≥ 0 forces one (still
    /// measured and said). Replays stay on brainParams.regionRadiusMm: a replay must not depend
    /// on how fast the machine is.
    bool chooseBrainRegion = false;
    brainsim::RegionChoiceOptions regionChoice;
    bool openBrainAtStart = false; ///< the brain open from the first tick (benchmarks of the touch alone)
    bool record = true;            ///< live sessions record the device for a replay
    /// Live sessions with `record`: the recording goes to this file as it happens (appended every
    /// 0.25 s, fsync'd every second: haptics::RecordingJournal), so a crash loses at most a
    /// second; after a replayed prelude (a session resumed) the file starts with the prelude.
    /// Empty: the recording is kept in memory until save().
    std::string journalPath;
    double durationS = 0.0;        ///< live sessions stop by themselves after this (0: when stopped)
    bool pinHapticCore = false;    ///< the haptic thread on the last core (haptics::HapticLoop::setPinCore)
    /// Messages for people as they happen (the brain opened, or why it cannot be); optional.
    std::function<void(const std::string&)> log;
};

/// What changed since the drawing side's last call (live sessions).
struct SessionUpdate {
    drill::VoxelBox bone;                       ///< voxels of drilledCt() that changed (empty: none)
    long long boneDeltas = 0;                   ///< voxel changes handed over by the haptic thread
    std::optional<haptics::HapticSnapshot> tick; ///< the newest tick
    std::optional<drill::FlapResult> flap;      ///< a lift attempt's answer
    bool brainOpened = false;   ///< the brain became touchable now: brainModel() is there to draw
    bool brainMoved = false;    ///< brainPositions() has new deformed positions
    std::optional<drill::ToolPose> scriptEnded; ///< the script let go of the tool here: hand over to the live device
};

class SimulationSession {
  public:
    SimulationSession(CraniotomySetup setup, SessionOptions options = {}, BrainLoader brain = {});
    ~SimulationSession();
    SimulationSession(const SimulationSession&) = delete;
    SimulationSession& operator=(const SimulationSession&) = delete;

    const CraniotomySetup& setup() const { return m_setup; }
    const SessionOptions& options() const { return m_options; }
    /// Whether there is a brain model to open after the flap (a loader was given).
    bool hasBrainModel() const { return bool(m_loader); }
    /// The CT as drilled so far (what the renderer shows), current as of the last update() or
    /// takeBoneChanges().
    const Image& drilledCt() const { return m_work; }
    drill::DrillSimulator& drill() { return *m_sim; }
    const drill::DrillSimulator& drill() const { return *m_sim; }
    const drill::BurrSpec& burr() const;
    std::size_t burrIndex() const { return m_burr; }
    /// Changeable at any moment (live: the haptic thread takes it at its next tick).
    void setBurr(std::size_t index);

    // ---- Live: a 1 kHz haptic thread on a device --------------------------------------------
    /// Starts the haptic loop on `live` (it must outlive the session's run). After a replay()
    /// (a prelude: a recording up to a point), the live session goes on from where it ended:
    /// the bone as drilled, the flap, the brain (moved into the FEM thread). With `script`, the
    /// script drives the tool first; when it ends, update() says where (scriptEnded) and the
    /// caller hands over with handOver() once its live device is there. Without a script the
    /// tool starts at `startPose` (default: 10 mm outside the entry).
    void start(devices::InputDevice& live, std::optional<drill::Trajectory> script = std::nullopt,
               std::optional<drill::ToolPose> startPose = std::nullopt);
    /// Where the tool waits at the start: 10 mm outside the entry, tilted toward the trainer
    /// view's up so the handpiece does not hide the burr.
    drill::ToolPose restPose() const;
    /// Stops the haptic loop and the brain's FEM (joins their threads). The report stays.
    void stop();
    bool running() const;
    bool scriptRunning() const;
    void handOver();
    void requestLiftFlap();
    void resume();
    /// A fault from another part of the session: the force goes to zero in the next tick and the
    /// session pauses until resume().
    void raiseFault(const std::string& reason);
    haptics::HapticLoop* loop() { return m_loop.get(); }
    /// The drawing side's call each frame: takes the bone the haptic thread removed into
    /// drilledCt(), the newest tick, lift answers, and the brain's state.
    SessionUpdate update();

    // ---- Replay: deterministic, on the caller's thread --------------------------------------
    /// Replays `t` at 1 kHz (the same trajectory always gives the same report); `onTick`
    /// (optional) sees every tick; the flap's lift attempts go to `flaps` (optional). The brain's
    /// FEM runs inside the ticks once the flap is off.
    drill::SessionReport replay(const drill::Trajectory& t, const std::function<void(double, const drill::TickResult&)>& onTick = {},
                                std::vector<drill::FlapResult>* flaps = nullptr);
    /// Writes the bone changed since the last call into drilledCt() and returns its box (replays).
    drill::VoxelBox takeBoneChanges();

    // ---- The brain ---------------------------------------------------------------------------
    // The brain opens by itself once the flap is off (live: built in the background, announced
    // by update()'s brainOpened; replays: at once), or at the start with openBrainAtStart.
    bool brainActive() const { return m_coupling != nullptr; }
    /// The brain being touched (nullptr before it is open).
    const BrainModel* brainModel() const { return m_brainModel.get(); }
    brainsim::BrainSimulator* brainSimulator();
    brainsim::BrainThread* brainThread() { return m_brainThread.get(); }
    /// The brain's newest deformed positions (whole mesh), as of the last update() (live) or
    /// brainPositionsNow() (replays).
    const std::vector<glm::vec3>& brainPositions() const { return m_brainPositions; }
    /// The brain FEM's displacement buffer for a renderer that reads it without a copy (live
    /// sessions, the whole brain stepped; see BrainSimulator::displacementBuffer); empty otherwise.
    brainsim::BrainSimulator::DisplacementView brainDisplacementBuffer();
    /// A renderer reads brainDisplacementBuffer(): the FEM thread stops copying positions out for
    /// brainPositions().
    void stopPublishingBrainPositions();
    /// Replays: the positions as the FEM has them now.
    const std::vector<glm::vec3>& brainPositionsNow();
    /// For people: "opening the brain…", "the brain is open to touch: …", why it cannot be.
    const std::string& brainMessage() const { return m_brainMessage; }
    /// The FEM region the session measured and chose (SessionOptions::chooseBrainRegion), once the
    /// brain is open; nullopt otherwise.
    const std::optional<brainsim::RegionChoice>& regionChoice() const { return m_regionChoice; }

    // ---- The end -----------------------------------------------------------------------------
    /// The report: live sessions after stop() (with the loop's timing), replays as replay()
    /// returned it. The setup's note leads the warnings.
    drill::SessionReport report();
    /// The live session's recording (after stop()): with a journal, read back from its file
    /// (with the prelude a resumed session went on from).
    const drill::Trajectory& recording() const;
    /// The live session's journal (nullptr without one): its path, what is synced, write errors.
    const haptics::RecordingJournal* journal() const { return m_journal.get(); }
    /// Writes the report (JSON, atomically) and, for live sessions, the recording next to it as
    /// NAME_trajectory.csv; returns the recording's path ("" when none).
    std::string save(const drill::SessionReport& r, const std::string& reportPath) const;

  private:
    class HandOverDevice;
    void configureSimulatorFor(const drill::BurrSpec& b);
    void openBrainNow(bool threaded);
    void attachBrain(std::unique_ptr<brainsim::BrainSimulator> sim, bool threaded);
    std::unique_ptr<brainsim::BrainSimulator> makeBrainSimulator(const TetMesh& mesh, bool live,
                                                                 std::optional<brainsim::RegionChoice>* choice) const;
    void startBrainBuild();
    void pollBrainBuild();
    void detachBrain();

    CraniotomySetup m_setup;
    SessionOptions m_options;
    BrainLoader m_loader;
    Image m_work;
    drill::BoneField m_bone;
    std::unique_ptr<drill::DrillSimulator> m_sim;
    std::size_t m_burr = drill::kDefaultBurr;
    std::unique_ptr<HandOverDevice> m_handOver;
    std::unique_ptr<haptics::HapticLoop> m_loop;
    std::unique_ptr<haptics::RecordingJournal> m_journal;
    std::optional<drill::Trajectory> m_prelude; ///< what replay() ran before start(): the journal's start
    mutable std::optional<drill::Trajectory> m_journalRecording;
    std::optional<drill::SessionReport> m_replayReport;
    // The brain.
    struct BrainBuild {
        std::unique_ptr<BrainModel> model;
        std::unique_ptr<brainsim::BrainSimulator> sim;
        std::optional<brainsim::RegionChoice> choice;
        std::string error;
    };
    std::future<std::shared_ptr<BrainBuild>> m_brainBuild;
    std::unique_ptr<BrainModel> m_brainModel;
    /// The loader's model, its mesh renumbered for locality (reorderForLocality).
    std::unique_ptr<BrainModel> loadBrainModel() const;
    std::unique_ptr<brainsim::BrainThread> m_brainThread;
    std::unique_ptr<brainsim::BrainSync> m_brainSync;
    drill::BrainCoupling* m_coupling = nullptr;
    std::vector<glm::vec3> m_brainPositions;
    std::string m_brainMessage;
    std::optional<brainsim::RegionChoice> m_regionChoice;
    bool m_brainPending = false; ///< opened, not yet announced by update()
};

} // namespace trephine::session
