// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// One ray through the tetrahedral ray caster's kernel (the oracles' probe): a 1×1 camera whose
/// pixel ray is d, the entry layers rasterised for it, the pixel rendered with any sampler.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "viewer/tetray/tetray_kernels.h"

namespace trephine::test {

inline tetray::Camera oneRayCamera(const glm::vec3& o, const glm::vec3& d) {
    tetray::Camera c;
    c.eye = o;
    c.forward = d;
    c.right = glm::normalize(glm::cross(d, std::abs(d.z) < 0.9f ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0)));
    c.up = glm::cross(c.right, d);
    c.tanHalfFovY = 1e-4f;
    c.width = c.height = 1;
    return c;
}

/// `layers`: scratch for the K-buffer; `entries`: how many entry layers the ray found.
template <class Sampler>
tetray::PixelResult traceOne(const tetray::MeshView& m, const Sampler& vol, const tetray::TransferView& tf,
                             const tetray::Params& p, const glm::vec3& o, const glm::vec3& d, std::vector<std::uint64_t>& layers,
                             int* entries = nullptr) {
    const tetray::Camera c = oneRayCamera(o, d);
    const int slotCount = p.arbitraryOrientation ? 2 * p.layers : p.layers;
    layers.assign(std::size_t(slotCount), tetray::kEmptyLayer);
    for (int f = 0; f < m.boundaryCount; ++f) tetray::rasterizeBoundaryFace(m, c, f, slotCount, p.arbitraryOrientation, layers.data());
    if (entries)
        *entries = int(std::count_if(layers.begin(), layers.end(), [](std::uint64_t k) { return k != tetray::kEmptyLayer; }));
    return tetray::renderPixel(m, vol, tf, p, c, layers.data(), 0, 0, 3.0e38f);
}

} // namespace trephine::test
