// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Touching the brain (reference sections 5.3–5.4): the tool's head against the brain's
/// tetrahedral mesh, deformed by the TLED FEM, with the reaction force returned to the hand.
///
/// - Only what can move is simulated: the elements within `regionRadiusMm` of the craniotomy
///   form the dynamic region (its own, smaller FEM model); the nodes it shares with the rest of
///   the brain are held, as are the nodes on the skull base. The rest of the brain is not
///   stepped at all.
/// - Contact: the tool's head is a sphere. Every FEM batch (`batchS` of simulated time) the
///   brain's outer-surface triangles the sphere penetrates push their nodes out to the sphere
///   (prescribed displacements, so the contact is as stiff as it can be without limiting the
///   time step); a node stays held while its triangles are within `releaseMm` of the sphere and
///   is released when the tool moves away. The force on the tool is the elastic force the held
///   nodes exert (the tissue's reaction).
/// - Threads: BrainThread runs the FEM in its own thread, paced to real time, and hands the
///   haptic thread a small status through a lock-free triple buffer; the haptic thread never
///   waits for it. Between FEM batches the force follows a local contact model (the last
///   reaction plus an estimated contact stiffness times the tool's motion along it), so the
///   force is continuous at 1 kHz even when the FEM runs slower than real time.
/// - Determinism: BrainSync runs the same FEM inside the haptic tick (replays, tests).
///
/// Units: positions mm (patient LPS, the mesh's frame), forces N, time s, moduli Pa.
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/fem/tled.h"
#include "simulation/drill/drill_sim.h"
#include "simulation/haptics/triple_buffer.h"
#include "simulation/mesh/tet_mesh.h"

namespace trephine::brainsim {

/// The tool's head: a sphere (mm).
struct ToolSphere {
    glm::dvec3 centre{0.0};
    double radius = 0.0;
    bool present = false; ///< false: nothing touches
};

struct BrainParams {
    fem::Tissue tissue{2000.0f, 0.45f, 1040.0f}; ///< brain: E ≈ 1–3 kPa, nearly incompressible
    float dampingAlpha = 150.0f;  ///< mass-proportional damping (1/s): brain in CSF is overdamped
    double regionRadiusMm = 35.0; ///< dynamic elements: centroid within this of the opening; ≤ 0: all
    double baseFraction = 0.2;    ///< skull base: outer-surface nodes in this lowest fraction of the height
    double batchS = 1e-3;         ///< simulated time between contact updates (one FEM batch)
    double releaseMm = 0.1;       ///< a held node is released once its triangles are this far from the tool
    double maxNodeSpeedMmPerS = 100.0; ///< the fastest a held node is moved (a tool that jumps in dents over a few batches)
    bool preferGpu = true;        ///< the CUDA backend when there is one
    /// Selective mass scaling to this stable step (s; 0: off): a patient mesh's few slivers would
    /// otherwise set a step of microseconds for the whole brain (the default brain: 5 µs).
    double massScaledStepS = 4e-4;
    /// The solver's guards (stable-step scan, mass re-scaling, energy check) every this many
    /// simulated seconds instead of every batch (fem::FemOptions::guardIntervalS; 0: every batch).
    double guardIntervalS = 0.01;
    int threads = 0;              ///< CPU backend's threads (0: all cores)
    /// The FEM's force assembly on a GPU (the CPU backend uses the gather, its fastest). Tiled:
    /// 8.1 µs a step on the default brain against 16 for the sliced ELL, 44 against 140 on the
    /// 500k brain (H100, bench_fem --scene, 2026-12-22).
    fem::Assembly gpuAssembly = fem::Assembly::Tiled;
    /// On a GPU: advance() hands back the read-back (force, held nodes, largest displacement) of
    /// the batch before, so the host prepares the next batch while this one runs; the force is
    /// one batch (batchS) older. A guarded batch's read-back is its own. The CPU ignores it.
    bool forceOneBatchLate = true;
};

/// The part of the brain that can move.
struct Region {
    TetMesh mesh;                    ///< the dynamic elements (positions mm)
    std::vector<int> toFull;         ///< region vertex → brain vertex
    std::vector<int> fixed;          ///< region vertices held (shared with the still brain, or skull base)
    std::vector<glm::ivec3> surface; ///< the brain's outer-surface triangles in the region (region vertices, outward)
    std::vector<int> elements;       ///< brain tets in the region
    /// Whether region vertex i is brain vertex i for every vertex (the whole brain).
    bool sharesBrainNumbering(std::size_t brainVertices) const;
};

/// Outer-surface vertices of `brain` in the lowest `fraction` of its height (patient z).
std::vector<char> skullBaseVertices(const TetMesh& brain, double fraction);
/// The dynamic region around `centre`; `radiusMm` ≤ 0 takes the whole brain. Throws Error when
/// no element lies within the radius.
Region makeRegion(const TetMesh& brain, const glm::dvec3& centre, double radiusMm, const std::vector<char>& heldVertices);

/// Closest point of triangle (a, b, c) to p (the contact's, fem/sphere_contact.h).
using fem::closestPointOnTriangle;

/// What the FEM side publishes after each batch (small: it crosses to the haptic thread).
struct BrainStatus {
    double simTime = 0;            ///< simulated seconds
    glm::dvec3 force{0.0};         ///< on the tool (N)
    ToolSphere tool;               ///< the tool the force belongs to
    int heldNodes = 0;             ///< nodes in contact
    double maxDisplacementMm = 0;  ///< largest nodal displacement from rest
    long long steps = 0;           ///< FEM steps so far
    long long batches = 0;
    bool ok = true;                ///< false: the FEM failed (BrainSimulator::failure() says why); force is zero
};

/// The FEM's contact settings for one batch of `p.batchS` with the tool at `t`.
fem::ContactTool contactToolFor(const ToolSphere& t, const BrainParams& p);
/// The FEM's options for the brain under `params` on a GPU backend or not (what BrainSimulator
/// runs; a benchmark that drives the solver itself takes the same).
fem::FemOptions femOptionsFor(const BrainParams& params, bool gpu);

/// The brain's FEM with tool contact, stepped by whoever owns it (one thread).
class BrainSimulator {
  public:
    BrainSimulator(const TetMesh& brain, const glm::dvec3& openingCentre, const BrainParams& params = {},
                   std::unique_ptr<fem::FemBackend> backend = {});
    ~BrainSimulator();
    void setTool(const ToolSphere& tool) { m_tool = tool; }
    /// One batch: contact update, then `seconds` of FEM. False when the FEM failed (it stays failed).
    bool advance(double seconds);
    const BrainStatus& status() const { return m_status; }
    const std::string& failure() const { return m_failure; }
    /// The whole brain's vertex positions (mm): rest positions, moved where the region moved.
    void positions(std::vector<glm::vec3>& out) const;
    /// The region's nodal displacements (mm), as of the last batch (a read-back of the whole region).
    std::vector<glm::vec3> regionDisplacements() const;
    const Region& region() const { return m_region; }
    /// The outer surface the tool's contact runs on (the FEM backend's copy: slots, nodes, rest mm).
    const fem::ContactSurface& contactSurface() const { return m_contactSurface; }
    fem::TledSolver& solver() { return *m_solver; }
    int dynamicElements() const { return int(m_region.mesh.tetCount()); }
    int brainElements() const { return int(m_brainTets); }
    double timeStep() const { return double(m_solver->timeStep()); }
    const BrainParams& params() const { return m_p; }
    /// The FEM's own displacement buffer (m, one dvec3 per brain vertex) where the region is the
    /// whole brain in its own numbering, for a renderer to read without a copy (a device pointer
    /// on the CUDA backend); null otherwise. Valid while the simulator lives; written by whoever
    /// steps it (a reader may see a batch half done: drawing, not physics).
    struct DisplacementView {
        const glm::dvec3* u = nullptr;
        bool onDevice = false;
    };
    DisplacementView displacementBuffer() const;

  private:
    bool m_wholeNumbering = false;
    BrainParams m_p;
    Region m_region;
    std::vector<glm::vec3> m_rest; ///< the brain's rest positions
    std::size_t m_brainTets = 0;
    std::unique_ptr<fem::TledSolver> m_solver;
    std::vector<char> m_isFixed;
    std::vector<int> m_surfaceNodes;        ///< region vertices on the outer surface (the contact's slots)
    fem::ContactSurface m_contactSurface;
    ToolSphere m_tool;
    BrainStatus m_status;
    std::string m_failure;
};

/// The haptic side's local contact model: between FEM batches the force follows the tool.
class LocalContactModel {
  public:
    /// A new FEM result.
    void update(const BrainStatus& s);
    /// The force on the tool (N) for the tool's head now.
    glm::dvec3 force(const ToolSphere& now) const;
    double stiffnessNPerMm() const { return m_k; }

  private:
    BrainStatus m_last;
    bool m_have = false;
    double m_k = 0.02; ///< N/mm, refined from successive FEM results
};

/// Runs a BrainSimulator inside the haptic tick: deterministic (replays and tests).
class BrainSync : public drill::BrainCoupling {
  public:
    explicit BrainSync(std::unique_ptr<BrainSimulator> sim) : m_sim(std::move(sim)) {}
    glm::dvec3 toolForce(const glm::dvec3& centre, double radius, double dt) override;
    BrainSimulator& simulator() { return *m_sim; }
    /// Hands the simulator on (a replayed prelude that a live session continues in its thread).
    std::unique_ptr<BrainSimulator> release() { return std::move(m_sim); }
    drill::BrainTouchStats stats() const override { return m_stats; }
    bool failed() const override { return !m_sim->status().ok; }
    std::string failure() const override { return m_sim->failure(); }

  private:
    std::unique_ptr<BrainSimulator> m_sim;
    double m_pending = 0;
    LocalContactModel m_model;
    drill::BrainTouchStats m_stats;
    double m_apart = 1e9; ///< seconds since the tool last touched
};

/// Keeps a coupling's statistics from the forces it returns and the FEM's results.
void accumulate(drill::BrainTouchStats& st, double& apartS, const BrainStatus& s, const glm::dvec3& force, double dt);

/// Runs a BrainSimulator in its own thread, paced to real time.
class BrainThread : public drill::BrainCoupling {
  public:
    explicit BrainThread(std::unique_ptr<BrainSimulator> sim);
    ~BrainThread() override;
    void start();
    void stop();
    /// Haptic thread: publishes the tool, returns the local model's force. Never blocks.
    glm::dvec3 toolForce(const glm::dvec3& centre, double radius, double dt) override;
    drill::BrainTouchStats stats() const override;
    bool failed() const override { return m_failed.load(); }
    std::string failure() const override;
    /// UI thread: the newest positions of the whole brain (false when nothing new).
    bool latestPositions(std::vector<glm::vec3>& out);
    /// Whether the FEM thread copies the positions out every 15 ms for latestPositions() (off
    /// when a renderer reads the FEM's buffer itself).
    void setPublishPositions(bool on) { m_publishPositions.store(on); }
    /// FEM progress: simulated seconds per wall second over the last second (1 = real time).
    double realTimeFactor() const { return m_rtf.load(); }
    long long steps() const { return m_steps.load(); }
    /// Simulated seconds so far, and the solver's guards and how many of them rolled back or
    /// tightened (any thread, while it runs: a soak's per-minute counts).
    double simulatedTime() const { return m_simTime.load(); }
    long long guards() const { return m_guards.load(); }
    long long guardRollbacks() const { return m_rollbacks.load(); }
    long long guardTightenings() const { return m_tightenings.load(); }
    /// Valid after stop().
    BrainSimulator& simulator() { return *m_sim; }

  private:
    void run();
    std::unique_ptr<BrainSimulator> m_sim;
    std::thread m_thread;
    std::atomic<bool> m_stop{false}, m_running{false}, m_failed{false}, m_publishPositions{true};
    haptics::TripleBuffer<ToolSphere> m_toolIn;
    haptics::TripleBuffer<BrainStatus> m_statusOut;
    LocalContactModel m_model;      // haptic thread only
    BrainStatus m_last;             // haptic thread: the newest FEM result
    double m_apart = 1e9; ///< seconds since the tool last touched
    long long m_ticks = 0;
    drill::BrainTouchStats m_stats; // haptic thread; copied under m_statsMutex for others
    mutable std::mutex m_statsMutex, m_posMutex, m_faultMutex;
    drill::BrainTouchStats m_statsCopy;
    std::vector<glm::vec3> m_positions;
    bool m_positionsFresh = false;
    std::string m_fault;
    std::atomic<double> m_rtf{0.0};
    std::atomic<long long> m_steps{0}, m_guards{0}, m_rollbacks{0}, m_tightenings{0};
    std::atomic<double> m_simTime{0.0};
};

} // namespace trephine::brainsim
