// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The tetrahedral ray caster's study (reference section 4.5, Table 4.1, Fig. 4.21–4.23),
/// shared by `bench_tetray` and `trephine bench tetray`.
#include <ostream>
#include <string>
#include <vector>

namespace trephine::bench {

struct TetrayStudyOptions {
    int size = 1000;                 ///< viewport edge (pixels)
    int volume = 200;                ///< phantom edge (voxels)
    std::vector<int> tets = {1700, 11000, 53000, 135000, 320000, 520000};
    int sweepTets = 135000;          ///< model of the sampling-rate sweep and the alternatives
    int frames = 10;                 ///< timed frames per configuration (after one warm-up)
    float step = 0.5f;               ///< voxels
    float referenceStep = 0.05f;     ///< voxels, the converged reference's step
    bool cpu = false;                ///< force the CPU backend
    std::string svg;                 ///< optional plot of FPS and error per configuration
    std::string csv;                 ///< optional machine-readable rows
};

/// Runs the study, printing its tables and a final summary line; returns 0 on success.
int runTetrayStudy(const TetrayStudyOptions& opt, std::ostream& out);

} // namespace trephine::bench
