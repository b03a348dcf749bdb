// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The TLED benchmark: ms/step, achieved bandwidth and device bytes per element for the
/// reference study's mesh sizes, per backend and assembly method; CPU–CUDA agreement; the
/// fine-mesh cantilever. Run by `bench_fem` and `trephine bench fem`.
#include <ostream>
#include <string>
#include <vector>

namespace trephine::bench {

struct FemBenchOptions {
    std::vector<int> sizes{12000, 53000, 135000, 320000, 520000, 1000000}; ///< target tet counts
    bool cpu = true, gpu = true;
    int cpuMaxTets = 320000; ///< CPU rows above this size are skipped (minutes on 2 cores)
    double seconds = 0.5;    ///< time budget per measurement
    bool agreement = true;   ///< CPU vs CUDA over 1,000 steps
    bool validate = false;   ///< fine-mesh cantilever on the GPU (n = 16)
    bool cantileverStudy = false; ///< the cantilever's residual under both integrators and longer relaxation
    std::string svg;         ///< write a plot of ms/step vs tets here
    /// An exported integrated scene (`trephine bench integrated --export DIR`): its brain in the
    /// mesher's order, renumbered as the session does (reorderForLocality), in Z-order alone,
    /// and a box of as many tets, each with every assembly on CUDA (a batch's steps as one
    /// persistent kernel), and the sliced ELL as two kernels a step, overlapped and not.
    /// Replaces the box sizes.
    std::string scene;
    /// With `scene`: only the renumbered brain and the box, this assembly, a few hundred steps
    /// (a short run for a profiler).
    std::string profileAssembly;
};

/// Prints the table and a final summary line; returns 0, or 1 when a check failed.
int runFemBench(const FemBenchOptions& opt, std::ostream& out);

} // namespace trephine::bench
