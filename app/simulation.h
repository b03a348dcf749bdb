// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The craniotomy session outside the GUI: loading a case for drilling (CT, brain mask and
/// cavity on the CT grid, the plan's craniotomy), headless replay of a recorded trajectory with
/// optional frames, a demonstration trajectory, and the haptics benchmark.
#include <optional>
#include <string>

#include <memory>

#include "app/session/craniotomy_setup.h"
#include "app/session/simulation_session.h"
#include "planning/case/patient_case.h"
#include "planning/plan/plan.h"

namespace trephine::app {

// The session layer (app/session/): what a session starts from and the session itself.
using session::CraniotomySetup;
using session::brainSurfaceUnderFlap;
using session::skullThicknessMm;
using session::toolMatrix;

/// Loads what a session needs from a case folder; the plan is `planPath`, else the case's
/// plan.json when there is one, else none (the note says so; entry at the top of the head).
/// With `slices` other than AsScanned the CT (and masks) are refined across slices first: the
/// drill cuts the same refined bone that is drawn.
CraniotomySetup loadCraniotomySetup(const std::string& caseDir, const std::string& planPath,
                                    session::SliceReconstruction slices = session::SliceReconstruction::AsScanned);
/// The same from what the GUI holds: the CT, the case folder (for the brain mask and cavity;
/// may be empty) and the trajectory (nullptr or incomplete: no plan).
CraniotomySetup makeCraniotomySetup(const Image& ct, const std::string& caseDir, const plan::Trajectory* trajectory,
                                    bool hadPlan, session::SliceReconstruction slices = session::SliceReconstruction::AsScanned);
/// The case's brain model for a session (its brain mesh and MRI, read when the flap comes away);
/// an empty loader when the case has none.
session::BrainLoader caseBrainLoader(const std::string& caseDir);
/// The session on a case's setup: the case's brain (when it has one and `o.brain`).
std::unique_ptr<session::SimulationSession> makeCaseSession(const CraniotomySetup& s, const session::SessionOptions& o);

struct ReplayOptions {
    std::string caseDir, planPath, trajectory, report, frames;
    std::string saveCt;        ///< the drilled CT at the end (a look at the cut in another viewer); empty: none
    std::size_t burr = 3;      ///< index into drill::standardBurrs()
    double frameEvery = 1.0;   ///< seconds of session time between frames
    double frameStart = 0.0;   ///< no frames before this session time (s)
    int frameSize = 640;
    bool brain = true;         ///< once the flap is lifted, the brain deforms under the tool (cases with a brain model)
    double femRadiusMm = 35.0; ///< the brain's dynamic region (≤ 0: the whole brain)
    bool gpu = true;           ///< the brain's FEM on the GPU when there is one
    session::SliceReconstruction slices = session::SliceReconstruction::AsScanned; ///< the CT across thick slices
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

/// `trephine bench soak`: a long session in real time, the way a trainee's goes on: the whole
/// craniotomy (cut, flap lifted, the brain pressed), then drilling laps along the groove and
/// presses on the brain in turn until `minutes` have passed, the skull rendered meanwhile; a
/// row every minute (resident memory, haptic rate and p99 period, FEM × real time, frame time,
/// bone removed, non-finite brain positions, the FEM's guards and rollbacks), then a summary.
struct SoakBenchOptions {
    std::string caseDir, planPath, csv, svg;
    double minutes = 60.0;
    bool render = true;
    int size = 640;
    double femRadiusMm = 35.0;
};
int runSoakBench(const SoakBenchOptions& o);

/// Patient-frame bounds a plan's points must lie in: the case CT's voxel centres ± 1 mm.
plan::Bounds caseBounds(const PatientCase& c);
} // namespace trephine::app
