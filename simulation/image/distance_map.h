// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Exact Euclidean distance maps of a mask on its own grid, in patient millimetres (the voxel
/// spacing honoured per axis; a direction matrix is a rotation, so it changes no distance). The
/// separable lower-envelope algorithm of Felzenszwalb & Huttenlocher (2012, "Distance transforms
/// of sampled functions", Theory of Computing 8): one pass per axis over squared distances,
/// linear in the voxel count, exact for voxel centres like ITK's SignedMaurerDistanceMap (the
/// same family), without ITK's templates in the build.
#include <functional>

#include "simulation/image/image.h"

namespace trephine {

/// Signed distance (mm, Float32 image on the mask's grid) to the boundary of `inside`: negative
/// inside, positive outside. A voxel's value is the distance from its centre to the nearest voxel
/// centre of the other class less half the smallest spacing (so the zero level lies midway
/// between the two classes' centres, as a surface through them would). A mask with no inside
/// voxel is +3e38 everywhere (nothing to come near); with no outside voxel, −3e38.
/// `progress` (optional) gets 0..1 as the passes go.
Image signedDistanceMm(const Image& mask, const std::function<bool(double)>& inside,
                       const std::function<void(double)>& progress = {});

/// Squared distances (index units scaled by spacing, mm²) from every voxel to the nearest voxel
/// where `seed` is true (0 there; +inf where there is none). The building block of the above.
std::vector<float> squaredDistanceToSeedsMm2(const ImageGeometry& g, const std::vector<std::uint8_t>& seed);

} // namespace trephine
