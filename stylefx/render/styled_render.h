// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Rendering volumes with a style library: each sample's style blend (style transfer function)
/// picks colours from the styles' sphere maps by the eye-space normal from the gradient, so the
/// lighting the designer set is the lighting of the rendering. Runs on the ray caster's CPU
/// straight-ray path (viewer/tetray, the same sample/shade code as the tetrahedral caster). The
/// GPU paths are RigidVolumeMapper's styles (VTK) and the CUDA tetrahedral caster; this CPU path
/// is their reference.
#include <vector>

#include "simulation/image/image.h"
#include "stylefx/core/style.h"
#include "stylefx/render/packed_styles.h"
#include "viewer/core/offscreen.h"
#include "viewer/tetray/tetray.h"
#include "viewer/tetray/tetray_kernels.h"

namespace trephine::stylefx {

struct StyledRenderOptions {
    int width = 512, height = 512;
    int mapSize = 128;
    float stepMm = 0.5f;
    /// Boundary emphasis for CT (HU per voxel): styles show where tissue meets tissue.
    float gradLoHu = 40.0f, gradHiHu = 160.0f;
    glm::vec3 background{0.09f, 0.1f, 0.13f};
    /// The isosurface at `isovalue` (its style from the style transfer function) instead of full
    /// volume rendering: the first crossing per pixel found exactly, cell by cell (the reference
    /// of the GPU paths; opaque styles, the first surface only).
    bool isosurface = false;
    float isovalue = 400.0f;
    float earlyTermination = 0.98f;
    float jitter = 0.0f; ///< of the ray start, in steps
};

/// A perspective view in the volume's patient frame (mm): `fovDeg` vertical, as VTK's view angle.
struct StyledCamera {
    glm::vec3 eye{0.0f}, focal{0.0f, 0.0f, 1.0f}, up{0.0f, 1.0f, 0.0f};
    float fovDeg = 30.0f;
};
/// The CT seen from the front (anterior, superior up, the head's bounding sphere in view).
StyledCamera frontCamera(const Image& ct);

/// Renders `volume` with the library under the style transfer function `tf` from `camera`:
/// premultiplied RGBA over nothing, row 0 on top (background not applied). Throws Error for an
/// empty transfer function or a size out of range.
tetray::Image renderStyled(const Image& volume, const StyleLibrary& lib, const StyleTransfer& tf, const StyledCamera& camera,
                           const StyledRenderOptions& opts);

/// The CT seen from the front (anterior, superior up, the whole head in view), rendered with the
/// library's CT style transfer function. Throws Error when the library has no CT ranges.
viewer::RgbImage renderStyledCt(const Image& ct, const StyleLibrary& lib, const StyledRenderOptions& opts);

} // namespace trephine::stylefx
