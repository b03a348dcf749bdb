// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The rigid-rendering study's parts, shared by the tests and `trephine bench rigid`: analytic
/// volumes (sphere, slab, Menger sponge), an off-screen VTK scene holding either our
/// RigidVolumeMapper or VTK's stock mapper, frame read-back (colour and depth), and the image
/// measures (PSNR, woodgrain energy).
#include <array>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "viewer/core/rigid_volume_mapper.h"
#include "viewer/tetray/tetray.h"

class vtkImageData;
class vtkRenderWindow;
class vtkRenderer;
class vtkVolume;
class vtkVolumeProperty;
class vtkShaderProperty;

namespace trephine::viewer::rigid {

/// A CT-like short volume (spacing 1 mm, origin 0): value 400 + 100·(R − |x − c|)·(1 + ripple·
/// sin(0.9x + 0.6y + 0.4z)), clamped to [-1000, 3000]; its 400 isosurface is the sphere of radius
/// R about c (voxel index coordinates) whatever the ripple, which tilts the gradient off the
/// surface (as density changes in bone do) and so shows where shading is sampled off the surface.
vtkSmartPointer<vtkImageData> sphereVolume(int n, double radius, const std::array<double, 3>& centre,
                                           double ripple = 0.0);
/// A slab: 400 + 100·(top − z) for z ≤ top (bone below the plane z = top), -1000 above far away.
vtkSmartPointer<vtkImageData> slabVolume(int nxy, int nz, double top);
/// A Menger sponge of `level` filling the volume's central 3^level·cell voxels: bone 1000 inside,
/// air -1000 outside, smoothed by two 3×3×3 box passes (band-limited edges); iso 0.
vtkSmartPointer<vtkImageData> mengerVolume(int level, int cell);

/// One rendered frame: RGB in [0,1] and window depth in [0,1] (1 = background), bottom-up rows.
struct Frame {
    int width = 0, height = 0;
    std::vector<float> rgb, depth;
    double ms = 0; ///< median render time of the timed renders
};

/// An off-screen scene: one volume, a fixed camera, a directional scene light.
class Scene {
  public:
    Scene(int width, int height);
    ~Scene();
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;

    /// Uses VTK's stock vtkOpenGLGPUVolumeRayCastMapper (true) or ours (false, the default).
    void useStockMapper(bool stock);
    RigidVolumeMapper* mapper() const { return m_ours; }
    vtkRenderer* renderer() const { return m_renderer; }
    vtkRenderWindow* window() const { return m_window; }
    vtkVolume* volume() const { return m_volume; }
    vtkVolumeProperty* property() const { return m_property; }

    void setInput(vtkImageData* image);
    /// Isosurface blend mode with these isovalues, each opaque (α = 1) in its colour.
    void setIsosurfaces(const std::vector<double>& values, const std::vector<std::array<double, 3>>& colours);
    /// Composite (FVR) blend mode with a preset (resources/presets).
    void setComposite(const std::string& presetName);
    void setSampleDistance(double mm);
    /// Camera at `eye` looking at `focal`, `up`, 30° view angle; clipping range from the volume.
    void lookAt(const std::array<double, 3>& eye, const std::array<double, 3>& focal, const std::array<double, 3>& up);
    /// Renders `timed` times (first an untimed warm-up render) and reads the last frame back.
    Frame render(int timed = 1);

  private:
    vtkRenderWindow* m_window;
    vtkRenderer* m_renderer;
    vtkVolume* m_volume;
    vtkVolumeProperty* m_property;
    RigidVolumeMapper* m_ours;
    vtkSmartPointer<vtkOpenGLGPUVolumeRayCastMapper> m_stock;
    vtkSmartPointer<vtkShaderProperty> m_oursShader, m_stockShader; // replacements live in the property
};

/// A frame of the CPU renderers (tetray::Image: premultiplied RGBA over black, row 0 on top) as
/// a VTK frame (RGB clamped to [0, 1], bottom-up rows; no depth).
Frame frameOf(const tetray::Image& image);

/// Writes a frame as an 8-bit RGB PNG (throws Error naming the file when it cannot).
void writePng(const Frame& f, const std::string& path);
/// PSNR (dB) of `a` against the reference `b` over RGB (peak 1); +inf when equal.
double psnr(const Frame& a, const Frame& b);
/// Woodgrain energy: mean squared difference between the luminance and its 5×5 box blur over
/// pixels whose 7×7 neighbourhood is all surface (not black background), ×10⁴. Low on a smooth, well
/// sampled surface; the stock isosurface's rings at large steps raise it.
double woodgrain(const Frame& f);
/// The slice staircase's share of the picture: the luminance less its 11×11 box blur (smooth
/// shading removed, bands and edges kept) over surface pixels, binned by each pixel's phase
/// between the scanned slices (frac(z / sliceSpacing) of its world z from the depth buffer,
/// 12 bins); the energy of the per-bin means (×10⁴). What the slices imprint on the surface
/// (rings, steps: all at the same phases) adds up; detail unrelated to the slices (sutures,
/// texture, noise) averages out. `total` (optional): the whole residual energy, for scale. The
/// frame must have been rendered by `ren` (its camera) with world z along the slices' axis.
double sliceLockedEnergy(const Frame& f, vtkRenderer* ren, double sliceSpacing, double* total = nullptr);

} // namespace trephine::viewer::rigid
