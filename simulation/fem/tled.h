// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The TLED solver: precomputation from a TetMesh, boundary conditions, time stepping with
/// automatic sub-steps, energies and the reaction force on the tool. The per-element/per-node
/// work runs on a backend: the CPU (OpenMP threads) or CUDA; both run tled_kernels.h.
///
/// API units: positions in patient mm (as TetMesh), forces in N, times in s, moduli in Pa,
/// densities in kg/m³. Internally SI (metres).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "simulation/fem/sphere_contact.h"
#include "simulation/fem/tled_kernels.h"
#include "simulation/mesh/tet_mesh.h"

namespace trephine::fem {

const char* toString(Assembly a);
Assembly assemblyFromString(const std::string& s);

struct Tissue {
    float youngsModulus = 3000.0f; ///< Pa (brain: ~1–3 kPa)
    float poissonRatio = 0.45f;
    float density = 1040.0f; ///< kg/m³
};

struct FemOptions {
    StressSettings stress;
    Integrator integrator = Integrator::CentralDifference;
    Assembly assembly = Assembly::Gather;
    float dampingAlpha = 0.0f; ///< mass-proportional damping (1/s)
    float timeStep = 0.0f;     ///< s; 0: `safety` × the critical step
    float safety = 0.5f;
    /// Blow-up detection: a step whose total energy exceeds `energyGrowthLimit` × the largest
    /// energy put in so far (plus a floor) is refused and rolled back.
    float energyGrowthLimit = 50.0f;
    /// On a refused step, halve the time step and retry (up to `maxHalvings` times): a body
    /// stiffening under large compression needs a smaller step than its rest state.
    bool adaptiveStep = true;
    /// Without adaptiveStep: still retry a refused batch at halved steps (up to maxHalvings).
    bool halveOnBlowUp = false;
    int maxHalvings = 6;
    int threads = 0; ///< CPU backend: 0 = all cores
    /// Selective mass scaling (s; 0: off): elements whose stable step is below this get their
    /// density raised until it is met, so that a few slivers of a patient mesh do not set the
    /// step of the whole body. Adds inertia only there (TledModel::addedMassFraction says how
    /// much); for quasi-static, damped tissue such as the brain its effect is small.
    float massScaledStep = 0.0f;
    /// With massScaledStep: keep the step fixed while the tissue deforms by re-scaling, at every
    /// re-estimate of the stable step, the masses of the elements whose *current* (compressed)
    /// stable step falls below massScaledStep, instead of shrinking the step for the whole body.
    /// For quasi-static tissue under a tool: a few elements beside the tool get heavier.
    bool dynamicMassScaling = false;
    /// Simulated seconds between the solver's guards (the stable-step scan, dynamic mass scaling
    /// and the energy check, each a pass over every element on the host); 0: at every advance().
    /// Between guards a batch only uploads the boundary and launches the steps (on a GPU the
    /// guards' host passes and read-backs cost more than a small region's steps). A guard that
    /// finds the state blown up (non-finite, or its energy over the limit) rolls back to the last
    /// guarded state and goes on guarding every call for a while; so does one that finds more
    /// inverted elements than the last guard did. A guard that finds the tissue compressed so far
    /// that the step has less than a quarter of its margin left guards every call for a while
    /// (each re-estimates the step), without a roll-back.
    double guardIntervalS = 0.0;
    /// CUDA on sm_90 and later: each step kernel is launched while the one before it finishes
    /// (programmatic dependent launch) and loads its share of the mesh meanwhile. The same
    /// arithmetic in the same order: only when the kernels start changes. The CPU ignores it.
    bool overlapLaunches = true;
    /// CUDA: a batch's steps run as one cooperative kernel whose grid stays resident, with a
    /// grid-wide barrier between the element and node phases instead of a kernel boundary, and
    /// (where a thread has one element and one node) the constants kept in registers across the
    /// steps. The same arithmetic in the same order. Off: two kernels per step. Only where the
    /// grid of one thread per element and node can be resident at once (the default brain; not
    /// the 500k brain, which gets two kernels a step). The CPU ignores it.
    bool persistentSteps = true;
    /// With persistentSteps: at most this many blocks (0: as many as can be resident). A test's
    /// knob: a small grid makes each thread loop over several elements and nodes.
    int persistentBlockCap = 0;
    /// advanceWithContact between guards hands back the read-back of the batch before, without
    /// waiting for the one it queues: on a GPU the host prepares the next batch while this one
    /// runs (the force the hand feels is one batch older). A guarded batch's read-back is its own.
    bool contactResultOneBatchLate = false;
};

/// Flat arrays the backends consume (SI units). Built once per mesh.
struct TledModel {
    std::vector<glm::ivec4> tets;
    std::vector<glm::mat3> DmInv;
    std::vector<float> volume; ///< V0, m³
    std::vector<Lame> lame;
    std::vector<glm::vec3> restPositions; ///< m
    std::vector<float> mass;              ///< lumped, kg
    // Gather: node n's contributions are elemForce[incidence[k]] for k in [offset[n], offset[n+1]).
    std::vector<std::int32_t> incidenceOffset, incidence;
    // ELL (reference) and sliced ELL: slot of element-corner e*4+a, and the per-node layout.
    int ellWidth = 0;
    std::vector<std::int32_t> ellSlot;       ///< Ell: slot index into a [width][nodes] matrix
    std::vector<std::int32_t> slicedSlot;    ///< SlicedEll: absolute slot index
    std::vector<std::int32_t> sliceOffset;   ///< SlicedEll: start of slice s (32 nodes)
    std::vector<std::int32_t> sliceWidth;    ///< SlicedEll: width of slice s
    // Tiled (AssemblyView says what each holds): P partials over all tiles.
    std::vector<std::int32_t> tileOffset, partialCornerOffset, partialCorner, nodePartialOffset, nodePartial;
    float criticalTimeStep = 0.0f;           ///< s, the smallest element's stable step
    std::vector<float> elementCriticalStep;  ///< s, per element, at rest
    float minEdge = 0.0f;                    ///< m
    double addedMassFraction = 0.0;          ///< mass scaling's extra mass / the body's mass
    int massScaledElements = 0;
    std::vector<float> elementMass; ///< kg, after the static scaling
    std::vector<float> baseMass;    ///< lumped node masses after the static scaling
    /// Device bytes per element for each assembly method (the layout's own arrays included).
    double bytesPerElement(Assembly a) const;
    /// Bytes moved per time step (element + node phases), counting each array once.
    double bytesPerStep(Assembly a) const;
    std::size_t slotCount(Assembly a) const;
};

/// Builds the model; throws Error for inverted/degenerate elements or bad materials.
/// `tissues[label]` gives each element's material (one entry: homogeneous).
/// `massScaledStep` > 0: selective mass scaling to that stable step (see FemOptions).
TledModel buildTledModel(const TetMesh& mesh, const std::vector<Tissue>& tissues, float massScaledStep = 0.0f);

/// The state a backend advances (SI): nodal displacements u (m) from the rest positions, and
/// aux = the previous displacements (central difference) or the velocities (semi-implicit Euler).
struct FemState {
    std::vector<glm::dvec3> u, aux;
};

/// A backend's saved copies of the state (a GPU keeps them on the device): the state before the
/// batch in flight, and the last state a guard found sound.
enum class Snapshot : int { Before = 0, Checkpoint = 1 };

/// What a guard pass looks at: the current state or a snapshot, optionally with the prescribed
/// components moved to their targets (the energy a batch may legitimately put in).
struct GuardQuery {
    int source = -1; ///< -1: the current state; else a Snapshot
    bool probeTargets = false;
    /// Keep each element's current stable step on the backend for rescaleMasses().
    bool keepElementSteps = false;
    double dt = 0; ///< the step the state's aux belongs to (central difference: its velocity)
};

/// Dynamic mass scaling's result (FemOptions::dynamicMassScaling).
struct MassScaling {
    double addedKg = 0;
    int scaledElements = 0;
};

/// Where the work runs.
class FemBackend {
  public:
    virtual ~FemBackend() = default;
    virtual const char* name() const = 0;
    /// How a batch's steps are launched: "persistent", "kernels+pdl" or "kernels" on CUDA (what
    /// the options asked for and the device and mesh allow), "host" on the CPU.
    virtual const char* stepLaunch() const { return "host"; }
    virtual void upload(const TledModel& model, const FemOptions& opt) = 0;
    virtual void setState(const FemState& s) = 0;
    virtual void getState(FemState& s) = 0;
    virtual void setBoundary(const std::vector<unsigned>& flags, const std::vector<glm::dvec3>& targets,
                             const std::vector<glm::vec3>& externalForces) = 0;
    /// `n` steps of the element and node phases with fixed coefficients.
    virtual void step(int n, const StepCoefficients& c) = 0;
    /// Elastic force per node from the current state (N), for reactions and tests.
    virtual void elasticForces(std::vector<glm::vec3>& out) = 0;
    /// New lumped node masses (kg), e.g. from dynamic mass scaling.
    virtual void setMasses(const std::vector<float>& mass) = 0;
    /// Blocks until queued work is done (GPU); no-op on the CPU.
    virtual void synchronize() {}
    /// The backend's own current displacement buffer u (m, one dvec3 per node): a device pointer
    /// for the CUDA backend, a host pointer for the CPU one. Valid until the next upload(); lets
    /// a renderer read the deformation without a copy (the tetrahedral ray caster does).
    virtual const glm::dvec3* displacementBuffer() const = 0;
    /// Whether displacementBuffer() points to device memory.
    virtual bool displacementBufferOnDevice() const { return false; }

    // The guards, where the state lives (tled_kernels.h: elementGuard, nodeKinetic, ...).
    virtual void saveSnapshot(Snapshot slot) = 0;
    virtual void restoreSnapshot(Snapshot slot) = 0;
    virtual GuardSums guard(const GuardQuery& q) = 0;
    /// Two guard passes with one wait (a GPU: both reductions, then one small copy back).
    virtual void guardPair(const GuardQuery& a, const GuardQuery& b, GuardSums& ra, GuardSums& rb) {
        ra = guard(a);
        rb = guard(b);
    }
    /// Dynamic mass scaling to the stable step `target` from the element steps the last guard
    /// kept: node masses = the model's base masses plus each short element's extra mass. When no
    /// element needs any and `wasScaled` is false the masses stand (nothing is uploaded).
    virtual MassScaling rescaleMasses(float target, bool wasScaled) = 0;
    /// The node masses in use (kg): the model's, or dynamic mass scaling's.
    virtual void getMasses(std::vector<float>& out) = 0;
    /// A sparse boundary update: these nodes' flags and displacement targets (m); the rest stand.
    virtual void updateBoundary(const std::vector<BoundaryEntry>& entries) = 0;
    /// The displacements (m) of `nodes` only (a few surface nodes instead of the whole state).
    virtual void gatherDisplacements(const std::vector<int>& nodes, std::vector<glm::dvec3>& out) = 0;
    /// All displacements u (m), without aux (a renderer's or a test's read-back).
    virtual void getDisplacements(std::vector<glm::dvec3>& out) = 0;
    /// The elastic force (N) that the elements exert on `nodes` together, and the largest nodal
    /// displacement (m), from the current state: what a batch of tool contact reads back.
    virtual glm::dvec3 reactionForce(const std::vector<int>& nodes, double* maxDisplacement) = 0;

    // Tool contact where the state lives (sphere_contact.h).
    /// The body's contact surface (after upload()); resets the contact (nothing held).
    virtual void setContactSurface(const ContactSurface& s) = 0;
    /// Queues, in order: the contact for `tool` (when non-null: it writes the pushed nodes' flags
    /// and targets), `n` steps, and with `readBack` the reaction on the held nodes, the largest
    /// displacement and the held count, which contactResult() waits for. On a GPU this is one
    /// graph launch (the tool goes up and the result comes back inside it).
    virtual void contactBatch(const ContactTool* tool, int n, const StepCoefficients& c, bool readBack) = 0;
    /// The last read-back contactBatch queued (waits for it).
    virtual ContactResult contactResult() = 0;
    /// The read-back before that one (waits only for it: on a GPU the last batch may still run
    /// while the host goes on; a backend whose batches are done when queued keeps it too).
    virtual ContactResult contactResultBefore() = 0;
    /// The FEM nodes the last contact holds (a test's read-back).
    virtual std::vector<int> heldNodes() = 0;
    /// The backend's flags and targets (m) (a test's read-back).
    virtual void getBoundary(std::vector<unsigned>& flags, std::vector<glm::dvec3>& targets) = 0;
};

std::unique_ptr<FemBackend> makeCpuBackend();
/// The CUDA backend, or nullptr when this build has none or no GPU is present.
std::unique_ptr<FemBackend> makeCudaBackend();
bool cudaBackendAvailable();
std::string cudaDeviceName();

struct EnergyReport {
    double kinetic = 0, strain = 0, external = 0;
    double total() const { return kinetic + strain; }
};

/// A guard refuses a state with a node farther from rest than this many body diagonals.
inline constexpr double kFlungDiagonals = 5.0;

/// The solver a scene uses.
class TledSolver {
  public:
    TledSolver(const TetMesh& mesh, std::vector<Tissue> tissues, FemOptions opt, std::unique_ptr<FemBackend> backend = {});
    ~TledSolver();

    const TledModel& model() const { return m_model; }
    const FemOptions& options() const { return m_opt; }
    float timeStep() const { return m_dt; }
    /// Sub-steps needed to cover `period` seconds at the solver's step.
    int substepsFor(double period) const;

    /// Boundary conditions (node indices of the mesh).
    void fixNodes(const std::vector<int>& nodes);
    /// Prescribes the components in `mask` (kConstrainX|Y|Z) of a node's position (mm).
    void prescribe(int node, const glm::vec3& positionMm, unsigned mask = kNodeConstrained);
    void release(int node);
    void setExternalForce(int node, const glm::vec3& forceN);
    void clearExternalForces();

    /// Advances by `seconds` in sub-steps. With adaptiveStep the sub-step follows the current
    /// configuration's stable step (compressed tissue needs smaller steps), re-estimated every 64
    /// steps; on a blow-up or NaN (energy check) the batch is rolled back and retried at half the
    /// step. Returns false (state as before the failing batch, `status()` says why) when that fails.
    bool advance(double seconds);
    /// Advances `steps` steps' worth of time at the current step (same rules as advance()).
    bool step(int steps = 1);

    std::vector<glm::vec3> positionsMm();
    /// Nodal displacements from rest (mm), at the solver's own precision (positions in float
    /// carry the body's coordinates, ~4e-6 mm per ulp for a brain).
    std::vector<glm::vec3> displacementsMm();
    std::vector<glm::vec3> velocities(); ///< m/s
    /// Per-element deformation gradient F (for the renderer's illumination correction).
    std::vector<glm::mat3> deformationGradients();
    /// Sum of the elastic forces on `nodes` (N): the force the tissue exerts on a tool holding them.
    /// Evaluates only the elements around the nodes.
    glm::vec3 reactionForce(const std::vector<int>& nodes);
    /// The same for displacements the caller already read (displacementsMm()), without a read-back.
    glm::vec3 reactionForce(const std::vector<int>& nodes, const std::vector<glm::vec3>& displacementsMm) const;
    /// What a batch of tool contact reads back, computed by the backend where the state lives
    /// (a GPU: two reductions and one small copy): the elastic force on `nodes` (N, as
    /// reactionForce) and, in `maxDisplacementMm`, the largest nodal displacement (mm).
    glm::dvec3 batchReaction(const std::vector<int>& nodes, double& maxDisplacementMm);
    /// Tool contact on the backend (sphere_contact.h): the surface, uploaded once.
    void setContactSurface(const ContactSurface& s);
    /// One batch of tool contact: the contact for `tool` on the backend, `seconds` of FEM
    /// (advance()'s rules and guards), and the batch's read-back in `out`. Between guards the
    /// whole batch is one launch on a GPU (contact, steps, reaction) with one small read-back.
    /// The contact's nodes are not in this solver's host copy of the boundary: a solver that
    /// uses it does not mix it with prescribe()/release() on the same nodes.
    bool advanceWithContact(double seconds, const ContactTool& tool, ContactResult& out);
    /// Whether a batch of `seconds` falls between guards (no guard due): a contact batch then
    /// reads back as contactResultOneBatchLate says; a guarded one reads back its own.
    bool betweenGuards(double seconds) const;
    /// The displacements (mm) of `nodes` only (a gather on the backend, then a small copy).
    void displacementsMm(const std::vector<int>& nodes, std::vector<glm::dvec3>& outMm);
    /// The node masses in use (kg): the model's, raised by dynamic mass scaling where it acts.
    std::vector<float> massesInUse();
    EnergyReport energy();
    /// Smallest det F over the elements, and the number of inverted elements.
    std::pair<float, int> inversionReport();
    const std::string& status() const { return m_status; }
    const char* backendName() const { return m_backend->name(); }
    FemBackend& backend() { return *m_backend; }
    /// See FemBackend::displacementBuffer (after synchronize()).
    const glm::dvec3* displacementBuffer() const { return m_backend->displacementBuffer(); }
    double simulatedTime() const { return m_time; }
    /// Guards run so far (see FemOptions::guardIntervalS), and how many of them rolled back.
    long long guards() const { return m_guards; }
    int guardRollbacks() const { return m_guardRollbacks; }
    /// Guards that found the step's margin nearly used up and guarded every batch for a while.
    int guardTightenings() const { return m_guardTightenings; }
    /// Dynamic mass scaling's current extra mass over the body's mass, and how many elements carry it.
    double dynamicAddedMassFraction() const { return m_dynAdded; }
    int dynamicScaledElements() const { return m_dynScaled; }

  private:
    bool dynamicScaling() const;
    bool flungApart(const GuardSums& g) const;
    /// One guard pass on the backend (the current state, -1, or a Snapshot), after the boundary.
    GuardSums guardOf(int source, bool probeTargets, bool keepElementSteps);
    void rescaleMasses();
    bool tryStep(int steps);
    /// The guard between unguarded batches: false when the state had to be rolled back.
    bool checkSinceGuard();
    /// The energy a batch from a state may reach (see FemOptions::energyGrowthLimit), from that
    /// state's guard pass with the targets probed.
    double allowedEnergyOf(const GuardSums& probed);
    /// Two guard passes after the boundary, read back together (`dt` filled in here).
    std::pair<GuardSums, GuardSums> guardPairOf(const GuardQuery& a, const GuardQuery& b);
    template <class Disp> glm::dvec3 reactionOf(const std::vector<int>& nodes, const Disp& u) const;
    void markDirty(int node);
    void pushBoundary();
    TledModel m_model;
    FemOptions m_opt;
    std::unique_ptr<FemBackend> m_backend;
    float m_dt = 0, m_dtBase = 0;
    int m_rescanEvery = 64; ///< steps between re-estimates of the stable step
    std::vector<unsigned> m_flags;
    std::vector<glm::dvec3> m_targets; ///< displacement targets (m)
    std::vector<glm::vec3> m_external; ///< forces (N)
    bool m_boundaryDirty = true;       ///< the whole boundary (fixNodes, external forces)
    std::vector<int> m_dirtyNodes;     ///< else these nodes' flags and targets (contact)
    std::vector<char> m_nodeDirty;
    bool m_externalDirty = true;
    double m_externalSum = 0; ///< Σ |external force| (N)
    double m_time = 0, m_energyScale = 0, m_bodyDiagonal = 0;
    std::string m_status = "ok";
    double m_dynAdded = 0, m_bodyMass = 0;
    int m_dynScaled = 0;
    // FemOptions::guardIntervalS: whether the backend holds a guarded state (Snapshot::Checkpoint),
    // its inverted elements, time since, and calls left that guard every batch after a roll-back.
    bool m_haveCheckpoint = false;
    bool m_haveContactSurface = false;
    int m_checkpointInverted = 0;
    // A sound guard's pass over the current state, for the batch right after it (same state).
    std::optional<GuardSums> m_guardScan;
    double m_sinceGuard = 0;
    int m_guardEveryCall = 0;
    long long m_guards = 0;
    int m_guardRollbacks = 0;
    int m_guardTightenings = 0;
};

} // namespace trephine::fem
