// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The craniotomy session outside the GUI: loading a case for drilling (CT, brain mask and
/// cavity on the CT grid, the plan's craniotomy), headless replay of a recorded trajectory with
/// optional frames, a demonstration trajectory, and the haptics benchmark.
#include <optional>
#include <string>

#include "planning/case/patient_case.h"
#include "planning/plan/plan.h"
#include "simulation/brain/brain_sim.h"
#include "simulation/drill/drill_sim.h"
#include "viewer/core/tool_model.h"

namespace trephine::app {

struct CraniotomySetup {
    Image ct;                                  ///< the case's CT (original)
    std::optional<Image> brainMask, cavity;    ///< on the CT grid, when the case has them
    std::optional<drill::Craniotomy> craniotomy;   ///< the plan's (none: drilling outside is not assessed)
    drill::Craniotomy flap;                       ///< where the bone flap is lifted: the plan's, else 15 mm at the entry
    glm::dvec3 entry{0.0}, outward{0, 0, 1};   ///< where drilling starts (on the bone), and out of the head
    std::string note;                          ///< e.g. "no plan: starting at the top of the head"
    std::string caseDir;                       ///< the case folder (its brain model), when known
};

/// Loads what a session needs from a case folder; the plan is `planPath`, else the case's
/// plan.json when there is one, else none (the note says so; entry at the top of the head).
CraniotomySetup loadCraniotomySetup(const std::string& caseDir, const std::string& planPath);
/// The same from what the GUI holds: the CT, the case folder (for the brain mask and cavity;
/// may be empty) and the trajectory (nullptr or incomplete: no plan).
CraniotomySetup makeCraniotomySetup(const Image& ct, const std::string& caseDir, const plan::Trajectory* trajectory,
                                    bool hadPlan);

drill::BurrGeometry burrGeometry(const viewer::BurrSpec& b);
/// Gives a simulator the session's burr, brain and cavity watch, plan and flap outline.
void configureSimulator(drill::DrillSimulator& sim, const CraniotomySetup& s, const viewer::BurrSpec& burr);
/// The skull's thickness (mm) under the entry along the inward normal: bone (≥ 400 HU) from the
/// entry until 2 mm of soft tissue follow; 0 when the entry is not on bone.
double skullThicknessMm(const CraniotomySetup& s);
/// Where the brain's surface lies under the flap's centre (the first brain-mask voxel along the
/// inward normal); nullopt without a brain mask or when the line misses the brain.
std::optional<glm::dvec3> brainSurfaceUnderFlap(const CraniotomySetup& s);
/// The brain's FEM for a session on the case's brain mesh (brain.vtu), its dynamic region around
/// the brain's surface under the flap. Throws Error naming the file when the case has no brain model.
std::unique_ptr<brainsim::BrainSimulator> makeBrainSimulator(const std::string& caseDir, const CraniotomySetup& s,
                                                             const brainsim::BrainParams& p = {});
/// The same on a brain mesh already read (positions in the CT's patient mm).
std::unique_ptr<brainsim::BrainSimulator> makeBrainSimulator(const TetMesh& mesh, const CraniotomySetup& s,
                                                             const brainsim::BrainParams& p = {});
/// The drill model's matrix (tool_model.h frame → patient) for a tool pose.
glm::dmat4 toolMatrix(const drill::ToolPose& p);

struct ReplayOptions {
    std::string caseDir, planPath, trajectory, report, frames;
    std::string saveCt;        ///< the drilled CT at the end (a look at the cut in another viewer); empty: none
    std::size_t burr = 3;      ///< index into viewer::standardBurrs()
    double frameEvery = 1.0;   ///< seconds of session time between frames
    double frameStart = 0.0;   ///< no frames before this session time (s)
    int frameSize = 640;
    bool brain = true;         ///< once the flap is lifted, the brain deforms under the tool (cases with a brain model)
    double femRadiusMm = 35.0; ///< the brain's dynamic region (≤ 0: the whole brain)
    bool gpu = true;           ///< the brain's FEM on the GPU when there is one
};
int runSimReplay(const ReplayOptions& o);

struct DemoTrajectoryOptions {
    std::string caseDir, planPath, out;
    double seconds = 20.0;   ///< the shallow demo's length; with `flap`, seconds per turn
    bool flap = false;       ///< the whole craniotomy: cut through the skull and lift the flap
    bool touch = false;      ///< with `flap`: then press the brain through the opening 6 mm and let go
    std::size_t burr = 3;    ///< the burr the cut is laid out for (its radius keeps it inside the outline)
};
/// Writes a demonstration craniotomy trajectory as CSV: by default a shallow 3 mm groove on half
/// the outline's radius; with `flap`, the whole craniotomy on the outline (makeFlapTrajectory,
/// as deep as the skull under the entry plus 1.5 mm) ending with the flap lifted.
int runSimDemoTrajectory(const DemoTrajectoryOptions& o);

struct HapticsBenchOptions {
    std::string caseDir, planPath;
    double seconds = 10.0;
    bool render = true; ///< render the drilled skull continuously meanwhile (the real load)
    bool pin = false;   ///< haptic thread on the last core, the renderer off it
    int size = 640;
};
int runHapticsBench(const HapticsBenchOptions& o);
struct IntegratedBenchOptions {
    std::string caseDir, planPath;
    int width = 1920, height = 1080;
    double seconds = 4.0;     ///< each timed part
    double femRadiusMm = 35.0;
    std::string exportDir;    ///< also write the scene for bench_integrated_core (the GPU machine)
    bool quick = false;       ///< 640×360, 1.5 s parts (a smoke run)
};
/// `trephine bench integrated`: drill the default case's craniotomy (replay), then time the
/// skull + brain frame, the brain's FEM alone (active region vs whole brain), the ray caster alone,
/// and the haptic loop pushing the brain with and without rendering.
int runIntegratedBench(const IntegratedBenchOptions& o);

} // namespace trephine::app
