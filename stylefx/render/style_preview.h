// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The designer's live preview through the GPU path: the case's CT in an off-screen VTK scene
/// drawn by RigidVolumeMapper with the library's styles (full volume rendering, from the front),
/// so what the designer sees while dragging the light is what Planning's 3D pane will draw. Each
/// render re-synthesises the sphere maps (the light or a material changed) and re-uploads them;
/// the volume stays on the GPU.
#include <memory>

#include "simulation/image/image.h"
#include "stylefx/core/style.h"
#include "viewer/core/offscreen.h"

namespace trephine::stylefx {

class StylePreview {
  public:
    /// An off-screen scene of `size`² showing `ct` (copied to VTK). Throws Error when no
    /// off-screen OpenGL is available (the caller falls back to the CPU reference).
    StylePreview(const Image& ct, int size, double sampleDistanceMm = 1.0);
    ~StylePreview();
    StylePreview(const StylePreview&) = delete;
    StylePreview& operator=(const StylePreview&) = delete;

    /// Renders the CT with `lib` (its CT style transfer function); throws Error for a library
    /// without one. `interactive`: twice the sample distance (while the light is dragged or a
    /// slider is held; the release renders at the full one).
    viewer::RgbImage render(const StyleLibrary& lib, bool interactive = false);
    /// Wall time of the last render(), ms (synthesis, upload, frame and read-back).
    double lastMs() const { return m_lastMs; }
    int size() const { return m_size; }

  private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    int m_size;
    double m_step;
    double m_lastMs = 0.0;
};

} // namespace trephine::stylefx
