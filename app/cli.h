// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
#include <string>
#include <vector>

#include "planning/case/patient_case.h"
#include "planning/plan/plan.h"
#include "viewer/core/scenes.h"

namespace trephine::app {

/// What the command line asked for.
struct GuiRequest {
    std::string caseFolder;  ///< open this case at start (may be empty)
    std::string screenshot;  ///< save a screenshot of the window after the first paint, then quit
};

/// Runs a verb (`case build`, `info`, `render`) and returns its exit code, or returns -1 and
/// fills `gui` when the GUI should open. Errors go to stderr, naming the file and the problem.
int runCli(int argc, char** argv, GuiRequest& gui);

/// Patient-frame bounds a plan's points must lie in: the case CT's voxel centres ± 1 mm.
plan::Bounds caseBounds(const PatientCase& c);
/// The plan's trajectories as the views draw them.
std::vector<viewer::TrajectoryOverlay> overlaysOf(const plan::Plan& p);

} // namespace trephine::app
