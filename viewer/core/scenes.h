// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The views' scenes, independent of any window: the 3D volume view and the slice views. The
/// Qt widgets and the headless renderer (`trephine render`) both drive these, so what the GUI
/// shows and what the CLI writes are the same pictures.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "simulation/image/reslice.h"
#include "simulation/mesh/tet_mesh.h"
#include "viewer/core/rigid_volume_mapper.h"
#include "viewer/core/tool_model.h"
#include "viewer/core/volume_preset.h"

class vtkRenderer;
class vtkVolume;
class vtkImageActor;
class vtkImageData;
class vtkTextActor;
class vtkActor2D;
class vtkPoints;

namespace trephine::viewer {

/// A planned trajectory as the views draw it (patient LPS mm). The plan itself lives in
/// planning/; the views only need its geometry.
struct TrajectoryOverlay {
    std::optional<glm::dvec3> entry, target;
    double craniotomyRadiusMm = 15.0;
    bool selected = false;
    /// Depth ranges (mm from the entry) where the path comes within the margin of a structure at
    /// risk: drawn red over the trajectory in every view.
    std::vector<std::pair<double, double>> nearRuns;
};

/// How the 3D view draws the CT: full volume rendering with the preset's transfer functions, or
/// the preset's refined isosurfaces (bone; skin and bone).
enum class VolumeMode { Composite, Isosurface };

/// A volume rendered by VTK's GPU ray caster, extended (RigidVolumeMapper: refined isosurfaces,
/// jittering, the drill's shadow, sub-box updates), in the patient frame. One light, from the
/// camera's upper left, shades the volume and the polygons and casts the shadows.
class VolumeScene {
  public:
    explicit VolumeScene(vtkRenderer* renderer);
    ~VolumeScene();
    /// Shows `image` with `preset`; the image is copied into VTK.
    void setImage(const Image& image, const VolumePreset& preset);
    /// Changes the transfer functions and isosurfaces only (the volume stays on the GPU).
    void setPreset(const VolumePreset& preset);
    /// Camera looking at the patient's face (from anterior), superior up, whole volume in view.
    void resetCamera();
    /// Sample distance of the ray caster, mm (smaller: slower, finer).
    void setSampleDistance(double mm);
    vtkVolume* volume() const;
    vtkRenderer* renderer() const { return m_renderer; }
    RigidVolumeMapper* mapper() const;
    /// Composite (default; jittered by one step) or refined isosurfaces (the preset's; throws
    /// Error when it has none). Refinement can be switched off on mapper() for comparisons.
    void setMode(VolumeMode mode);
    VolumeMode mode() const;
    /// Lit-sphere styles (a library's CT styles packed by stylefx: skin, bone, …; in the
    /// isosurface each isovalue takes its style) in place of the preset's colours and VTK's
    /// lighting; nullptr: the preset again. Throws Error for inconsistent sizes.
    void setStyles(const tetray::PackedStyles* styles);
    bool styled() const;
    /// Shows the drill at `toolToPatient` (tool frame of tool_model.h → LPS mm), casting a soft
    /// shadow on the volume; nullopt hides it.
    void setDrill(const BurrSpec& burr, const std::optional<glm::dmat4>& toolToPatient);
    vtkActor* drillActor() const;
    /// The voxels of `image` (the image given to setImage, edited) in the index box [lo, hi]
    /// changed: copies them into the scene's copy and re-uploads only that box to the GPU (the
    /// whole volume when the box cannot be uploaded alone). Returns the voxels uploaded.
    long long updateVoxels(const Image& image, const glm::ivec3& lo, const glm::ivec3& hi);
    /// Shows the boundary surface of a tetrahedral mesh (patient mm) as a polygonal actor, and
    /// cuts the volume away on the patient's right (x < `cutX`) so the mesh inside shows.
    void showMesh(const TetMesh& mesh, const std::array<double, 3>& colour, double cutX = 0.0);
    /// Cuts the volume away where patient x < `cutX` (the patient's right, LPS).
    void cutAwayBelowX(double cutX);
    void removeCut();
    /// Draws trajectories (line entry→target, entry and target markers) and their craniotomy
    /// discs (centred on the entry, perpendicular to the trajectory) in 3D.
    void setTrajectories(const std::vector<TrajectoryOverlay>& t);
    /// A surface patch coloured by clearance (mm): `points` on a side×side grid (row-major, a
    /// cell drawn where its four corners are `valid`), red below 0, through yellow at `marginMm`,
    /// green from 2·margin; with a colour bar in mm. Empty points (or a margin ≤ 0) remove it.
    void setClearanceMap(const std::vector<glm::dvec3>& points, const std::vector<std::uint8_t>& valid, int side,
                         const std::vector<float>& clearanceMm, double marginMm);
    /// Outlines of the slice planes (clipped to the volume's box) in their pane colours; empty: none.
    void setSlicePlanes(const std::vector<std::pair<SlicePlane, std::array<double, 3>>>& planes);

  private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    vtkRenderer* m_renderer;
};

/// A slice view: the volume resliced on a patient-frame plane at true aspect, window/level,
/// orientation letters, a scale bar and the slice position in mm.
class SliceScene {
  public:
    SliceScene(vtkRenderer* renderer, SliceOrientation orientation);
    ~SliceScene();
    void setImage(const Image* image); ///< not owned; must outlive the scene or be reset
    void setCursor(const glm::dvec3& patientLps); ///< the slice passes through this point
    glm::dvec3 cursor() const;
    void setWindow(double level, double width);
    /// Reslices for a viewport of `width`×`height` device pixels (call on resize and changes).
    void update(int width, int height);
    SliceOrientation orientation() const;
    const Slice& slice() const; ///< the last resliced image (values in image units, e.g. HU)
    /// Text shown for the slice position, e.g. "S 12.0 mm".
    std::string positionLabel() const;
    /// Draws the outline of a 0/1 mask (on any grid, patient frame) over the slice; nullptr: none.
    void setOutline(const Image* mask, const std::array<double, 3>& colour);
    /// Trajectories projected onto the slice: the part in front of the slice (toward the viewer)
    /// bright, the part behind dim; entry (green) and target (red) markers, filled within 2 mm
    /// of the slice; the craniotomy disc's outline.
    void setTrajectories(const std::vector<TrajectoryOverlay>& t);
    /// An oblique plane instead of the standard one (the along-trajectory view); nullopt: standard.
    void setPlane(const std::optional<SlicePlane>& plane);
    /// The plane shown (standard through the cursor, or the oblique one).
    SlicePlane plane() const;
    /// VTK display coordinates (pixels, origin bottom-left) → patient LPS mm on the slice plane,
    /// for the viewport of the last update().
    glm::dvec3 displayToPatient(double x, double y) const;
    /// Patient LPS mm → (display x, display y, signed distance to the plane along its normal, mm).
    glm::dvec3 patientToDisplay(const glm::dvec3& p) const;
    /// View zoom (1 = the whole image fits) and pan (mm along the screen's right and up); the
    /// slice position (cursor) is unchanged by either.
    void setZoom(double zoom);
    double zoom() const;
    void panBy(double rightMm, double upMm);
    void resetView();

  private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

/// Colours of the panes, as 3D Slicer uses them (red axial, yellow sagittal, green coronal).
std::array<double, 3> paneColour(SliceOrientation o);

/// The view ray under a display pixel (x, y from the bottom left, device pixels): from the near
/// clipping plane toward the far one, `length` mm long; nullopt for a degenerate projection.
struct ViewRay {
    glm::dvec3 origin{0.0}, dir{0, 0, 1};
    double length = 0.0;
};
std::optional<ViewRay> viewRay(vtkRenderer* renderer, double x, double y);

} // namespace trephine::viewer
