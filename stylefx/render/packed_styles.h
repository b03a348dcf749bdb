// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A style library packed for the renderers (tetray::PackedStyles: the sphere maps side by side
/// and the style table). Header-only over stylefx's core.
#include "stylefx/core/style.h"
#include "viewer/tetray/packed_styles.h"

namespace trephine::stylefx {

/// Packs `lib` under the style transfer function `tf` with maps of mapSize². Throws Error for an
/// invalid library or an empty transfer function.
inline tetray::PackedStyles pack(const StyleLibrary& lib, const StyleTransfer& tf, int mapSize = 128) {
    lib.validate("styles");
    StyleTable table = tabulate(lib, tf);
    const std::vector<SphereMap> maps = synthesizeAll(lib, mapSize);
    tetray::PackedStyles out;
    for (const SphereMap& m : maps) out.maps.insert(out.maps.end(), m.rgba.begin(), m.rgba.end());
    out.lut = std::move(table.entries);
    out.mapSize = mapSize;
    out.count = int(maps.size());
    out.lo = table.lo;
    out.hi = table.hi;
    return out;
}

} // namespace trephine::stylefx
