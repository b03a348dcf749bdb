// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Lit-sphere styles as the renderers take them (the tetrahedral ray caster's backends and
/// RigidVolumeMapper): `count` premultiplied RGBA sphere maps of mapSize² side by side (row 0 on
/// top, eye space) and the style table over [lo, hi] (style A, style B, weight of B, opacity
/// per voxel; −1: none). Plain data, copyable; stylefx packs a style library into it
/// (stylefx/render/packed_styles.h), so the viewer needs nothing of stylefx.
#include <vector>

#include "viewer/tetray/tetray_kernels.h"

namespace trephine::tetray {

struct PackedStyles {
    std::vector<glm::vec4> maps, lut;
    int mapSize = 0, count = 0;
    float lo = 0.0f, hi = 1.0f;
    /// Boundary emphasis (StyleView::gradLo/gradHi); hi ≤ lo: off.
    float gradLo = 0.0f, gradHi = 0.0f;
    /// A view into this object's arrays (valid while it lives unchanged).
    StyleView view() const {
        StyleView v;
        v.maps = maps.data();
        v.mapSize = mapSize;
        v.count = count;
        v.lut = lut.data();
        v.lutSize = int(lut.size());
        v.lo = lo;
        v.hi = hi;
        v.gradLo = gradLo;
        v.gradHi = gradHi;
        return v;
    }
    /// Sizes that agree (maps: count × mapSize², a table of at least 2 entries, lo < hi).
    bool consistent() const {
        return mapSize >= 2 && count >= 1 && maps.size() == std::size_t(count) * std::size_t(mapSize) * std::size_t(mapSize) &&
               lut.size() >= 2 && hi > lo;
    }
};

} // namespace trephine::tetray
