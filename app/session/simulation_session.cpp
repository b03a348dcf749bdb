// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/session/simulation_session.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "simulation/devices/input_device.h"

namespace trephine::session {

/// The script's poses until it ends, then the live device's, once the caller has put the live
/// device where the script left the tool (no jump).
class SimulationSession::HandOverDevice : public devices::InputDevice {
  public:
    HandOverDevice(drill::Trajectory t, devices::InputDevice& live)
        : m_script(std::move(t)), m_live(live), m_end(m_script.trajectory().duration()) {}
    devices::DeviceState poll(double t) override {
        if (m_handedOver.load()) return m_live.poll(t);
        devices::DeviceState s = m_script.poll(std::min(t, m_end));
        if (t >= m_end) {
            s.buttons = 0; // the script let go: drill off, no flap button held
            m_ended.store(true);
        }
        return s;
    }
    void setForce(const glm::dvec3& f) override {
        (m_handedOver.load() ? m_live : static_cast<devices::InputDevice&>(m_script)).setForce(f);
    }
    std::string name() const override { return "scripted trajectory, then " + m_live.name(); }
    bool ended() const { return m_ended.load(); }
    void handOver() { m_handedOver.store(true); }
    bool handedOver() const { return m_handedOver.load(); }
    drill::ToolPose firstPose() const { return m_script.trajectory().samples.front().pose(); }
    drill::ToolPose lastPose() const { return m_script.trajectory().at(m_script.trajectory().samples.front().t + m_end).pose(); }

  private:
    devices::ScriptedDevice m_script;
    devices::InputDevice& m_live;
    double m_end;
    std::atomic<bool> m_ended{false}, m_handedOver{false};
};

SimulationSession::SimulationSession(CraniotomySetup setup, SessionOptions options, BrainLoader brain)
    : m_setup(std::move(setup)), m_options(std::move(options)), m_loader(std::move(brain)), m_work(m_setup.ct),
      m_bone(m_setup.ct) {
    m_burr = m_options.burr;
    configureSimulatorFor(drill::standardBurr(m_burr)); // throws on a bad index before anything runs
}

void SimulationSession::configureSimulatorFor(const drill::BurrSpec& b) {
    m_sim = std::make_unique<drill::DrillSimulator>(m_bone, m_options.drill);
    configureSimulator(*m_sim, m_setup, b);
    m_sim->reset(restPose());
}

drill::ToolPose SimulationSession::restPose() const {
    return {m_setup.entry + m_setup.outward * 10.0, glm::normalize(m_setup.outward + 0.45 * trainerUp(m_setup.outward))};
}

SimulationSession::~SimulationSession() {
    stop();
    detachBrain();
}

const drill::BurrSpec& SimulationSession::burr() const { return drill::standardBurr(m_burr); }

void SimulationSession::setBurr(std::size_t index) {
    m_burr = std::min(index, drill::standardBurrs().size() - 1);
    if (m_loop) {
        m_loop->setBurr(burr().geometry());
        m_loop->setBurrTag(int(m_burr)); // recorded: a replay changes burrs here too
    } else
        m_sim->setBurr(burr().geometry());
}

// ---- Live -----------------------------------------------------------------------------------

void SimulationSession::start(devices::InputDevice& live, std::optional<drill::Trajectory> script,
                              std::optional<drill::ToolPose> startPose) {
    if (m_loop) throw Error("the session is already running");
    devices::InputDevice* dev = &live;
    if (script && script->samples.size() >= 2) {
        m_handOver = std::make_unique<HandOverDevice>(std::move(*script), live);
        dev = m_handOver.get();
        m_sim->reset(m_handOver->firstPose()); // where the script begins
    } else if (startPose) {
        m_sim->reset(*startPose);
    }
    // After a replayed prelude (a recording up to a point, a session resumed), the live session
    // goes on from its state: its bone, its flap, and its brain, now stepped in the FEM thread.
    m_replayReport.reset();
    if (m_brainSync) {
        m_sim->setBrain(nullptr);
        m_coupling = nullptr;
        std::unique_ptr<brainsim::BrainSimulator> sim = m_brainSync->release();
        m_brainSync.reset();
        attachBrain(std::move(sim), true);
    }
    if (m_options.openBrainAtStart) openBrainNow(true);
    m_loop = std::make_unique<haptics::HapticLoop>(*m_sim, *dev);
    m_loop->setRecording(m_options.record);
    m_loop->setBurrTag(int(m_burr));
    if (m_options.record && !m_options.journalPath.empty()) {
        m_journalRecording.reset();
        m_journal = std::make_unique<haptics::RecordingJournal>(m_options.journalPath, m_prelude ? &*m_prelude : nullptr);
        m_loop->setJournal(m_journal.get());
    }
    m_prelude.reset();
    if (m_options.durationS > 0) m_loop->setDuration(m_options.durationS);
    m_loop->setPinCore(m_options.pinHapticCore);
    m_loop->start();
}

void SimulationSession::stop() {
    if (m_loop) m_loop->stop();
    if (m_journal) m_journal->close(); // the last samples written and synced
    if (m_brainBuild.valid()) m_brainBuild.wait();
    if (m_brainThread) m_brainThread->stop(); // its statistics stay for the report
}

bool SimulationSession::running() const { return m_loop && m_loop->running(); }
bool SimulationSession::scriptRunning() const { return m_handOver && !m_handOver->handedOver(); }
void SimulationSession::handOver() {
    if (m_handOver) m_handOver->handOver();
}
void SimulationSession::requestLiftFlap() {
    if (m_loop) m_loop->requestLiftFlap();
}
void SimulationSession::resume() {
    if (m_loop) m_loop->resume();
}
void SimulationSession::raiseFault(const std::string& reason) {
    if (m_loop) m_loop->raiseFault(reason);
}

SessionUpdate SimulationSession::update() {
    SessionUpdate u;
    if (!m_loop) return u;
    // Bone the haptic thread removed → the drilled CT (that box only).
    drill::BoneField::Delta d;
    while (m_loop->boneChanges().pop(d)) {
        m_bone.writeDelta(m_work, m_setup.ct, d, u.bone);
        ++u.boneDeltas;
    }
    haptics::HapticSnapshot snap;
    if (m_loop->latest(snap)) u.tick = snap;
    drill::FlapResult flap;
    if (m_loop->lastFlap(flap)) {
        if (flap.lifted) startBrainBuild(); // the FEM only now: while drilling the brain only warns
        u.flap = std::move(flap);
    }
    pollBrainBuild();
    if (m_brainPending) {
        u.brainOpened = true;
        m_brainPending = false;
    }
    if (m_brainThread && m_brainThread->latestPositions(m_brainPositions)) u.brainMoved = true;
    if (m_handOver && m_handOver->ended() && !m_handOver->handedOver()) u.scriptEnded = m_handOver->lastPose();
    return u;
}

// ---- Replay ---------------------------------------------------------------------------------

drill::SessionReport SimulationSession::replay(const drill::Trajectory& t,
                                               const std::function<void(double, const drill::TickResult&)>& onTick,
                                               std::vector<drill::FlapResult>* flaps) {
    if (m_loop) throw Error("replay: the session is running live");
    if (t.samples.empty()) throw Error("replay: the trajectory has no samples");
    if (m_options.openBrainAtStart) openBrainNow(false);
    auto onFlap = [&](const drill::FlapResult& f) {
        if (!f.lifted || m_coupling || !m_options.brain || !m_loader) return;
        try {
            openBrainNow(false);
        } catch (const std::exception& e) {
            m_brainMessage = std::string("the brain cannot be touched: ") + e.what();
            if (m_options.log) m_options.log(m_brainMessage);
        }
    };
    drill::SessionReport r = drill::replaySession(*m_sim, t, 1000.0, m_setup.craniotomy.has_value(), burr().name, onTick, flaps, onFlap);
    if (!m_setup.note.empty()) r.warnings = m_setup.note + "; " + r.warnings;
    m_replayReport = r;
    if (!m_options.journalPath.empty()) m_prelude = t; // a live session after it records from here on
    return r;
}

drill::VoxelBox SimulationSession::takeBoneChanges() {
    const drill::VoxelBox box = m_bone.takeChanged();
    if (!box.empty()) m_bone.writeInto(m_work, m_setup.ct, box);
    return box;
}

// ---- The brain ------------------------------------------------------------------------------

std::unique_ptr<brainsim::BrainSimulator> SimulationSession::makeBrainSimulator(const TetMesh& mesh, bool live,
                                                                                 std::optional<brainsim::RegionChoice>* choice) const {
    brainsim::BrainParams p = m_options.brainParams;
    // A replay's forces stay batch-aligned on every backend (a GPU live session takes the batch
    // before's read-back, so that the host queues the next batch while one runs).
    if (!live) p.forceOneBatchLate = false;
    if (p.threads <= 0) {
        // Leave a core to the haptic loop and one to rendering where there are few.
        const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
        p.threads = int(hw <= 4 ? 1 : hw - 2);
    }
    // The region's centre: given, else the brain's surface under the flap, else the mesh vertex
    // nearest the flap's centre.
    glm::dvec3 c = m_setup.flap.centre;
    if (m_options.brainCentre) c = *m_options.brainCentre;
    else if (const auto surf = brainSurfaceUnderFlap(m_setup)) c = *surf;
    else {
        double best = 1e300;
        for (const glm::vec3& v : mesh.positions)
            if (const double d = glm::length(glm::dvec3(v) - m_setup.flap.centre); d < best) best = d, c = glm::dvec3(v);
    }
    if (live && m_options.chooseBrainRegion) {
        std::unique_ptr<brainsim::BrainSimulator> sim;
        const brainsim::RegionChoice rc = brainsim::chooseRegion(mesh, c, p, m_options.regionChoice, sim);
        if (choice) *choice = rc;
        return sim;
    }
    return std::make_unique<brainsim::BrainSimulator>(mesh, c, p);
}

std::unique_ptr<BrainModel> SimulationSession::loadBrainModel() const {
    auto model = std::make_unique<BrainModel>(m_loader());
    // Renumbered for memory locality before the FEM and the renderer see it (both read this one
    // mesh, so the FEM's displacement buffer stays the renderer's): a mesher's order cost the
    // GPU's FEM 2-3x per element (bench_integrated_core, "the mesh file's order").
    model->mesh = reorderForLocality(model->mesh);
    return model;
}

void SimulationSession::openBrainNow(bool threaded) {
    if (m_coupling) return;
    if (!m_loader) throw Error("the session has no brain model");
    auto model = loadBrainModel();
    auto sim = makeBrainSimulator(model->mesh, threaded, &m_regionChoice);
    m_brainModel = std::move(model);
    attachBrain(std::move(sim), threaded);
}

void SimulationSession::attachBrain(std::unique_ptr<brainsim::BrainSimulator> sim, bool threaded) {
    const int dyn = sim->dynamicElements(), all = sim->brainElements();
    const std::string backend = sim->solver().backendName();
    char line[1000];
    if (m_regionChoice)
        std::snprintf(line, sizeof line, "the brain is open to touch: %s; time step %.3g ms", m_regionChoice->summary().c_str(),
                      sim->timeStep() * 1e3);
    else
        std::snprintf(line, sizeof line, "the brain is open to touch: its FEM runs on %d of %d elements near the opening (%s, time step %.3g ms)",
                      dyn, all, backend.c_str(), sim->timeStep() * 1e3);
    if (threaded) {
        m_brainThread = std::make_unique<brainsim::BrainThread>(std::move(sim));
        m_brainThread->start();
        m_coupling = m_brainThread.get();
    } else {
        m_brainSync = std::make_unique<brainsim::BrainSync>(std::move(sim));
        m_coupling = m_brainSync.get();
    }
    m_brainPositions = m_brainModel->mesh.positions;
    m_sim->setBrain(m_coupling);
    m_brainMessage = line;
    m_brainPending = true;
    if (m_options.log) m_options.log(m_brainMessage);
}

void SimulationSession::startBrainBuild() {
    if (m_coupling || m_brainBuild.valid() || !m_options.brain) return;
    if (!m_loader) {
        m_brainMessage = "the case has no brain model: the brain stays still (build it: trephine case register)";
        return;
    }
    m_brainMessage = "opening the brain to touch: building its FEM…";
    m_brainBuild = std::async(std::launch::async, [this] {
        auto b = std::make_shared<BrainBuild>();
        try {
            b->model = loadBrainModel();
            b->sim = makeBrainSimulator(b->model->mesh, true, &b->choice);
        } catch (const std::exception& e) {
            b->error = e.what();
        }
        return b;
    });
}

void SimulationSession::pollBrainBuild() {
    if (!m_brainBuild.valid() || m_brainBuild.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    const std::shared_ptr<BrainBuild> b = m_brainBuild.get();
    if (!b->error.empty() || !b->sim) {
        m_brainMessage = "the brain cannot be touched: " + b->error;
        return;
    }
    m_brainModel = std::move(b->model);
    m_regionChoice = b->choice;
    attachBrain(std::move(b->sim), true);
}

void SimulationSession::detachBrain() {
    if (m_sim) m_sim->setBrain(nullptr);
    m_coupling = nullptr;
    if (m_brainBuild.valid()) m_brainBuild.wait();
    m_brainBuild = {};
    if (m_brainThread) m_brainThread->stop();
    m_brainThread.reset();
    m_brainSync.reset();
}

brainsim::BrainSimulator::DisplacementView SimulationSession::brainDisplacementBuffer() {
    return m_brainThread ? m_brainThread->simulator().displacementBuffer() : brainsim::BrainSimulator::DisplacementView{};
}

void SimulationSession::stopPublishingBrainPositions() {
    if (m_brainThread) m_brainThread->setPublishPositions(false);
}

brainsim::BrainSimulator* SimulationSession::brainSimulator() {
    if (m_brainSync) return &m_brainSync->simulator();
    if (m_brainThread) return &m_brainThread->simulator();
    return nullptr;
}

const std::vector<glm::vec3>& SimulationSession::brainPositionsNow() {
    if (m_brainSync) m_brainSync->simulator().positions(m_brainPositions);
    else if (m_brainThread) m_brainThread->latestPositions(m_brainPositions);
    return m_brainPositions;
}

// ---- The end --------------------------------------------------------------------------------

drill::SessionReport SimulationSession::report() {
    if (m_replayReport) return *m_replayReport;
    drill::SessionReport r;
    if (!m_loop) return r;
    const haptics::HapticTiming& tm = m_loop->timing();
    r = drill::makeReport(*m_sim, m_loop->sessionTime(), 1e-3, m_setup.craniotomy.has_value(), burr().name);
    r.rateHz = tm.costUs.empty() ? 0.0 : 1e6 / std::max(1.0, drill::percentile(tm.periodUs, 50));
    r.periodP50Us = drill::percentile(tm.periodUs, 50);
    r.periodP99Us = drill::percentile(tm.periodUs, 99);
    r.periodMaxUs = drill::percentile(tm.periodUs, 100);
    r.costP50Us = drill::percentile(tm.costUs, 50);
    r.costP99Us = drill::percentile(tm.costUs, 99);
    if (!m_setup.note.empty()) r.warnings = m_setup.note + "; " + r.warnings;
    if (m_regionChoice) r.femChoice = m_regionChoice->summary();
    return r;
}

const drill::Trajectory& SimulationSession::recording() const {
    static const drill::Trajectory none;
    if (m_journal) {
        if (!m_journalRecording) {
            drill::RecordingEnd end;
            try {
                m_journalRecording = drill::readRecordingCsv(m_journal->path(), end);
            } catch (const std::exception&) {
                m_journalRecording = drill::Trajectory{}; // fewer than two samples: nothing to replay
            }
        }
        return *m_journalRecording;
    }
    return m_loop ? m_loop->recording() : none;
}

std::string SimulationSession::save(const drill::SessionReport& r, const std::string& reportPath) const {
    writeTextAtomically(reportPath, r.toJson());
    if (recording().samples.size() < 2) return {};
    // The session's recording, next to the report: `trephine sim replay` reruns it.
    const std::string rec = reportPath.substr(0, reportPath.rfind('.')) + "_trajectory.csv";
    drill::writeTrajectoryCsv(recording(), rec);
    return rec;
}

} // namespace trephine::session
