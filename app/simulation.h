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
#include "simulation/drill/drill_sim.h"
#include "viewer/core/tool_model.h"

namespace trephine::app {

struct CraniotomySetup {
    Image ct;                                  ///< the case's CT (original)
    std::optional<Image> brainMask, cavity;    ///< on the CT grid, when the case has them
    std::optional<drill::Craniotomy> craniotomy;
    glm::dvec3 entry{0.0}, outward{0, 0, 1};   ///< where drilling starts (on the bone), and out of the head
    std::string note;                          ///< e.g. "no plan: starting at the top of the head"
};

/// Loads what a session needs from a case folder; the plan is `planPath`, else the case's
/// plan.json when there is one, else none (the note says so; entry at the top of the head).
CraniotomySetup loadCraniotomySetup(const std::string& caseDir, const std::string& planPath);
/// The same from what the GUI holds: the CT, the case folder (for the brain mask and cavity;
/// may be empty) and the trajectory (nullptr or incomplete: no plan).
CraniotomySetup makeCraniotomySetup(const Image& ct, const std::string& caseDir, const plan::Trajectory* trajectory,
                                    bool hadPlan);

drill::BurrGeometry burrGeometry(const viewer::BurrSpec& b);
/// The drill model's matrix (tool_model.h frame → patient) for a tool pose.
glm::dmat4 toolMatrix(const drill::ToolPose& p);

struct ReplayOptions {
    std::string caseDir, planPath, trajectory, report, frames;
    std::size_t burr = 3;      ///< index into viewer::standardBurrs()
    double frameEvery = 1.0;   ///< seconds of session time between frames
    int frameSize = 640;
};
int runSimReplay(const ReplayOptions& o);

/// Writes the demonstration craniotomy trajectory (the plan's outline) as CSV.
int runSimDemoTrajectory(const std::string& caseDir, const std::string& planPath, const std::string& out,
                         double seconds);

struct HapticsBenchOptions {
    std::string caseDir, planPath;
    double seconds = 10.0;
    bool render = true; ///< render the drilled skull continuously meanwhile (the real load)
    int size = 640;
};
int runHapticsBench(const HapticsBenchOptions& o);

} // namespace trephine::app
