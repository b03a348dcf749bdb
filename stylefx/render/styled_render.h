// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Rendering volumes with a style library: each sample's style blend (style transfer function)
/// picks colours from the styles' sphere maps by the eye-space normal from the gradient, so the
/// lighting the designer set is the lighting of the rendering. Runs on the ray caster's CPU
/// straight-ray path (viewer/tetray, the same sample/shade code as the tetrahedral caster); a
/// shader extension of the rigid renderer comes with the rigid-rendering issue.
#include <vector>

#include "simulation/image/image.h"
#include "stylefx/core/style.h"
#include "viewer/core/offscreen.h"
#include "viewer/tetray/tetray_kernels.h"

namespace trephine::stylefx {

/// A library packed for the renderers: sphere maps side by side and a value → blend table.
struct PackedStyles {
    std::vector<glm::vec4> maps, lut;
    tetray::StyleView view; ///< points into maps and lut (keep this object alive and unmoved)
};
void pack(const StyleLibrary& lib, const StyleTransfer& tf, int mapSize, PackedStyles& out);

struct StyledRenderOptions {
    int width = 512, height = 512;
    int mapSize = 128;
    float stepMm = 0.5f;
    /// Boundary emphasis for CT (HU per voxel): styles show where tissue meets tissue.
    float gradLoHu = 40.0f, gradHiHu = 160.0f;
    glm::vec3 background{0.09f, 0.1f, 0.13f};
};

/// The CT seen from the front (anterior, superior up, the whole head in view), rendered with the
/// library's CT style transfer function. Throws Error when the library has no CT ranges.
viewer::RgbImage renderStyledCt(const Image& ct, const StyleLibrary& lib, const StyledRenderOptions& opts);

} // namespace trephine::stylefx
