// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Rendering the views without a window on screen (VTK off-screen buffers; on Linux this still
/// needs an X server, e.g. Xvfb, for the OpenGL context) and writing PNGs.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "simulation/image/ray_march.h"
#include "simulation/image/reslice.h"
#include "simulation/mesh/tet_mesh.h"
#include "viewer/core/scenes.h"
#include "viewer/tetray/tetray_kernels.h"

class vtkRenderWindow;

namespace trephine::viewer {

/// 8-bit RGB pixels, row 0 at the *top* (as in a PNG).
struct RgbImage {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;
    const std::uint8_t* px(int x, int y) const { return &rgb[(std::size_t(y) * width + x) * 3]; }
};

enum class ViewKind { ThreeD, Axial, Sagittal, Coronal, Trajectory };
ViewKind viewKindFromString(const std::string& s); ///< "3d", "axial", …, "trajectory"; throws Error otherwise
const char* toString(ViewKind v);

struct RenderOptions {
    int width = 512, height = 512;
    std::string preset = "CT-Bone";           ///< 3D transfer function
    std::optional<double> level, width_;      ///< slice window (HU); default: the bone window
    std::optional<glm::dvec3> cursor;         ///< slice position (LPS mm); default: volume centre
    const Image* outline = nullptr;           ///< slices: draw this mask's outline (the brain)
    const TetMesh* mesh = nullptr;            ///< 3D: show this mesh, the volume cut away on the right
    /// 3D with `mesh`: draw the brain volumetrically with the tetrahedral ray caster sampling this
    /// MRI (mesh volume coordinates index it) instead of the mesh's polygons.
    const Image* brainMri = nullptr;
    const std::vector<glm::vec3>* brainPositions = nullptr; ///< deformed positions (LPS mm)
    std::optional<tetray::Params> brainParams;             ///< ray caster settings (defaults: FVR)
    bool skull = true;                                     ///< 3D brain view: show the cut skull
    std::string* report = nullptr;                         ///< receives a line of frame statistics
    /// The plan's trajectories, drawn in every view; the selected one (or the first complete
    /// one) sets the slices' cursor to its target and the trajectory view's axis.
    std::vector<TrajectoryOverlay> trajectories;
    double alongMm = -1.0; ///< trajectory view: distance from the entry (mm); < 0: half way
    // 3D skull rendering (RigidVolumeMapper).
    VolumeMode volumeMode = VolumeMode::Composite; ///< FVR or the preset's refined isosurfaces
    std::optional<double> sampleDistance;          ///< mm (default 0.5)
    bool refine = true;                            ///< isosurface refinement (off: VTK's stock)
    std::optional<double> jitter;                  ///< steps (default: 1 in FVR, 0 for isosurfaces)
    std::optional<double> imageSampleDistance;     ///< the volume at 1/v of the pixels, scaled up (default 1)
    std::optional<double> subStepVoxels;           ///< isosurfaces: sub-step length (≤ 0: off; default: the mapper's 0.5)
    std::optional<bool> wholeRay;                  ///< isosurfaces: exact whole-ray brick traversal (default: the mapper's, on)
    /// Show this burr (index into standardBurrs()) 4 mm outside the selected trajectory's entry,
    /// along its axis (or above the top of the head without a plan), casting its shadow; the
    /// camera then looks at it.
    std::optional<std::size_t> drill;
    int shadows = RigidVolumeMapper::ShadowsSoft; ///< shadow mode for the drill
    /// 3D: a clearance map on the head (VolumeScene::setClearanceMap; empty points: none).
    struct ClearanceMap {
        std::vector<glm::dvec3> points;
        std::vector<std::uint8_t> valid;
        int side = 0;
        std::vector<float> clearanceMm;
        double marginMm = 3.0;
    } clearanceMap;
};

/// The top of the head: the most superior voxel ≥ `boneHu` of the CT's central column (the
/// volume's centre when there is none). Drilling starts here without a plan.
using ::trephine::topOfHead; // simulation/image/ray_march.h

/// Where the drill of `RenderOptions::drill` sits: tool frame (tool_model.h) → patient LPS mm.
glm::dmat4 drillPoseAboveEntry(const Image& ct, const std::vector<TrajectoryOverlay>& trajectories, double offsetMm);

/// The plane perpendicular to entry→target at `alongMm` from the entry, oriented so that screen
/// up is as close to superior (or anterior, for a vertical trajectory) as possible.
SlicePlane trajectoryPlane(const glm::dvec3& entry, const glm::dvec3& target, double alongMm);

/// Renders one view of `image` off-screen. Throws Error when no OpenGL context can be made.
RgbImage renderView(const Image& image, ViewKind view, const RenderOptions& opts);

/// Reads back the colour buffer of a render window (after Render()).
RgbImage capture(vtkRenderWindow* window);

/// Writes a PNG atomically (temporary name, then rename); throws Error naming the path.
void writePng(const RgbImage& image, const std::string& path);
/// Reads a PNG (for tests and checks); throws Error naming the path.
RgbImage readPng(const std::string& path);

/// True when off-screen OpenGL is available: an X display (GLX; real or Xvfb) or, without one,
/// an EGL device (viewer/core/gl_context.h says how it is chosen).
bool haveOffscreenGL();
/// Why haveOffscreenGL() is false, as a sentence for an error message.
std::string noOffscreenGLReason();

/// A new off-screen VTK render window (w×h, no multisampling). On GLX: on the process's one X
/// connection, opened once with retries (VTK opens a connection per window and aborts the process
/// when one is refused, which Xvfb does now and then under load). On EGL: a generic window on a
/// context of its own. Throws Error when neither is available.
vtkSmartPointer<vtkRenderWindow> newOffscreenWindow(int width, int height);

} // namespace trephine::viewer
