// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The rigid-rendering study (issue: refined isosurfaces, jittering, shadows in VTK's ray
/// caster), shared by `bench_rigid` and `trephine bench rigid`: for the default CT and analytic
/// volumes (a rippled sphere, a Menger sponge), from fixed views, PSNR against a reference at a
/// 0.05 mm step and ms/frame of VTK's stock isosurface, our refined isosurface and full volume
/// rendering without and with jittering, at steps {0.25, 0.5, 1, 2, 4} mm; the refinement
/// iterations at 2 mm; the shadows' cost; the sub-box upload against a full upload; and the
/// speed-up at equal quality.
#include <ostream>
#include <string>
#include <vector>

namespace trephine::bench {

struct RigidStudyOptions {
    int size = 1000;                                    ///< viewport edge (pixels)
    std::string caseDir;                                ///< the default case (its CT); empty: analytic only
    std::vector<double> steps = {0.25, 0.5, 1, 2, 4};   ///< mm
    double referenceStep = 0.05;                        ///< mm: stock VTK's isosurface and FVR references
    /// mm: our converged isosurface reference (a plain refined march with half-voxel sub-steps).
    /// Not finer by default: on Mesa llvmpipe a fragment's loops share one budget of 65,535
    /// iterations, and our per-step march (more loops a step than stock VTK's) ends rays early
    /// below about 0.1 mm on the default CT's longest rays (the top of the skull cut off at 0.05 mm).
    double isoReferenceStep = 0.2;
    int frames = 3;                                     ///< timed frames per configuration (median)
    bool analytic = true;                               ///< also the sphere and the Menger sponge
    bool staircaseOnly = false;                         ///< only the slice-staircase section (needs caseDir)
    bool staircase = true;                              ///< the slice-staircase section at all
    bool sweeps = true;                                 ///< the per-step march's refinement and sub-step sweeps
    std::string csv, svg, images;                       ///< optional outputs (images: a folder of PNGs)
};

/// Runs the study, printing its tables and the summary lines; returns 0 on success.
int runRigidStudy(const RigidStudyOptions& opt, std::ostream& out);

} // namespace trephine::bench
