// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The deformable brain in a VTK scene: the tetrahedral ray caster (viewer/tetray) draws the
/// brain mesh with the MRI underneath into a VTK render window, composited with what VTK drew.
///
/// Per frame: VTK's camera becomes the ray caster's camera; the opaque depth is the nearer of
/// VTK's z-buffer (polygons: tools, markers) and the skull's isosurface depth from the CT (VTK
/// 9.1's volume mapper writes no depth, so the skull's depth comes from our own straight-ray
/// isosurface pass over the same CT, cut like the VTK volume); rays start only where the brain
/// is in front of that depth and stop there; the result is composited *over* VTK's colour
/// buffer. Backends: CUDA when present (the image is copied back and written into the window),
/// the CPU otherwise.
///
/// Frames: mesh positions in the scene's patient frame (LPS mm, the CT's); volume coordinates
/// in the MRI's voxel index space.
#include <memory>
#include <optional>
#include <vector>

#include "simulation/image/image.h"
#include "simulation/mesh/tet_mesh.h"
#include "viewer/tetray/packed_styles.h"
#include "viewer/tetray/tetray.h"

class vtkRenderer;

namespace trephine::viewer {

using tetray::mrBrainTransfer; ///< the brain's T1 transfer function (viewer/tetray)

class BrainLayer {
  public:
    BrainLayer();
    ~BrainLayer();
    BrainLayer(const BrainLayer&) = delete;
    BrainLayer& operator=(const BrainLayer&) = delete;

    /// The brain mesh (with volume coordinates) and the MRI it samples. Throws Error when the
    /// mesh has no volume coordinates.
    void setBrain(const TetMesh& mesh, const Image& mri);
    /// Deformed positions (LPS mm), one per mesh vertex; the rest positions when never called.
    void setPositions(const std::vector<glm::vec3>& positions);
    /// Reads the deformation straight from the FEM's displacement buffer (m, one dvec3 per mesh
    /// vertex) from now on, where the buffer lives where the ray caster runs (a device pointer and
    /// the CUDA ray caster: no copy through the host per frame). False (nothing changes) otherwise.
    bool readDisplacementBuffer(const glm::dvec3* u, bool onDevice);
    bool readsDisplacementBuffer() const { return m_zeroCopy; }
    /// The skull that hides the brain: CT voxels ≥ `isoHu` where patient x ≥ `keepXAbove`
    /// (the VTK volume is cut away below it). Without an occluder only VTK's z-buffer hides.
    void setOccluder(const Image& ct, float isoHu, std::optional<double> keepXAbove);
    tetray::Params& params() { return m_params; }
    /// Lit-sphere styles for the brain (a library's MRI style transfer function and sphere maps,
    /// stylefx::pack) in place of the MRI transfer function (nullptr: the transfer function
    /// again). Throws Error for inconsistent sizes. The ray caster's backend keeps a copy (device
    /// memory on CUDA).
    void setStyles(const tetray::PackedStyles* styles);
    bool styled() const { return m_styled; }

    /// Ray casts the brain for `renderer`'s camera and viewport and composites it over the
    /// colour VTK rendered (call after the window rendered; reads and writes its back buffer).
    void composite(vtkRenderer* renderer);
    /// Composites automatically at the end of every render of `renderer`.
    void attach(vtkRenderer* renderer);
    void detach();

    /// Where composite()'s time goes, summed over the frames since resetTiming() (ms, host wall
    /// clock; each part waits for its GPU work): VTK's z-buffer read back and turned into ray t,
    /// the skull occluder's straight-ray pass, the brain's ray cast (image back on the host), and
    /// the blend (VTK's colour read back, blended, written again).
    struct Timing {
        double depthMs = 0, occluderMs = 0, castMs = 0, blendMs = 0;
        int frames = 0;
        double totalMs() const { return depthMs + occluderMs + castMs + blendMs; }
    };
    const Timing& timing() const { return m_timing; }
    void resetTiming() { m_timing = {}; }

    const tetray::Image& lastFrame() const { return m_frame; }
    const char* backendName() const { return m_renderer->name(); }
    /// The ray caster camera of a VTK renderer's active camera and a viewport size.
    static tetray::Camera cameraOf(vtkRenderer* renderer, int width, int height);
    /// What the renderer drew opaque (its z-buffer, after a render) as ray t (mm) per pixel of the
    /// ray caster's image (row 0 on top); 3e38 where nothing is.
    static std::vector<float> opaqueDepthOf(vtkRenderer* renderer, int width, int height);
    /// Pixels of an image (x0..x1, y0..y1 inclusive, row 0 on top) holding every pixel with
    /// alpha > 0; empty (x1 < x0) when none has.
    struct PixelRect {
        int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
        bool empty() const { return x1 < x0 || y1 < y0; }
    };
    static PixelRect coveredRect(const tetray::Image& frame);
    /// The rectangle the last composite() blended into the window (empty: the brain was hidden).
    const PixelRect& lastBlendedRect() const { return m_lastRect; }

  private:
    std::unique_ptr<tetray::Renderer> m_renderer, m_occluder;
    tetray::Params m_params;
    tetray::Renderer::StraightSetup m_occluderSetup;
    bool m_haveOccluder = false;
    float m_occluderIso = 250.0f;
    tetray::Image m_frame;
    bool m_zeroCopy = false; ///< the renderer reads the FEM's device buffer
    vtkRenderer* m_attached = nullptr;
    Timing m_timing;
    PixelRect m_lastRect;
    unsigned long m_observer = 0;
    tetray::PackedStyles m_styles;
    bool m_styled = false;
};

} // namespace trephine::viewer
