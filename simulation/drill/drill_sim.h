// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The craniotomy's physics (pure core, one haptic tick at a time, reference section 5.2):
/// the spinning burr against the CT's bone field, without any surface extraction.
///
/// - Collision: a point shell on the burr's surface (spacing below half a voxel) samples the
///   bone field. The proxy (god object) follows the device in sub-steps no longer than a quarter
///   voxel; after each, penetrating shell points push it out along the field's gradient until
///   none is inside; if that fails it stays at its last free pose. So the proxy never ends
///   inside bone, slides along surfaces, and cannot tunnel through thin bone.
/// - Force: spring–damper between proxy and device, clamped to `maxForceN`, plus an optional
///   vibration while the drill runs; zero on any fault (non-finite input, device lost).
/// - Removal: while the drill runs and touches bone, every voxel the burr covers (partial
///   coverage from the burr's signed distance, so surfaces stay smooth) loses bone at a rate set
///   by the contact force and the drill's speed, down to what the burr leaves of it.
/// - Watching: contacts with the brain (its mask on the CT grid) and penetration past the inner
///   table into the intracranial cavity; drilling outside the planned craniotomy.
/// Frames: patient LPS mm; the tool's tip and axis (from the tip toward the handle).
#include <atomic>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/drill/bone_field.h"
#include "simulation/drill/bone_material.h"

namespace trephine::drill {

enum class BurrKind { Round, Acorn, Cylinder };

/// A burr's head as a signed distance (mm) in the tool frame: tip at the origin, axis +z.
struct BurrGeometry {
    BurrKind kind = BurrKind::Round;
    double radius = 2.0; ///< mm (half the diameter)
    double sdf(const glm::dvec3& p) const;
    /// How well the head cuts where its surface normal makes `cosToAxis` with the tool axis
    /// (bone_material.h): 1 all round a round burr; an acorn's point and a cylinder's end cut less.
    double cuttingEfficiency(double cosToAxis) const;
    /// Points on the head's surface, spaced at most `spacing` mm (tool frame), with outward normals.
    void shell(double spacing, std::vector<glm::dvec3>& points, std::vector<glm::dvec3>& normals) const;
    double boundingRadius() const; ///< about centre()
    glm::dvec3 centre() const;     ///< a point on the axis inside the head
};

struct ToolPose {
    glm::dvec3 tip{0.0};
    glm::dvec3 axis{0, 0, 1}; ///< unit, from the tip toward the handle
    glm::dvec3 toWorld(const glm::dvec3& local) const;
    glm::dvec3 vectorToWorld(const glm::dvec3& local) const;
    glm::dvec3 toLocal(const glm::dvec3& world) const;
};

/// The planned craniotomy: a disc on the skull around the entry, perpendicular to the trajectory.
struct Craniotomy {
    glm::dvec3 centre{0.0};
    glm::dvec3 normal{0, 0, 1}; ///< outward (target → entry)
    double radiusMm = 15.0;
};

struct DrillParams {
    /// The bone's removal rates and contact stiffness (cortical/cancellous, from the CT), the
    /// spinning burr's idle cut and its speed efficiency: bone_material.h.
    BoneMaterial material;
    double dampingNsPerMm = 0.002;  ///< on the device's velocity while in contact
    double maxForceN = 4.0;         ///< the clamp: never more than this to the hand
    double vibrationN = 0.0;        ///< amplitude of the drill's vibration (0: off)
    double vibrationHz = 180.0;
    double shellSpacingVoxels = 0.6;
    /// The proxy keeps its shell where the bone occupancy is at most this: a little past the
    /// bone's 0.5 level, so the burr overlaps the surface voxels it cuts.
    double contactLevel = 0.7;
    int maxResolveIterations = 12;
};

/// What one tick did.
struct TickResult {
    ToolPose proxy;
    glm::dvec3 force{0.0};     ///< on the device (N), clamped
    bool contact = false;
    glm::dvec3 normal{0.0};    ///< contact normal (out of the bone), when in contact
    double penetrationMm = 0;  ///< device behind the proxy, along the normal
    double hardness = 0;       ///< the bone at the contact: 0 cancellous .. 1 cortical (bone_material.h)
    double removedMm3 = 0;     ///< this tick
    bool brainContact = false;
    double cavityDepthMm = 0;  ///< how far the burr reaches into the intracranial cavity
    glm::dvec3 brainForce{0.0}; ///< the deformable brain's part of `force` (N), once it is attached
    bool fault = false;
};

/// Running totals for the session report.
struct DrillStats {
    long long ticks = 0, contactTicks = 0, brainContactTicks = 0, faults = 0;
    double removedMm3 = 0, removedOutsidePlanMm3 = 0;
    double maxForceN = 0, sumForceN = 0;
    double maxCavityDepthMm = 0;
    int brainContactEvents = 0;
    std::vector<float> forceSamples; ///< |F| per contact tick (for percentiles)
    double outsideAreaMm2 = 0;       ///< craniotomy-plane area (1 mm² cells) drilled outside the plan
    bool flapLifted = false;
    double flapMm3 = 0;              ///< bone that came away with the flap (not in removedMm3)
};

struct FlapParams;
struct FlapResult;

/// What touching the brain did (the brain's FEM keeps these; see simulation/brain/brain_sim.h).
struct BrainTouchStats {
    double contactS = 0;          ///< time the tool's head deformed the brain
    double peakForceN = 0;        ///< largest force the brain returned to the tool
    double maxDisplacementMm = 0; ///< largest tissue displacement from rest
    long long femSteps = 0;
    int contacts = 0;             ///< separate touches
    int dynamicElements = 0, brainElements = 0;
};

/// The deformable brain as the drill sees it once the skull is open: every tick the tool's head
/// (a sphere, mm) goes in and the force on the tool (N) comes out. Called from the haptic
/// thread: must not block.
class BrainCoupling {
  public:
    virtual ~BrainCoupling() = default;
    virtual glm::dvec3 toolForce(const glm::dvec3& centre, double radius, double dt) = 0;
    virtual BrainTouchStats stats() const = 0;
    virtual bool failed() const = 0;
    virtual std::string failure() const = 0;
};

class DrillSimulator {
  public:
    DrillSimulator(BoneField& bone, const DrillParams& params = {});
    void setBurr(const BurrGeometry& burr); ///< changeable at any moment
    const BurrGeometry& burr() const { return m_burr; }
    /// The brain mask and intracranial cavity, on the CT grid (0/1); nullptr: not watched.
    void setWatch(const Image* brainMask, const Image* cavity);
    void setCraniotomy(const std::optional<Craniotomy>& c) { m_craniotomy = c; }
    /// The outline liftFlap() looks inside; unset: the planned craniotomy's (a session without a
    /// plan still gets a flap where its default entry is).
    void setFlapOutline(const std::optional<Craniotomy>& c) { m_flapOutline = c; }
    /// Resets the proxy to a pose (must be free of bone; moved out along the gradient if not).
    void reset(const ToolPose& pose);

    /// One haptic tick of `dt` seconds: the device pose, whether the drill runs, its speed (0..1).
    TickResult step(const ToolPose& device, double dt, bool drillOn, double speed = 1.0);
    /// A fault (device lost, non-finite input): zero force, the proxy stays.
    TickResult fault();

    const ToolPose& proxy() const { return m_proxy; }
    const DrillStats& stats() const { return m_stats; }
    BoneField& bone() { return m_bone; }
    /// Lifts the planned craniotomy's bone flap if the outline is cut through (see flap.h).
    FlapResult liftFlap(const FlapParams& p);
    FlapResult liftFlap();
    /// The deformable brain (nullptr: none, as during the craniotomy). Any thread may attach or
    /// detach it; the next tick uses it. The coupling must outlive its use.
    void setBrain(BrainCoupling* brain) { m_brainCoupling.store(brain, std::memory_order_release); }
    BrainCoupling* brain() const { return m_brainCoupling.load(std::memory_order_acquire); }
    /// Deepest penetration of any shell point into bone (mm) at a pose (≤ 0 when free).
    double penetration(const ToolPose& pose) const;

  private:
    bool resolve(ToolPose& pose, glm::dvec3* normal, int iterations) const;
    bool anyInside(const ToolPose& pose) const;
    /// `push`: unit direction from the proxy toward the device (the way the hand presses), or 0;
    /// `held`: the pose whose bone holds the burr (the proxy's, or the sub-step it was held short of).
    double removeBone(double forceN, double dt, double speed, const glm::dvec3& push, const ToolPose& held);
    void watch(TickResult& r, bool count);

    BoneField& m_bone;
    DrillParams m_p;
    BurrGeometry m_burr;
    std::vector<glm::dvec3> m_shell, m_shellNormals;
    ToolPose m_proxy;
    std::optional<glm::dvec3> m_lastDevice;
    const Image* m_brain = nullptr;
    const Image* m_cavity = nullptr;
    glm::dmat4 m_brainToIndex{1.0}, m_cavityToIndex{1.0};
    std::optional<Craniotomy> m_craniotomy, m_flapOutline;
    bool m_wasBrainContact = false;
    bool m_held = false; ///< last tick, bone held the proxy short of its next sub-step
    double m_time = 0;
    double m_voxel = 1.0; ///< smallest spacing (mm)
    struct Grind {
        std::int64_t voxel;
        float share, eff; ///< occupancy to grind; the head's efficiency where it grinds
    };
    std::vector<Grind> m_grind; ///< removeBone's scratch
    DrillStats m_stats;
    std::set<std::pair<int, int>> m_outsideCells;
    mutable std::vector<int> m_active; ///< shell points near the bone (scratch of resolve)
    std::atomic<BrainCoupling*> m_brainCoupling{nullptr};
};

} // namespace trephine::drill
