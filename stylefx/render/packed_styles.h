// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A style library packed for the tetrahedral ray caster (CPU and CUDA backends): the sphere maps
/// side by side and the style table, with the StyleView pointing into them. Header-only over
/// stylefx's core and the ray caster's kernels, so the viewer's brain layer and stylefx's
/// renderers share it without a library between them.
#include <vector>

#include "stylefx/core/style.h"
#include "viewer/tetray/tetray_kernels.h"

namespace trephine::stylefx {

struct PackedStyles {
    std::vector<glm::vec4> maps, lut;
    tetray::StyleView view; ///< points into maps and lut (keep this object alive and unmoved)
};

/// Packs `lib` under the style transfer function `tf` with maps of mapSize². Throws Error for an
/// invalid library or an empty transfer function.
inline void pack(const StyleLibrary& lib, const StyleTransfer& tf, int mapSize, PackedStyles& out) {
    lib.validate("styles");
    StyleTable table = tabulate(lib, tf);
    const std::vector<SphereMap> maps = synthesizeAll(lib, mapSize);
    out.maps.clear();
    for (const SphereMap& m : maps) out.maps.insert(out.maps.end(), m.rgba.begin(), m.rgba.end());
    out.lut = std::move(table.entries);
    out.view = {};
    out.view.maps = out.maps.data();
    out.view.mapSize = mapSize;
    out.view.count = int(maps.size());
    out.view.lut = out.lut.data();
    out.view.lutSize = int(out.lut.size());
    out.view.lo = table.lo;
    out.view.hi = table.hi;
}

} // namespace trephine::stylefx
