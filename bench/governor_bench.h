// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// `trephine bench governor`: the quality governor against the best fixed setting and VTK's
/// AutoAdjustSampleDistances on the 3D pane (VolumeScene, the case's CT), for each frame budget:
/// the chosen settings, the achieved frame time over a camera path and the achieved error against
/// the converged reference at the path's poses.
#include <iosfwd>
#include <string>
#include <vector>

namespace trephine::bench {

struct GovernorBenchOptions {
    std::string caseFolder;
    int width = 640, height = 480;
    std::vector<double> budgetsMs = {250, 500, 1000};
    int frames = 12;           ///< frames of the camera path per budget (3° of azimuth each)
    bool iso = false;          ///< the refined isosurface instead of FVR
    bool quickCalibration = false;
    std::string tablesJson;    ///< use these tables (trephine calibrate --out) instead of calibrating now
    std::string svg;           ///< plot: error vs achieved frame time per method
};

int runGovernorBench(const GovernorBenchOptions& o, std::ostream& out);

} // namespace trephine::bench
