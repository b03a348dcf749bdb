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

/// Round 2 (`bench_tetray --crossover`): the inverse ray deformation against resampling the
/// deformed mesh into a grid each frame, at equal error. For each case (the pushed phantom at
/// each of `volumes`; the real brain and MRI from `scene`, an exported integrated-bench scene):
/// resampling at the volume's resolution and the ray caster's options (floor rounding; empty-space
/// skipping; adaptive steps) over a step sweep, every row's time and PSNR; the fastest ray-caster
/// row within 0.5 dB of each resampling row, and the time ratio.
struct CrossoverOptions {
    std::vector<int> volumes = {128, 256, 512}; ///< phantom edges (voxels)
    std::string scene;                          ///< optional exported scene (brain, MRI, camera)
    int width = 1920, height = 1080;            ///< phantom viewport (the scene keeps its own)
    int tets = 135000;                          ///< phantom mesh
    int frames = 5;
    bool cpu = false;
    std::string csv;
};
int runTetrayCrossover(const CrossoverOptions& opt, std::ostream& out);

} // namespace trephine::bench
