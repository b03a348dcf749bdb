// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Trilinear sampling of a float volume in voxel-index space, clamped to the edge voxels (the
/// same addressing as the CUDA texture: voxel centres at integers).
#include "simulation/core/hd.h"

namespace trephine::tetray {

struct HostVolume {
    const float* data = nullptr;
    int nx = 0, ny = 0, nz = 0;
    TREPHINE_HD float at(int i, int j, int k) const {
        return data[(std::size_t(k) * std::size_t(ny) + std::size_t(j)) * std::size_t(nx) + std::size_t(i)];
    }
    TREPHINE_HD float operator()(const glm::vec3& p) const {
        const float x = glm::clamp(p.x, 0.0f, float(nx - 1)), y = glm::clamp(p.y, 0.0f, float(ny - 1)),
                    z = glm::clamp(p.z, 0.0f, float(nz - 1));
        const int i = glm::min(int(x), nx - 2 < 0 ? 0 : nx - 2), j = glm::min(int(y), ny - 2 < 0 ? 0 : ny - 2),
                  k = glm::min(int(z), nz - 2 < 0 ? 0 : nz - 2);
        const int i1 = glm::min(i + 1, nx - 1), j1 = glm::min(j + 1, ny - 1), k1 = glm::min(k + 1, nz - 1);
        const float fx = x - float(i), fy = y - float(j), fz = z - float(k);
        const float c00 = at(i, j, k) * (1 - fx) + at(i1, j, k) * fx;
        const float c10 = at(i, j1, k) * (1 - fx) + at(i1, j1, k) * fx;
        const float c01 = at(i, j, k1) * (1 - fx) + at(i1, j, k1) * fx;
        const float c11 = at(i, j1, k1) * (1 - fx) + at(i1, j1, k1) * fx;
        return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz;
    }
};

} // namespace trephine::tetray
