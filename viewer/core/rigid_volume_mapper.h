// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// RigidVolumeMapper: VTK's GPU ray caster (vtkOpenGLGPUVolumeRayCastMapper, VTK 9.1) extended
/// with what a surgery simulator needs (reference chapter 3 and appendix A), through
/// replacements of its tagged fragment shader (snippets in resources/shaders/trephine_*.glsl),
/// so any VTK scene can use it in place of the stock mapper:
///
/// - **Refined direct isosurfaces** (blend mode ISOSURFACE_BLEND, the volume property's
///   isovalues, colour and opacity from its transfer functions at each isovalue): every crossing
///   is refined between the previous and the current sample by the secant/bisection iteration of
///   reference Eq. 3.6-3.7 (RefinementIterations, default 4; 0 = one secant step; Refinement off =
///   VTK's stock isosurface), shaded with the gradient at the refined point. The first hit that
///   makes the pixel opaque writes its depth (WriteDepth), so polygons and the brain renderer
///   drawn afterwards composite against the surface.
/// - **Stochastic jittering** of the ray start along the ray (Jitter, in sample steps, 0..1), in
///   every blend mode, from a per-pixel integer hash (white noise, no texture).
/// - **Shadows received from polygonal actors** (AddShadowCaster): the casters are rendered from
///   one directional light (ShadowLight, or the renderer's first non-head light, or a light from
///   the camera's upper left) into a depth map; every shaded sample looks it up: hard (one
///   compare) or soft (5×5 percentage-closer taps SoftShadowOffset texels apart). Volumes cast
///   none. ShadowStrength scales the direct light lost in shadow.
/// - **Lit-sphere styles** (SetStyleLibrary, StyleRendering; reference 3.3.3, stylefx): the
///   library's sphere maps (one coherent light) shade the samples by their eye-space normal; the
///   style transfer function gives each scalar its styles and opacity. In composite mode it
///   replaces the transfer functions (with boundary emphasis, StyleEmphasis); in the refined
///   isosurface each isovalue takes the style the style transfer function gives it (isovalues it
///   leaves unstyled keep VTK's shading) under the isovalue's opacity. Shadows and jittering
///   apply as without styles. The CPU twin is the tetrahedral ray caster's styled path.
/// - **Partial updates** (UpdateSubExtent): after voxels of the input changed in place in a
///   sub-box, only that box is re-uploaded to the 3D texture (glTexSubImage3D); the input is not
///   marked modified, so VTK does not re-upload the volume.
///
/// Refinement, shadows in composite mode and the depth output apply to single-component scalar
/// volumes (CT, MR), the only ones Trephine renders; other inputs render as the stock mapper does.
/// In composite mode with shadows the sample compositing is ours (gradient opacity is ignored).
#include <optional>
#include <string>
#include <vector>

#include <vtkOpenGLGPUVolumeRayCastMapper.h>
#include <vtkSmartPointer.h>

#include "viewer/tetray/packed_styles.h"

class vtkActor;
class vtkLight;
class vtkTextureObject;
class vtkOpenGLFramebufferObject;
class vtkOpenGLVertexArrayObject;
class vtkShaderProgram;
class vtkOpenGLRenderWindow;

namespace trephine::viewer {

class RigidVolumeMapper : public vtkOpenGLGPUVolumeRayCastMapper {
  public:
    static RigidVolumeMapper* New();
    vtkTypeMacro(RigidVolumeMapper, vtkOpenGLGPUVolumeRayCastMapper)
    void PrintSelf(ostream& os, vtkIndent indent) override;

    enum ShadowModes { ShadowsOff = 0, ShadowsHard = 1, ShadowsSoft = 2 };

    ///@{
    /// Intersection refinement of isosurfaces (default on). Off: VTK's stock isosurface.
    vtkSetMacro(Refinement, bool);
    vtkGetMacro(Refinement, bool);
    vtkBooleanMacro(Refinement, bool);
    ///@}
    ///@{
    /// Secant/bisection iterations per crossing (default 4, clamped to -1..16). 0: one secant
    /// step; -1: no refinement at all (the first sample past the crossing, as VTK, with depth).
    vtkSetClampMacro(RefinementIterations, int, -1, 16);
    vtkGetMacro(RefinementIterations, int);
    ///@}
    ///@{
    /// Thin-surface-safe stepping for isosurfaces (default on): a grid of bricks (4³ voxels, each
    /// with the min and max over its trilinear support, dilated by as many bricks as a step
    /// spans) tells which steps
    /// may hold a crossing; those are walked in sub-steps of SubStepVoxels voxels, the others
    /// taken whole. So a coarse step neither misses bone thinner than the step nor pays for fine
    /// steps away from the surface. Off: every step is taken whole (crossings within one step
    /// that enter and leave are missed).
    vtkSetMacro(SubStepping, bool);
    vtkGetMacro(SubStepping, bool);
    vtkBooleanMacro(SubStepping, bool);
    vtkSetClampMacro(SubStepVoxels, double, 0.05, 8.0);
    vtkGetMacro(SubStepVoxels, double);
    ///@}
    ///@{
    /// Exact crossings (default on): the steps the bricks flag (as for sub-stepping) are solved
    /// cell by cell — along the ray the trilinear field of a cell is a cubic, split at its
    /// extrema (Marmitt et al. 2004), so a lens of bone thinner than any sub-step is found and a
    /// field that only touches the isovalue is not; the root is polished on the cubic (no
    /// fetches). Replaces the sub-steps where on; needs a volume in one texture block (else the
    /// sub-steps are used) and SubStepping on (it is the exact form of thin-surface-safe
    /// stepping). The CPU twin is simulation/image/cell_crossing.h.
    vtkSetMacro(ExactCrossings, bool);
    vtkGetMacro(ExactCrossings, bool);
    vtkBooleanMacro(ExactCrossings, bool);
    ///@}
    ///@{
    /// Whole-ray brick traversal for exact crossings (default off for now; bench rigid and the
    /// tests turn it on): instead of VTK's march, each
    /// ray is walked once through the brick grid (a 3D DDA over 16³-voxel macro bricks, and in
    /// those that may hold a crossing over their 4³-voxel bricks, each with the range of its
    /// cells' corners, not dilated); a brick whose range lies inside the current
    /// isovalue interval is passed in one step, the others are walked cell by cell with the
    /// exact cubic. The picture no longer depends on the sample distance (nor on jitter), and the
    /// cost follows the bricks a ray crosses and the cells near the surface, not the step count.
    /// Needs ExactCrossings in effect and no cropping (VTK's per-sample cropping regions).
    vtkSetMacro(BrickTraversal, bool);
    vtkGetMacro(BrickTraversal, bool);
    vtkBooleanMacro(BrickTraversal, bool);
    /// Whether the last render walked whole rays through the bricks.
    bool GetLastRenderWholeRay() const { return LastRenderWholeRay; }
    ///@}
    ///@{
    /// The refined isosurface searches the ray's last partial step too, from the last whole step
    /// to where the ray ends (default on); off: VTK's loop as it is, which ends at the last
    /// whole step (surfaces in between are lost: silhouettes at the volume's far faces).
    vtkSetMacro(IsoTail, bool);
    vtkGetMacro(IsoTail, bool);
    vtkBooleanMacro(IsoTail, bool);
    ///@}
    ///@{
    /// Jitter of the ray start in sample steps (0 = off, default; 1 = up to a whole step).
    vtkSetClampMacro(Jitter, double, 0.0, 1.0);
    vtkGetMacro(Jitter, double);
    ///@}
    ///@{
    /// Refined isosurfaces write the depth of the first opaque hit (default on).
    vtkSetMacro(WriteDepth, bool);
    vtkGetMacro(WriteDepth, bool);
    vtkBooleanMacro(WriteDepth, bool);
    ///@}
    ///@{
    /// Received shadows: ShadowsOff (default), ShadowsHard, ShadowsSoft.
    vtkSetClampMacro(ShadowMode, int, ShadowsOff, ShadowsSoft);
    vtkGetMacro(ShadowMode, int);
    void SetShadowModeToOff() { SetShadowMode(ShadowsOff); }
    void SetShadowModeToHard() { SetShadowMode(ShadowsHard); }
    void SetShadowModeToSoft() { SetShadowMode(ShadowsSoft); }
    ///@}
    ///@{
    /// Soft shadows: spacing of the filter taps in shadow-map texels (default 1.5).
    vtkSetClampMacro(SoftShadowOffset, double, 0.0, 64.0);
    vtkGetMacro(SoftShadowOffset, double);
    ///@}
    ///@{
    /// Share of the direct light lost in shadow (default 0.8).
    vtkSetClampMacro(ShadowStrength, double, 0.0, 1.0);
    vtkGetMacro(ShadowStrength, double);
    ///@}
    ///@{
    /// Shadow-map size in texels (default 1024).
    vtkSetClampMacro(ShadowMapResolution, int, 16, 8192);
    vtkGetMacro(ShadowMapResolution, int);
    ///@}
    /// Depth bias of the shadow compare, in units of the shadow map's depth range (default 0.002).
    vtkSetMacro(ShadowBias, double);
    vtkGetMacro(ShadowBias, double);
    /// Polygonal actors whose shadows the volume receives (their mapper's input must be polydata).
    void AddShadowCaster(vtkActor* actor);
    void RemoveShadowCaster(vtkActor* actor);
    void RemoveAllShadowCasters();
    /// The light that casts the shadows (its direction is used; position → focal point). nullptr:
    /// the renderer's first switched-on light that is not a headlight, else one from the camera's
    /// upper left.
    void SetShadowLight(vtkLight* light);
    vtkLight* GetShadowLight() const;

    ///@{
    /// Lit-sphere styles: a style library packed for the renderers (its sphere maps and style
    /// table; stylefx::pack of the CT or MRI style transfer function) shades the volume while
    /// StyleRendering is on (default off). Throws trephine::Error for inconsistent sizes (the
    /// mapper keeps the previous library). Uploaded at the next render.
    void SetStyleLibrary(const tetray::PackedStyles& library);
    void RemoveStyleLibrary();
    bool HasStyleLibrary() const { return StyleLibrary.has_value(); }
    vtkSetMacro(StyleRendering, bool);
    vtkGetMacro(StyleRendering, bool);
    vtkBooleanMacro(StyleRendering, bool);
    /// Boundary emphasis in composite mode: opacity × smoothstep(low, high, |∇scalar| per voxel)
    /// (default 40..160, for CT in HU); high ≤ low: off.
    vtkSetVector2Macro(StyleEmphasis, double);
    vtkGetVector2Macro(StyleEmphasis, double);
    /// Whether the last render shaded with styles (a library, StyleRendering on, a scalar volume,
    /// composite or refined isosurface).
    vtkGetMacro(LastRenderStyled, bool);
    ///@}

    /// Re-uploads the voxels of `extent` (xmin,xmax,ymin,ymax,zmin,zmax, inclusive, in the input's
    /// structured extent, clamped to it) from the input's scalars to the 3D texture. Returns false
    /// (and does nothing) when no texture exists yet (before the first render) or the texture is
    /// split into blocks; the caller then marks the input modified instead. Needs the render
    /// window's context current (call it from a render or with MakeCurrent()).
    bool UpdateSubExtent(vtkRenderer* ren, const int extent[6]);
    /// The voxels uploaded by UpdateSubExtent calls so far (for tests and benchmarks).
    vtkGetMacro(SubExtentVoxelsUploaded, long long);

    void ReleaseGraphicsResources(vtkWindow* window) override;

  protected:
    RigidVolumeMapper();
    ~RigidVolumeMapper() override;
    void GPURender(vtkRenderer* ren, vtkVolume* vol) override;

  private:
    void UpdateReplacements(vtkVolume* vol, bool iso, bool shadows, bool styles);
    void UploadStyles(vtkOpenGLRenderWindow* rw, bool styles);
    void SetStyleUniforms(vtkRenderer* ren, vtkVolume* vol, bool styles);
    void BuildBricks(const int* extent); // nullptr: all; else the bricks a voxel box touches
    void UploadBricks(vtkOpenGLRenderWindow* rw);
    bool RenderShadowMap(vtkRenderer* ren, vtkVolume* vol);

    bool Refinement = true;
    bool SubStepping = true;
    bool ExactCrossings = true;
    bool IsoTail = true;
    bool BrickTraversal = false;
    bool LastRenderWholeRay = false;
    double SubStepVoxels = 0.5;
    static constexpr int BrickSize = 4;
    int BrickDilation = 1; // in bricks: covers one step
    std::vector<float> BrickRaw, BrickDilated; // (min, max) per brick
    int BrickDims[3] = {0, 0, 0};
    vtkMTimeType BrickBuiltFor = 0;
    vtkSmartPointer<vtkTextureObject> BrickTexture, RawBrickTexture, MacroTexture;
    static constexpr int MacroSize = 4;  // bricks per macro-brick edge (16 voxels)
    std::vector<float> MacroRaw;         // (min, max) per macro brick
    int MacroDims[3] = {0, 0, 0};
    bool BricksDirty = true;
    int RefinementIterations = 4;
    double Jitter = 0.0;
    bool WriteDepth = true;
    int ShadowMode = ShadowsOff;
    double SoftShadowOffset = 1.5;
    double ShadowStrength = 0.8;
    double ShadowBias = 0.002;
    int ShadowMapResolution = 1024;
    long long SubExtentVoxelsUploaded = 0;
    std::optional<tetray::PackedStyles> StyleLibrary;
    bool StyleRendering = false;
    double StyleEmphasis[2] = {40.0, 160.0};
    bool LastRenderStyled = false;
    bool StylesDirty = true;
    float StyleRange[4] = {0, 1, 2, 2};
    vtkSmartPointer<vtkTextureObject> StyleMaps, StyleTable;
    std::vector<vtkSmartPointer<vtkActor>> ShadowCasters;
    vtkSmartPointer<vtkLight> ShadowLight;

    // GL resources of the shadow map.
    vtkSmartPointer<vtkTextureObject> ShadowDepth, ShadowColour;
    vtkSmartPointer<vtkOpenGLFramebufferObject> ShadowFbo;
    vtkSmartPointer<vtkOpenGLVertexArrayObject> ShadowVao;
    vtkShaderProgram* ShadowProgram = nullptr; // owned by the window's shader cache
    float ShadowMatrix[16] = {};
    std::string ReplacementKey;

    RigidVolumeMapper(const RigidVolumeMapper&) = delete;
    void operator=(const RigidVolumeMapper&) = delete;
};

} // namespace trephine::viewer
