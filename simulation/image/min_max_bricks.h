// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Min/max bricks: the volume cut into 4³-voxel bricks, each with the smallest and largest value
/// over its voxels and one voxel around them (a trilinear sample anywhere in the brick reads only
/// those). Conservative value bounds for skipping what cannot matter: the skull renderer's
/// thin-surface-safe stepping and the tetrahedral ray caster's per-tet classes.
#include <algorithm>
#include <cstddef>
#include <limits>

#include <glm/glm.hpp>

namespace trephine {

inline constexpr int kBrickSize = 4;

inline glm::ivec3 brickGridDims(const glm::ivec3& dims) { return (dims + kBrickSize - 1) / kBrickSize; }

/// Writes (min, max) of the bricks lo..hi (inclusive, brick indices) of a volume (x fastest,
/// `dims` voxels) into `out`: two floats per brick, bricks x fastest over brickGridDims(dims).
template <class T>
void scanMinMaxBricks(const T* v, const glm::ivec3& dims, const glm::ivec3& lo, const glm::ivec3& hi, float* out) {
    const glm::ivec3 nb = brickGridDims(dims);
    for (int bz = lo.z; bz <= hi.z; ++bz)
        for (int by = lo.y; by <= hi.y; ++by)
            for (int bx = lo.x; bx <= hi.x; ++bx) {
                double mn = std::numeric_limits<double>::max(), mx = -mn;
                const int x0 = std::max(0, bx * kBrickSize - 1), x1 = std::min(dims.x - 1, (bx + 1) * kBrickSize);
                const int y0 = std::max(0, by * kBrickSize - 1), y1 = std::min(dims.y - 1, (by + 1) * kBrickSize);
                const int z0 = std::max(0, bz * kBrickSize - 1), z1 = std::min(dims.z - 1, (bz + 1) * kBrickSize);
                for (int z = z0; z <= z1; ++z)
                    for (int y = y0; y <= y1; ++y) {
                        const T* row = v + (std::size_t(z) * std::size_t(dims.y) + std::size_t(y)) * std::size_t(dims.x);
                        for (int x = x0; x <= x1; ++x) {
                            const double a = double(row[x]);
                            mn = std::min(mn, a);
                            mx = std::max(mx, a);
                        }
                    }
                const std::size_t b = 2 * ((std::size_t(bz) * std::size_t(nb.y) + std::size_t(by)) * std::size_t(nb.x) + std::size_t(bx));
                out[b] = float(mn);
                out[b + 1] = float(mx);
            }
}

} // namespace trephine
