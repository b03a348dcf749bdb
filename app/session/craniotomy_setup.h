// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// What a craniotomy session starts from: the patient's CT, the brain mask and cavity on its
/// grid, the planned craniotomy and where drilling begins; and the geometry questions every
/// caller asks of it (where the trajectory meets the bone, the skull's thickness under a point,
/// the brain's surface under the flap, the demonstration cut). No Qt, VTK or ITK: reading a case
/// folder into a setup is the desktop layer's (app/simulation.h, loadCraniotomySetup).
#include <optional>
#include <string>

#include <glm/glm.hpp>

#include "simulation/drill/burrs.h"
#include "simulation/drill/drill_sim.h"
#include "simulation/drill/trajectory.h"
#include "simulation/image/image.h"
#include "simulation/image/slice_filter.h"

namespace trephine::session {

/// How the session reconstructs the CT across thick slices (simulation/image/slice_filter.h).
enum class SliceReconstruction {
    AsScanned,  ///< trilinear on the scan's own slices (the default; the staircase shows)
    BSpline,    ///< refined with the cubic B-spline
    CatmullRom, ///< refined with the Catmull–Rom cubic (every scanned slice kept)
    ShapeBased, ///< the bone's 400 HU surface interpolated between the slices' contours (experimental)
};
const char* toString(SliceReconstruction r);
/// "as-scanned", "bspline", "catmull-rom", "shape-based"; throws Error naming the value otherwise.
SliceReconstruction sliceReconstructionFromString(const std::string& s);

struct CraniotomySetup {
    Image ct;                                  ///< the CT the session drills and draws (refined across slices, see below)
    std::optional<Image> brainMask, cavity;    ///< on the CT grid, when the case has them
    std::optional<drill::Craniotomy> craniotomy;   ///< the plan's (none: drilling outside is not assessed)
    drill::Craniotomy flap;                       ///< where the bone flap is lifted: the plan's, else 15 mm at the entry
    glm::dvec3 entry{0.0}, outward{0, 0, 1};   ///< where drilling starts (on the bone), and out of the head
    std::string note;                          ///< e.g. "no plan: starting at the top of the head"
    std::string caseDir;                       ///< the case folder (its brain model), when known
    ImageGeometry scanned;                     ///< the CT's geometry as scanned (what identifies the case)
    int sliceFactor = 1;                       ///< how many times finer `ct`'s slices are than the scan's
    SliceReconstruction reconstruction = SliceReconstruction::AsScanned;
    /// For people: e.g. "1.5 mm slices refined 2x (B-spline) to 0.75 mm"; empty when as scanned.
    std::string reconstructionNote() const;
};

/// A planned trajectory as the session needs it (planning's plan::Trajectory, reduced).
struct PlannedTrajectory {
    glm::dvec3 entry{0.0}, target{0.0}; ///< LPS mm; entry on the skin
    double craniotomyRadiusMm = 15.0;
};

/// The setup on `ct` (masks: on its grid, or nullopt). With a plan, drilling starts where the
/// trajectory meets the bone (the plan's entry is on the skin); without one, at the top of the
/// head, and the note says why (`hadPlan`: a plan was read but has no complete trajectory).
CraniotomySetup makeCraniotomySetup(Image ct, std::optional<Image> brainMask, std::optional<Image> cavity,
                                    const std::optional<PlannedTrajectory>& plan, bool hadPlan, std::string caseDir = {});

/// The CT and masks refined across slices by `r` where the slices are coarser than the pixels
/// (sliceRefinementFactor); masks take the nearest slice. Unchanged (factor 1) for AsScanned or
/// fine slices. The loader refines before makeCraniotomySetup, then records in the setup the
/// scan's geometry, the factor and `r`.
struct RefinedImages {
    Image ct;
    std::optional<Image> brainMask, cavity;
    int factor = 1;
};
RefinedImages refineCaseImages(const Image& ct, std::optional<Image> brainMask, std::optional<Image> cavity, SliceReconstruction r);

/// The skull's thickness (mm) under the entry along the inward normal: bone from the entry until
/// 2 mm of soft tissue follow; 0 when the entry is not on bone.
double skullThicknessMm(const CraniotomySetup& s);
/// Where the brain's surface lies under the flap's centre (the first brain-mask voxel along the
/// inward normal); nullopt without a brain mask or when the line misses the brain.
std::optional<glm::dvec3> brainSurfaceUnderFlap(const CraniotomySetup& s);

/// The whole craniotomy as a scripted trajectory (sim demo-trajectory --flap, the integrated
/// benchmark): the burr's outer edge on the outline, as deep as the skull's inner surface under
/// each point of it plus 1.5 mm, five turns of `secondsPerTurn` and three cleaning rounds, then
/// the flap lifted; with `touch`, then a 6 mm press on the brain through the opening. `summary`
/// (optional) gets a line for people. Throws Error when no bone lies under the entry (or, with
/// `touch`, no brain mask under the flap).
drill::Trajectory flapTrajectory(const CraniotomySetup& s, const drill::BurrSpec& burr, double secondsPerTurn, bool touch,
                                 std::string* summary = nullptr);

/// The drill model's matrix (tool frame: tip at the origin, axis +z → patient) for a tool pose.
glm::dmat4 toolMatrix(const drill::ToolPose& p);
/// The trainer view's up: the head's superior direction across the outward normal (anterior when
/// the entry is at the top of the head).
glm::dvec3 trainerUp(const glm::dvec3& outward);

/// Gives a simulator the session's burr, brain and cavity watch, plan and flap outline.
void configureSimulator(drill::DrillSimulator& sim, const CraniotomySetup& s, const drill::BurrSpec& burr);

} // namespace trephine::session
