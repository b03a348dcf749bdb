// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The integrated simulator's benchmark, the parts that need no VTK (they run on the GPU
/// machine too): the brain's FEM alone (active region against the whole brain), the haptic loop
/// at 1 kHz pushing the brain through the FEM thread, the tetrahedral ray caster drawing the brain
/// through the opening (rays only where the skull's depth lets the brain show), and all together.
///
/// `trephine bench integrated` builds the scene from the default case (drills the craniotomy by
/// replay, takes the skull's depth at 1920×1080 from the renderer) and can export it
/// (`--export DIR`) for `bench_integrated_core DIR` on a machine without VTK.
#include <ostream>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/brain/brain_sim.h"
#include "simulation/mesh/tet_mesh.h"
#include "viewer/tetray/tetray.h"

namespace trephine::bench {

/// What the core parts need, in the brain mesh's frame (CT patient LPS mm).
struct BrainBenchScene {
    TetMesh brain;                     ///< with volume coordinates (the MRI's voxel-index space)
    std::vector<float> mri;            ///< x fastest
    glm::ivec3 mriDims{0};
    glm::vec3 eye{0.0f}, focal{0.0f}, up{0, 0, 1};
    float fovYDeg = 30.0f;
    int width = 1920, height = 1080;
    std::vector<float> opaqueDepth;    ///< width×height ray t (mm) of the skull and tools; 3e38: none
    glm::dvec3 surface{0.0};           ///< the brain's surface under the opening's centre
    glm::dvec3 outward{0, 0, 1};       ///< out of the head through the opening
};

/// Binary files in a folder (brain.bin, mri.bin, depth.bin, scene.txt); throws Error on bad input.
void saveBrainBenchScene(const BrainBenchScene& s, const std::string& dir);
BrainBenchScene loadBrainBenchScene(const std::string& dir);

struct IntegratedCoreOptions {
    std::vector<double> radii = {20.0, 35.0, 50.0, 0.0}; ///< FEM regions to compare (0: whole brain)
    double femRadius = 35.0;  ///< the region of the session rows
    double seconds = 4.0;     ///< each timed part
    bool gpu = true;          ///< CUDA for the FEM and the ray caster when present
    int cpuThreads = 0;       ///< CPU FEM threads (0: one on ≤ 4 cores, else all but two)
    double batchS = 1e-3;     ///< the FEM thread's batch (contact update period) in the session rows
    /// The session rows on the region a live session measures and chooses (brainsim::chooseRegion)
    /// instead of femRadius; the choice's table is printed either way.
    bool autoRegion = false;
    /// FEM alone: after the timed second, the tool held this much longer (untimed) before the
    /// regions' errors and forces are taken against the whole brain's: their truncation error
    /// settled, not how far each has come to rest (a region is stiffer and settles sooner).
    double settleS = 1.0;
    fem::Assembly gpuAssembly = brainsim::BrainParams{}.gpuAssembly; ///< the brain FEM's assembly on a GPU
    double guardS = brainsim::BrainParams{}.guardIntervalS; ///< the solver's guards (fem::FemOptions::guardIntervalS); the FEM table adds a row guarded every batch
};

/// Runs the core rows, printing a table; `renderFrame` (optional) replaces the ray caster's frame
/// in the "together" rows (the desktop bench passes its VTK skull + brain frame). Returns 0.
int runIntegratedCore(const BrainBenchScene& scene, const IntegratedCoreOptions& o, std::ostream& out);

} // namespace trephine::bench
