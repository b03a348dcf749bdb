// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
#include <utility>
#include <string>
#include <vector>

#include "planning/case/patient_case.h"
#include "planning/plan/plan.h"
#include "viewer/core/scenes.h"

namespace CLI {
class App;
}

namespace trephine::app {

/// What the command line asked for.
struct GuiRequest {
    std::string caseFolder;  ///< open this case at start (may be empty)
    std::string screenshot;  ///< save a screenshot of the window after the first paint, then quit
    double screenshotAfterS = 1.5; ///< seconds after the window shows
    bool simulate = false;   ///< start Simulation mode on the case plan's selected trajectory
    std::string script;      ///< with simulate: a recording that drives the tool first
    bool printSessionClock = false; ///< print "session T" each frame (tests that kill the app)
    bool printFrameTimes = false;   ///< print each rendered simulation frame's time and its split
    std::string unfinished = "ask"; ///< an unfinished session: ask | resume | set-aside
    double femRadiusMm = -1;        ///< the brain's FEM region (mm; 0: whole brain); < 0: measured at the start
};

/// Runs a verb (`case build`, `info`, `render`) and returns its exit code, or returns -1 and
/// fills `gui` when the GUI should open. Errors go to stderr, naming the file and the problem.
int runCli(int argc, char** argv, GuiRequest& gui);

/// A family of command-line verbs (case, plan, sim, bench, …): adds its subcommands to the CLI,
/// each with a callback that runs the verb and sets `rc` to its exit code (errors: throw Error).
using VerbFamily = void (*)(CLI::App& app, int& rc);
/// Families that live above app/ (the benchmarks, bench/bench_verbs.cpp) register themselves
/// before main() with a static VerbRegistration, in an object library linked into the executable:
/// app/ never includes bench/.
struct VerbRegistration {
    VerbRegistration(const char* name, VerbFamily add);
};

/// Progress on stderr: a rewritten line on a terminal, whole-percent lines otherwise.
ProgressFn stderrProgress();

/// "800x600" → {800, 600}; throws Error naming the value otherwise.
std::pair<int, int> parseSize(const std::string& s);

/// The plan's trajectories as the views draw them.
std::vector<viewer::TrajectoryOverlay> overlaysOf(const plan::Plan& p);

} // namespace trephine::app
