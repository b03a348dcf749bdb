// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// `trephine bench integrated`: the integrated simulator on the desktop (VTK): drills the default
/// case's craniotomy in a SimulationSession (replay), then times the skull + brain frame at the
/// session's size, and runs the core parts (bench/integrated_core.h) on the same scene, which it
/// can export for bench_integrated_core on the GPU machine.
#include <string>

namespace trephine::bench {

struct IntegratedBenchOptions {
    std::string caseDir, planPath;
    int width = 1920, height = 1080;
    double seconds = 4.0;     ///< each timed part
    double femRadiusMm = 35.0;
    std::string exportDir;    ///< also write the scene for bench_integrated_core (the GPU machine)
    bool quick = false;       ///< 640×360, 1.5 s parts (a smoke run)
    bool exportOnly = false;  ///< with exportDir: write the scene and stop (no timings here)
};
int runIntegratedBench(const IntegratedBenchOptions& o);

} // namespace trephine::bench
