// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The synthetic scene of the ray caster's study and oracles (reference section 4.5): an n³
/// phantom volume with 1-mm voxels centred at the world origin, box meshes covering it, a smooth
/// analytic push, and a camera that frames it.
///
/// Frames: world = voxel index − (n−1)/2 (mm); volume coordinates = voxel index.
#include <vector>

#include "simulation/mesh/tet_mesh.h"
#include "viewer/tetray/tetray.h"

namespace trephine::tetray::study {

struct Phantom {
    std::vector<float> voxels;
    glm::ivec3 dims{0};
};

/// A wrinkled ball with layered interior, values in [0, 1] (iso 0.3 is its outer surface).
Phantom makePhantom(int n);
/// A uniform volume of value `v` (for chord-length oracles).
Phantom makeUniform(int n, float v);

/// World → volume map of the phantom's grid.
AffineMap restMap(int n);
/// Box mesh of `cubes`³ Kuhn cubes (6 tets each) over the region [lo, hi] of voxel index space.
TetMesh makeCubeMesh(int cubes, int n, const glm::vec3& lo, const glm::vec3& hi);
/// Cubes per axis giving about `tets` tetrahedra.
int cubesForTets(int tets);
/// The same box with the tets whose centroid lies within the box [clo, chi] (voxel index)
/// removed: a closed cavity inside (non-convex, two boundary components).
TetMesh makeHollowMesh(int cubes, int n, const glm::vec3& lo, const glm::vec3& hi, const glm::vec3& clo, const glm::vec3& chi);

/// The study's push: into the phantom from +z, offset 18 % of n, σ = 22 % of n (invertible).
GaussianPush defaultPush(int n);
std::vector<glm::vec3> deformed(const TetMesh& m, const GaussianPush& push);

/// The round-2 deformation: a twist of α radians per n/2 voxels of height, an x stretch
/// varying from 1 − γ to 1 + γ along z and z stretched by k (exactly invertible).
TwistStretch defaultTwist(int n, float alpha = 1.3f, float gamma = 0.45f, float k = 1.25f);
std::vector<glm::vec3> deformed(const TetMesh& m, const TwistStretch& twist);

/// Camera framing the n³ cube from an oblique view (cube ≈ 70 % of the viewport).
Camera studyCamera(int n, int width, int height);
TransferFunction phantomTransfer();
/// Straight-ray setup of the undeformed region [lo, hi] (voxel index) or of the pushed phantom.
Renderer::StraightSetup straightRest(int n, const glm::vec3& lo, const glm::vec3& hi, float step);
Renderer::StraightSetup straightPushed(int n, const GaussianPush& push, float step);
/// Straight rays through the twisted region [lo, hi] (voxel index), exact inverse per sample.
Renderer::StraightSetup straightTwisted(int n, const glm::vec3& lo, const glm::vec3& hi, const TwistStretch& twist, float step);

} // namespace trephine::tetray::study
