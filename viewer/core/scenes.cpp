// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/scenes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkPlane.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkLight.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapper3D.h>
#include <vtkImageProperty.h>
#include <vtkMatrix4x4.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty2D.h>
#include <vtkRenderer.h>
#include <vtkTextActor.h>
#include <vtkScalarBarActor.h>
#include <vtkColorTransferFunction.h>
#include <vtkCoordinate.h>
#include <vtkTextProperty.h>
#include <vtkVolume.h>
#include <vtkVolumeProperty.h>
#include <vtkCellData.h>
#include <vtkUnsignedCharArray.h>

#include "viewer/core/vtk_image.h"

namespace trephine::viewer {

std::array<double, 3> paneColour(SliceOrientation o) {
    switch (o) {
    case SliceOrientation::Axial: return {0.95, 0.33, 0.28};
    case SliceOrientation::Sagittal: return {0.93, 0.84, 0.29};
    case SliceOrientation::Coronal: return {0.43, 0.69, 0.34};
    }
    return {1, 1, 1};
}

// ---- VolumeScene --------------------------------------------------------------------------------

namespace {

using Colour = std::array<double, 3>;
constexpr Colour kEntryColour{0.2, 1.0, 0.3}, kTargetColour{1.0, 0.25, 0.2}, kTrajColour{0.3, 0.95, 1.0},
    kCraniotomyColour{1.0, 0.65, 0.15}, kRiskColour{1.0, 0.1, 0.1};

/// The red runs of a trajectory (TrajectoryOverlay::nearRuns) as segments in the patient frame.
std::vector<std::pair<glm::dvec3, glm::dvec3>> nearSegments(const TrajectoryOverlay& t) {
    std::vector<std::pair<glm::dvec3, glm::dvec3>> out;
    if (!t.entry || !t.target) return out;
    const double len = glm::length(*t.target - *t.entry);
    if (!(len > 0)) return out;
    const glm::dvec3 dir = (*t.target - *t.entry) / len;
    for (const auto& [a, b] : t.nearRuns) {
        // A run of one sample still shows: at least 1 mm long.
        const double lo = std::clamp(std::min(a, b - 1.0), 0.0, len), hi = std::clamp(std::max(b, a + 1.0), 0.0, len);
        out.push_back({*t.entry + dir * lo, *t.entry + dir * hi});
    }
    return out;
}

/// Line cells with one RGB colour per cell.
struct LineBuilder {
    vtkSmartPointer<vtkPoints> pts = vtkSmartPointer<vtkPoints>::New();
    vtkSmartPointer<vtkCellArray> lines = vtkSmartPointer<vtkCellArray>::New();
    vtkSmartPointer<vtkCellArray> verts = vtkSmartPointer<vtkCellArray>::New();
    vtkSmartPointer<vtkUnsignedCharArray> colours = vtkSmartPointer<vtkUnsignedCharArray>::New();
    LineBuilder() {
        colours->SetNumberOfComponents(3);
        colours->SetName("Colors");
    }
    void colour(const Colour& c, double scale = 1.0) {
        colours->InsertNextTuple3(255 * c[0] * scale, 255 * c[1] * scale, 255 * c[2] * scale);
    }
    void polyline(const std::vector<glm::dvec3>& p, bool closed, const Colour& c, double scale = 1.0) {
        if (p.size() < 2) return;
        std::vector<vtkIdType> ids;
        for (const glm::dvec3& q : p) ids.push_back(pts->InsertNextPoint(q.x, q.y, q.z));
        if (closed) ids.push_back(ids.front());
        lines->InsertNextCell(vtkIdType(ids.size()), ids.data());
        colour(c, scale);
    }
    vtkSmartPointer<vtkPolyData> build() {
        auto poly = vtkSmartPointer<vtkPolyData>::New();
        poly->SetPoints(pts);
        poly->SetLines(lines);
        poly->GetCellData()->SetScalars(colours);
        return poly;
    }
};

/// n points on the circle of `radius` around `centre` in the plane with normal `normal`.
std::vector<glm::dvec3> circle(const glm::dvec3& centre, const glm::dvec3& normal, double radius, int n = 64) {
    const glm::dvec3 nn = glm::normalize(normal);
    const glm::dvec3 a = glm::normalize(glm::cross(nn, std::abs(nn.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0)));
    const glm::dvec3 b = glm::cross(nn, a);
    std::vector<glm::dvec3> out;
    for (int i = 0; i < n; ++i) {
        const double t = 2.0 * M_PI * i / n;
        out.push_back(centre + radius * (std::cos(t) * a + std::sin(t) * b));
    }
    return out;
}

vtkSmartPointer<vtkActor> lineActor(vtkPolyData* poly, double width) {
    auto m = vtkSmartPointer<vtkPolyDataMapper>::New();
    m->SetInputData(poly);
    m->SetScalarModeToUseCellData();
    auto a = vtkSmartPointer<vtkActor>::New();
    a->SetMapper(m);
    a->GetProperty()->SetLineWidth(float(width));
    a->GetProperty()->SetLighting(false);
    a->PickableOff();
    return a;
}

} // namespace

struct VolumeScene::Impl {
    vtkSmartPointer<vtkActor> trajLines, trajPoints, trajDiscs, planes, drill, clearance;
    vtkSmartPointer<vtkScalarBarActor> clearanceLegend;
    std::string drillName;
    vtkSmartPointer<RigidVolumeMapper> mapper = vtkSmartPointer<RigidVolumeMapper>::New();
    vtkSmartPointer<vtkLight> light = vtkSmartPointer<vtkLight>::New();
    vtkSmartPointer<vtkLight> fill = vtkSmartPointer<vtkLight>::New();
    std::vector<vtkSmartPointer<vtkActor>> extra; ///< other actors this scene added
    VolumePreset preset;
    VolumeMode mode = VolumeMode::Composite;
    vtkSmartPointer<vtkVolume> volume = vtkSmartPointer<vtkVolume>::New();
    vtkSmartPointer<vtkVolumeProperty> property = vtkSmartPointer<vtkVolumeProperty>::New();
    vtkSmartPointer<vtkImageData> data;
    ImageGeometry geometry;
};

VolumeScene::VolumeScene(vtkRenderer* renderer) : m_impl(std::make_unique<Impl>()), m_renderer(renderer) {
    m_impl->mapper->SetAutoAdjustSampleDistances(false);
    m_impl->mapper->SetSampleDistance(0.5);
    m_impl->mapper->SetBlendModeToComposite();
    m_impl->mapper->SetJitter(1.0);
    m_impl->mapper->SetShadowModeToSoft();
    m_impl->mapper->SetShadowStrength(0.75);
    m_impl->volume->SetMapper(m_impl->mapper);
    // The key light: from the camera's upper left, moving with the camera; it casts the shadows.
    m_impl->light->SetLightTypeToCameraLight();
    m_impl->light->SetPositional(false);
    m_impl->light->SetPosition(-0.3, 0.4, 1.0);
    m_impl->light->SetFocalPoint(0, 0, 0);
    // VTK's volume shading takes the ambient term from the lights' ambient colour (black by
    // default) as soon as the light is not a plain headlight: give it one.
    m_impl->light->SetAmbientColor(1, 1, 1);
    m_renderer->AddLight(m_impl->light);
    // A fill light from the camera so that what faces the viewer stays readable.
    vtkLight* fill = m_impl->fill;
    fill->SetLightTypeToHeadlight();
    fill->SetIntensity(0.45);
    m_renderer->AddLight(fill);
    m_impl->volume->SetProperty(m_impl->property);
    m_renderer->SetBackground(0.08, 0.09, 0.11);
    m_renderer->SetBackground2(0.20, 0.22, 0.26);
    m_renderer->GradientBackgroundOn();
}

VolumeScene::~VolumeScene() {
    // Everything this scene put into the renderer goes with it (a new session on the same view
    // must not draw the old one's drill, or light the skull twice).
    if (!m_renderer) return;
    m_renderer->RemoveVolume(m_impl->volume);
    for (vtkActor* a : {m_impl->trajLines.Get(), m_impl->trajPoints.Get(), m_impl->trajDiscs.Get(), m_impl->planes.Get(), m_impl->drill.Get()})
        if (a) m_renderer->RemoveActor(a);
    for (const auto& a : m_impl->extra) m_renderer->RemoveActor(a);
    m_renderer->RemoveLight(m_impl->light);
    m_renderer->RemoveLight(m_impl->fill);
}

void VolumeScene::setImage(const Image& image, const VolumePreset& preset) {
    m_impl->data = toVtkImage(image);
    m_impl->geometry = image.geometry();
    m_impl->mapper->SetInputData(m_impl->data);
    m_impl->volume->SetUserMatrix(patientMatrix(image.geometry()));
    m_impl->preset = preset;
    if (m_impl->mode == VolumeMode::Isosurface && preset.isosurfaces.empty()) m_impl->mode = VolumeMode::Composite;
    setMode(m_impl->mode);
    if (!m_renderer->HasViewProp(m_impl->volume)) m_renderer->AddVolume(m_impl->volume);
}

void VolumeScene::setPreset(const VolumePreset& preset) {
    m_impl->preset = preset;
    if (m_impl->mode == VolumeMode::Isosurface && preset.isosurfaces.empty()) m_impl->mode = VolumeMode::Composite;
    setMode(m_impl->mode);
}

void VolumeScene::resetCamera() {
    vtkCamera* cam = m_renderer->GetActiveCamera();
    const glm::dvec3 c = m_impl->geometry.centre();
    // Anterior is −y in LPS: the camera sits in front of the face, superior (+z) up.
    cam->SetFocalPoint(c.x, c.y, c.z);
    cam->SetPosition(c.x, c.y - 500.0, c.z);
    cam->SetViewUp(0, 0, 1);
    cam->SetViewAngle(30);
    m_renderer->ResetCamera();
    cam->Dolly(1.15);
    m_renderer->ResetCameraClippingRange();
}

void VolumeScene::setSampleDistance(double mm) { m_impl->mapper->SetSampleDistance(float(mm)); }

vtkVolume* VolumeScene::volume() const { return m_impl->volume; }

RigidVolumeMapper* VolumeScene::mapper() const { return m_impl->mapper; }

VolumeMode VolumeScene::mode() const { return m_impl->mode; }

void VolumeScene::setMode(VolumeMode mode) {
    if (mode == VolumeMode::Isosurface) {
        applyIsosurfacePreset(m_impl->preset, m_impl->property); // throws when it has none
        m_impl->mapper->SetBlendModeToIsoSurface();
        m_impl->mapper->SetJitter(0.0); // refinement makes the surface exact; no noise needed
    } else {
        if (!m_impl->preset.scalarOpacity.empty()) applyPreset(m_impl->preset, m_impl->property);
        m_impl->mapper->SetBlendModeToComposite();
        m_impl->mapper->SetJitter(1.0);
    }
    m_impl->mode = mode;
}

void VolumeScene::setStyles(const tetray::PackedStyles* styles) {
    if (styles) {
        m_impl->mapper->SetStyleLibrary(*styles); // throws for inconsistent sizes
        m_impl->mapper->StyleRenderingOn();
    } else {
        m_impl->mapper->StyleRenderingOff();
    }
}

bool VolumeScene::styled() const { return m_impl->mapper->GetStyleRendering() && m_impl->mapper->HasStyleLibrary(); }

void VolumeScene::setDrill(const BurrSpec& burr, const std::optional<glm::dmat4>& toolToPatient) {
    if (!toolToPatient) {
        if (m_impl->drill) m_impl->drill->SetVisibility(false);
        return;
    }
    if (!m_impl->drill || m_impl->drillName != burr.name) {
        if (m_impl->drill) {
            m_renderer->RemoveActor(m_impl->drill);
            m_impl->mapper->RemoveShadowCaster(m_impl->drill);
        }
        auto m = vtkSmartPointer<vtkPolyDataMapper>::New();
        m->SetInputData(drillPolyData(burr));
        m_impl->drill = vtkSmartPointer<vtkActor>::New();
        m_impl->drill->SetMapper(m);
        m_impl->drill->GetProperty()->SetColor(0.78, 0.80, 0.84);
        m_impl->drill->GetProperty()->SetSpecular(0.6);
        m_impl->drill->GetProperty()->SetSpecularPower(40);
        m_impl->drill->GetProperty()->SetDiffuse(0.7);
        m_impl->drillName = burr.name;
        m_renderer->AddActor(m_impl->drill);
        m_impl->mapper->AddShadowCaster(m_impl->drill);
    }
    auto mat = vtkSmartPointer<vtkMatrix4x4>::New();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) mat->SetElement(r, c, (*toolToPatient)[c][r]);
    m_impl->drill->SetUserMatrix(mat);
    m_impl->drill->SetVisibility(true);
}

vtkActor* VolumeScene::drillActor() const { return m_impl->drill; }

long long VolumeScene::updateVoxels(const Image& image, const glm::ivec3& lo, const glm::ivec3& hi) {
    vtkImageData* data = m_impl->data;
    if (!data) return 0;
    const glm::ivec3 d = image.geometry().dims;
    int e[6];
    for (int k = 0; k < 3; ++k) {
        e[2 * k] = std::max(0, lo[k]);
        e[2 * k + 1] = std::min(d[k] - 1, hi[k]);
        if (e[2 * k] > e[2 * k + 1]) return 0;
    }
    copyVoxels(image, data, e);
    if (m_impl->mapper->UpdateSubExtent(m_renderer, e))
        return (long long)(e[1] - e[0] + 1) * (e[3] - e[2] + 1) * (e[5] - e[4] + 1);
    data->Modified(); // no texture yet (or split into blocks): the next render uploads it whole
    return (long long)d.x * d.y * d.z;
}

void VolumeScene::showMesh(const TetMesh& mesh, const std::array<double, 3>& colour, double cutX) {
    auto pts = vtkSmartPointer<vtkPoints>::New();
    for (const glm::vec3& p : mesh.positions) pts->InsertNextPoint(p.x, p.y, p.z);
    auto tris = vtkSmartPointer<vtkCellArray>::New();
    for (const BoundaryFace& bf : mesh.boundaryFaces) {
        const glm::ivec4 t = mesh.tets[std::size_t(bf.tet)];
        const vtkIdType ids[3] = {t[kTetFaces[bf.face][0]], t[kTetFaces[bf.face][1]], t[kTetFaces[bf.face][2]]};
        tris->InsertNextCell(3, ids);
    }
    auto poly = vtkSmartPointer<vtkPolyData>::New();
    poly->SetPoints(pts);
    poly->SetPolys(tris);
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputData(poly);
    auto actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(colour[0], colour[1], colour[2]);
    actor->GetProperty()->SetEdgeVisibility(true);
    actor->GetProperty()->SetEdgeColor(0.45 * colour[0], 0.45 * colour[1], 0.45 * colour[2]);
    actor->GetProperty()->SetSpecular(0.2);
    m_renderer->AddActor(actor);
    m_impl->extra.push_back(actor);
    // Cut the skull away on the patient's right (LPS: −x) so the brain shows.
    cutAwayBelowX(cutX);
}

void VolumeScene::setClearanceMap(const std::vector<glm::dvec3>& points, const std::vector<std::uint8_t>& valid, int side,
                                  const std::vector<float>& clearanceMm, double marginMm) {
    if (m_impl->clearance) m_renderer->RemoveActor(m_impl->clearance);
    if (m_impl->clearanceLegend) m_renderer->RemoveActor2D(m_impl->clearanceLegend);
    m_impl->clearance = nullptr;
    m_impl->clearanceLegend = nullptr;
    if (points.empty() || side < 2 || points.size() != std::size_t(side) * std::size_t(side) || valid.size() != points.size() ||
        clearanceMm.size() != points.size() || !(marginMm > 0))
        return;
    // Red where the tool would enter a structure (< 0 mm), through yellow at the margin to green
    // from twice the margin; the colour bar shows the same map in mm.
    auto lut = vtkSmartPointer<vtkColorTransferFunction>::New();
    lut->AddRGBPoint(-marginMm, 1.0, 0.1, 0.1);
    lut->AddRGBPoint(0.0, 1.0, 0.1, 0.1);
    lut->AddRGBPoint(marginMm, 1.0, 0.9, 0.1);
    lut->AddRGBPoint(2.0 * marginMm, 0.2, 0.8, 0.3);
    lut->AddRGBPoint(3.0 * marginMm, 0.2, 0.8, 0.3);
    lut->ClampingOn();
    auto pts = vtkSmartPointer<vtkPoints>::New();
    auto vals = vtkSmartPointer<vtkFloatArray>::New();
    vals->SetName("clearance_mm");
    for (std::size_t i = 0; i < points.size(); ++i) {
        pts->InsertNextPoint(points[i].x, points[i].y, points[i].z);
        vals->InsertNextValue(std::clamp(clearanceMm[i], float(-marginMm), float(3.0 * marginMm)));
    }
    auto tris = vtkSmartPointer<vtkCellArray>::New();
    for (int b = 0; b + 1 < side; ++b)
        for (int a = 0; a + 1 < side; ++a) {
            const vtkIdType q[4] = {vtkIdType(b * side + a), vtkIdType(b * side + a + 1), vtkIdType((b + 1) * side + a + 1),
                                    vtkIdType((b + 1) * side + a)};
            if (!valid[std::size_t(q[0])] || !valid[std::size_t(q[1])] || !valid[std::size_t(q[2])] || !valid[std::size_t(q[3])]) continue;
            tris->InsertNextCell(4, q);
        }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetPolys(tris);
    pd->GetPointData()->SetScalars(vals);
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputData(pd);
    mapper->SetLookupTable(lut);
    mapper->SetScalarRange(-marginMm, 3.0 * marginMm);
    mapper->SetScalarModeToUsePointData();
    mapper->ScalarVisibilityOn();
    m_impl->clearance = vtkSmartPointer<vtkActor>::New();
    m_impl->clearance->SetMapper(mapper);
    m_impl->clearance->GetProperty()->SetAmbient(0.3);
    m_renderer->AddActor(m_impl->clearance);
    auto bar = vtkSmartPointer<vtkScalarBarActor>::New();
    bar->SetLookupTable(lut);
    bar->SetTitle("clearance of the path to the target (mm)");
    bar->SetNumberOfLabels(5);
    bar->SetLabelFormat("%.0f");
    bar->SetOrientationToHorizontal();
    bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    bar->GetPositionCoordinate()->SetValue(0.05, 0.02);
    bar->SetWidth(0.55);
    bar->SetHeight(0.11);
    bar->SetUnconstrainedFontSize(true);
    bar->GetTitleTextProperty()->SetFontSize(13);
    bar->GetLabelTextProperty()->SetFontSize(12);
    for (vtkTextProperty* t : {bar->GetTitleTextProperty(), bar->GetLabelTextProperty()}) {
        t->SetColor(1.0, 1.0, 1.0);
        t->SetBold(false);
        t->SetItalic(false);
        t->SetShadow(true);
    }
    m_impl->clearanceLegend = bar;
    m_renderer->AddActor2D(bar);
}

void VolumeScene::setTrajectories(const std::vector<TrajectoryOverlay>& ts) {
    for (vtkActor* a : {m_impl->trajLines.Get(), m_impl->trajPoints.Get(), m_impl->trajDiscs.Get()})
        if (a) m_renderer->RemoveActor(a);
    LineBuilder lines;
    auto pts = vtkSmartPointer<vtkPoints>::New();
    auto verts = vtkSmartPointer<vtkCellArray>::New();
    auto pcol = vtkSmartPointer<vtkUnsignedCharArray>::New();
    pcol->SetNumberOfComponents(3);
    auto discPts = vtkSmartPointer<vtkPoints>::New();
    auto discPolys = vtkSmartPointer<vtkCellArray>::New();
    for (const TrajectoryOverlay& t : ts) {
        const double dim = t.selected ? 1.0 : 0.55;
        for (const auto& [p, c] : {std::pair{t.entry, kEntryColour}, std::pair{t.target, kTargetColour}})
            if (p) {
                const vtkIdType id = pts->InsertNextPoint(p->x, p->y, p->z);
                verts->InsertNextCell(1, &id);
                pcol->InsertNextTuple3(255 * c[0] * dim, 255 * c[1] * dim, 255 * c[2] * dim);
            }
        if (!t.entry || !t.target || glm::length(*t.target - *t.entry) <= 0.0) continue;
        lines.polyline({*t.entry, *t.target}, false, kTrajColour, dim);
        for (const auto& [a, b] : nearSegments(t)) lines.polyline({a, b}, false, kRiskColour, 1.0);
        const glm::dvec3 dir = glm::normalize(*t.target - *t.entry);
        // The disc sits on the skull at the entry, lifted 1 mm outwards so it is not buried.
        const std::vector<glm::dvec3> ring = circle(*t.entry - dir, dir, t.craniotomyRadiusMm);
        lines.polyline(ring, true, kCraniotomyColour, dim);
        std::vector<vtkIdType> ids;
        for (const glm::dvec3& q : ring) ids.push_back(discPts->InsertNextPoint(q.x, q.y, q.z));
        discPolys->InsertNextCell(vtkIdType(ids.size()), ids.data());
    }
    m_impl->trajLines = lineActor(lines.build(), 3.0);
    auto pp = vtkSmartPointer<vtkPolyData>::New();
    pp->SetPoints(pts);
    pp->SetVerts(verts);
    pp->GetCellData()->SetScalars(pcol);
    m_impl->trajPoints = lineActor(pp, 1.0);
    m_impl->trajPoints->GetProperty()->SetPointSize(12);
    m_impl->trajPoints->GetProperty()->SetRenderPointsAsSpheres(true);
    auto dp = vtkSmartPointer<vtkPolyData>::New();
    dp->SetPoints(discPts);
    dp->SetPolys(discPolys);
    auto dm = vtkSmartPointer<vtkPolyDataMapper>::New();
    dm->SetInputData(dp);
    m_impl->trajDiscs = vtkSmartPointer<vtkActor>::New();
    m_impl->trajDiscs->SetMapper(dm);
    m_impl->trajDiscs->GetProperty()->SetColor(kCraniotomyColour[0], kCraniotomyColour[1], kCraniotomyColour[2]);
    m_impl->trajDiscs->GetProperty()->SetOpacity(0.45);
    m_impl->trajDiscs->PickableOff();
    for (vtkActor* a : {m_impl->trajLines.Get(), m_impl->trajPoints.Get(), m_impl->trajDiscs.Get()}) m_renderer->AddActor(a);
}

void VolumeScene::setSlicePlanes(const std::vector<std::pair<SlicePlane, std::array<double, 3>>>& planes) {
    if (m_impl->planes) m_renderer->RemoveActor(m_impl->planes);
    m_impl->planes = nullptr;
    if (planes.empty() || m_impl->geometry.voxelCount() == 0) return;
    const auto [lo, hi] = m_impl->geometry.patientBounds();
    LineBuilder lb;
    for (const auto& [pl, colour] : planes) {
        // The plane ∩ the volume's box: intersect the 12 box edges, order the points around the centre.
        std::vector<glm::dvec3> pts;
        const glm::dvec3 n = pl.normal();
        for (int e = 0; e < 12; ++e) {
            const int axis = e / 4, a = (e & 1), b = (e >> 1) & 1;
            glm::dvec3 p0, p1;
            const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
            p0[axis] = lo[axis];
            p1[axis] = hi[axis];
            p0[o1] = p1[o1] = a ? hi[o1] : lo[o1];
            p0[o2] = p1[o2] = b ? hi[o2] : lo[o2];
            const double d0 = glm::dot(p0 - pl.centre, n), d1 = glm::dot(p1 - pl.centre, n);
            if ((d0 > 0) != (d1 > 0) && d0 != d1) pts.push_back(p0 + (p1 - p0) * (d0 / (d0 - d1)));
        }
        if (pts.size() < 3) continue;
        glm::dvec3 c(0.0);
        for (const glm::dvec3& p : pts) c += p;
        c /= double(pts.size());
        std::sort(pts.begin(), pts.end(), [&](const glm::dvec3& x, const glm::dvec3& y) {
            return std::atan2(glm::dot(x - c, pl.v), glm::dot(x - c, pl.u)) < std::atan2(glm::dot(y - c, pl.v), glm::dot(y - c, pl.u));
        });
        lb.polyline(pts, true, colour);
    }
    m_impl->planes = lineActor(lb.build(), 2.0);
    m_renderer->AddActor(m_impl->planes);
}

void VolumeScene::removeCut() { m_impl->mapper->RemoveAllClippingPlanes(); }

void VolumeScene::cutAwayBelowX(double cutX) {
    auto plane = vtkSmartPointer<vtkPlane>::New();
    plane->SetOrigin(cutX, 0, 0);
    plane->SetNormal(1, 0, 0);
    m_impl->mapper->RemoveAllClippingPlanes();
    m_impl->mapper->AddClippingPlane(plane);
}

// ---- SliceScene ---------------------------------------------------------------------------------

struct SliceScene::Impl {
    vtkRenderer* renderer = nullptr;
    SliceOrientation orientation{};
    const Image* image = nullptr;
    glm::dvec3 cursor{0.0};
    double level = 400, width = 1800;
    Slice slice;
    vtkSmartPointer<vtkImageData> data = vtkSmartPointer<vtkImageData>::New();
    vtkSmartPointer<vtkImageActor> actor = vtkSmartPointer<vtkImageActor>::New();
    std::array<vtkSmartPointer<vtkTextActor>, 4> letters; // left, right, top, bottom
    vtkSmartPointer<vtkTextActor> position = vtkSmartPointer<vtkTextActor>::New();
    vtkSmartPointer<vtkTextActor> scaleText = vtkSmartPointer<vtkTextActor>::New();
    vtkSmartPointer<vtkPolyData> scaleBar = vtkSmartPointer<vtkPolyData>::New();
    vtkSmartPointer<vtkActor2D> scaleActor = vtkSmartPointer<vtkActor2D>::New();
    const Image* outlineMask = nullptr;
    std::array<double, 3> outlineColour{1, 0.3, 0.6};
    vtkSmartPointer<vtkImageData> outlineData = vtkSmartPointer<vtkImageData>::New();
    vtkSmartPointer<vtkImageActor> outlineActor;
    std::vector<TrajectoryOverlay> trajectories;
    std::optional<SlicePlane> customPlane;
    vtkSmartPointer<vtkActor> overlay;
    int viewW = 0, viewH = 0;
    double pixelSize = 1.0;
    double zoom = 1.0;
    glm::dvec2 pan{0.0};
    /// The slice plane (through the cursor), with its centre moved by the pan: reslicing and
    /// picking both use it, so the view's centre is centre + pan.
    SlicePlane current() const {
        SlicePlane p = customPlane ? *customPlane : standardPlane(orientation, cursor);
        p.centre += pan.x * p.u + pan.y * p.v;
        return p;
    }

    void text(vtkTextActor* t, double x, double y, int hjust, int vjust, int size) {
        t->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
        t->SetPosition(x, y);
        vtkTextProperty* p = t->GetTextProperty();
        p->SetFontSize(size);
        p->SetJustification(hjust);
        p->SetVerticalJustification(vjust);
        p->BoldOn();
        p->ShadowOn();
        const auto c = paneColour(orientation);
        p->SetColor(c[0], c[1], c[2]);
        renderer->AddActor2D(t);
    }
};

SliceScene::SliceScene(vtkRenderer* renderer, SliceOrientation orientation) : m_impl(std::make_unique<Impl>()) {
    Impl& d = *m_impl;
    d.renderer = renderer;
    d.orientation = orientation;
    renderer->SetBackground(0, 0, 0);
    renderer->GradientBackgroundOff();
    d.actor->GetProperty()->SetInterpolationTypeToLinear();
    d.actor->GetMapper()->SetInputData(d.data);
    renderer->AddViewProp(d.actor);
    for (int i = 0; i < 4; ++i) d.letters[std::size_t(i)] = vtkSmartPointer<vtkTextActor>::New();
    d.text(d.letters[0], 0.01, 0.5, VTK_TEXT_LEFT, VTK_TEXT_CENTERED, 16);
    d.text(d.letters[1], 0.99, 0.5, VTK_TEXT_RIGHT, VTK_TEXT_CENTERED, 16);
    d.text(d.letters[2], 0.5, 0.99, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 16);
    d.text(d.letters[3], 0.5, 0.01, VTK_TEXT_CENTERED, VTK_TEXT_BOTTOM, 16);
    d.text(d.position, 0.01, 0.99, VTK_TEXT_LEFT, VTK_TEXT_TOP, 13);
    d.text(d.scaleText, 0.97, 0.06, VTK_TEXT_RIGHT, VTK_TEXT_BOTTOM, 12);
    auto m = vtkSmartPointer<vtkPolyDataMapper2D>::New();
    m->SetInputData(d.scaleBar);
    d.scaleActor->SetMapper(m);
    const auto c = paneColour(orientation);
    d.scaleActor->GetProperty()->SetColor(c[0], c[1], c[2]);
    d.scaleActor->GetProperty()->SetLineWidth(2);
    renderer->AddActor2D(d.scaleActor);
    const SlicePlane p = standardPlane(orientation, {0, 0, 0});
    d.letters[0]->SetInput(std::string(1, orientationLetter(-p.u)).c_str());
    d.letters[1]->SetInput(std::string(1, orientationLetter(p.u)).c_str());
    d.letters[2]->SetInput(std::string(1, orientationLetter(p.v)).c_str());
    d.letters[3]->SetInput(std::string(1, orientationLetter(-p.v)).c_str());
}

SliceScene::~SliceScene() = default;

void SliceScene::setOutline(const Image* mask, const std::array<double, 3>& colour) {
    m_impl->outlineMask = mask;
    m_impl->outlineColour = colour;
}

void SliceScene::setTrajectories(const std::vector<TrajectoryOverlay>& t) { m_impl->trajectories = t; }
void SliceScene::setZoom(double zoom) { m_impl->zoom = std::clamp(zoom, 0.25, 40.0); }
double SliceScene::zoom() const { return m_impl->zoom; }
void SliceScene::panBy(double rightMm, double upMm) { m_impl->pan += glm::dvec2(rightMm, upMm); }
void SliceScene::resetView() {
    m_impl->zoom = 1.0;
    m_impl->pan = glm::dvec2(0.0);
}
void SliceScene::setPlane(const std::optional<SlicePlane>& plane) { m_impl->customPlane = plane; }
SlicePlane SliceScene::plane() const { return m_impl->current(); }

glm::dvec3 SliceScene::displayToPatient(double x, double y) const {
    const Impl& d = *m_impl;
    const SlicePlane p = d.current();
    return p.toPatient((x - 0.5 * d.viewW) * d.pixelSize, (y - 0.5 * d.viewH) * d.pixelSize);
}

glm::dvec3 SliceScene::patientToDisplay(const glm::dvec3& q) const {
    const Impl& d = *m_impl;
    const SlicePlane p = d.current();
    const glm::dvec3 r = q - p.centre;
    return {glm::dot(r, p.u) / d.pixelSize + 0.5 * d.viewW, glm::dot(r, p.v) / d.pixelSize + 0.5 * d.viewH, glm::dot(r, p.normal())};
}

void SliceScene::setImage(const Image* image) {
    m_impl->image = image;
    if (image) m_impl->cursor = image->geometry().centre();
}
void SliceScene::setCursor(const glm::dvec3& p) { m_impl->cursor = p; }
glm::dvec3 SliceScene::cursor() const { return m_impl->cursor; }
void SliceScene::setWindow(double level, double width) {
    m_impl->level = level;
    m_impl->width = std::max(width, 1.0);
    m_impl->actor->GetProperty()->SetColorLevel(m_impl->level);
    m_impl->actor->GetProperty()->SetColorWindow(m_impl->width);
}
SliceOrientation SliceScene::orientation() const { return m_impl->orientation; }
const Slice& SliceScene::slice() const { return m_impl->slice; }

std::string SliceScene::positionLabel() const {
    if (m_impl->customPlane) return "Along trajectory";
    const SlicePlane p = standardPlane(m_impl->orientation, m_impl->cursor);
    const glm::dvec3 n = p.normal();
    // The patient coordinate along the normal, named by the letter of its positive direction
    // (LPS: L, P, S positive), as scanners label slice positions.
    const double along = glm::dot(m_impl->cursor, glm::abs(n));
    const char letter = orientationLetter(glm::abs(n) * (along >= 0 ? 1.0 : -1.0));
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s  %c %.1f mm", toString(m_impl->orientation), letter, std::abs(along));
    return buf;
}

void SliceScene::update(int width, int height) {
    Impl& d = *m_impl;
    if (!d.image || width <= 0 || height <= 0) {
        d.actor->SetVisibility(false);
        return;
    }
    const SlicePlane plane = d.current();
    // The zoom-1 pixel size comes from the plane without the pan, so panning never rescales.
    const SlicePlane unpanned = d.customPlane ? *d.customPlane : standardPlane(d.orientation, d.cursor);
    const double ps = fitPixelSize(*d.image, unpanned, width, height) / d.zoom;
    d.viewW = width;
    d.viewH = height;
    d.pixelSize = ps;
    d.letters[0]->SetInput(std::string(1, orientationLetter(-plane.u)).c_str());
    d.letters[1]->SetInput(std::string(1, orientationLetter(plane.u)).c_str());
    d.letters[2]->SetInput(std::string(1, orientationLetter(plane.v)).c_str());
    d.letters[3]->SetInput(std::string(1, orientationLetter(-plane.v)).c_str());
    const double lowest = d.image->valueRange().first;
    d.slice = reslice(*d.image, plane, width, height, ps, lowest);
    d.data->SetDimensions(width, height, 1);
    d.data->SetSpacing(ps, ps, 1);
    d.data->SetOrigin(-0.5 * (width - 1) * ps, -0.5 * (height - 1) * ps, 0);
    d.data->AllocateScalars(VTK_FLOAT, 1);
    std::memcpy(d.data->GetScalarPointer(), d.slice.values.data(), d.slice.values.size() * sizeof(float));
    d.data->Modified();
    d.actor->SetVisibility(true);
    setWindow(d.level, d.width);

    vtkCamera* cam = d.renderer->GetActiveCamera();
    cam->ParallelProjectionOn();
    cam->SetFocalPoint(0, 0, 0);
    cam->SetPosition(0, 0, 1000);
    cam->SetViewUp(0, 1, 0);
    cam->SetParallelScale(0.5 * height * ps);
    d.renderer->ResetCameraClippingRange();

    // Scale bar: the largest of 10/20/50/100 mm that fits in a quarter of the width.
    double mm = 10;
    for (double c : {20.0, 50.0, 100.0})
        if (c / ps <= 0.25 * width) mm = c;
    const double px = mm / ps, x1 = 0.97 * width, x0 = x1 - px, y = 0.05 * height;
    auto pts = vtkSmartPointer<vtkPoints>::New();
    pts->InsertNextPoint(x0, y, 0);
    pts->InsertNextPoint(x1, y, 0);
    pts->InsertNextPoint(x0, y + 5, 0);
    pts->InsertNextPoint(x1, y + 5, 0);
    auto lines = vtkSmartPointer<vtkCellArray>::New();
    const vtkIdType seg[3][2] = {{0, 1}, {0, 2}, {1, 3}};
    for (const auto& s : seg) lines->InsertNextCell(2, s);
    d.scaleBar->SetPoints(pts);
    d.scaleBar->SetLines(lines);
    d.scaleBar->Modified();
    d.scaleText->SetInput((std::to_string(int(mm)) + " mm").c_str());
    d.position->SetInput(positionLabel().c_str());

    // Trajectories in scene coordinates (a, b) = plane coordinates in mm, drawn above the image.
    if (d.overlay) d.renderer->RemoveActor(d.overlay);
    d.overlay = nullptr;
    if (!d.trajectories.empty()) {
        const glm::dvec3 n = plane.normal();
        auto toScene = [&](const glm::dvec3& p) {
            const glm::dvec3 r = p - plane.centre;
            return glm::dvec3(glm::dot(r, plane.u), glm::dot(r, plane.v), 1.0);
        };
        auto dist = [&](const glm::dvec3& p) { return glm::dot(p - plane.centre, n); };
        LineBuilder lb;
        const double mark = std::max(2.5, 6.0 * ps); // marker radius, mm
        for (const TrajectoryOverlay& t : d.trajectories) {
            const double dim = t.selected ? 1.0 : 0.6;
            if (t.entry && t.target) {
                // Split at the plane: in front (toward the viewer, +normal) bright, behind dim.
                const double da = dist(*t.entry), db = dist(*t.target);
                std::vector<std::pair<glm::dvec3, glm::dvec3>> parts;
                if ((da > 0) != (db > 0) && da != db) {
                    const glm::dvec3 x = *t.entry + (*t.target - *t.entry) * (da / (da - db));
                    parts = {{*t.entry, x}, {x, *t.target}};
                } else {
                    parts = {{*t.entry, *t.target}};
                }
                for (const auto& [a, b] : parts) {
                    const bool front = dist(0.5 * (a + b)) >= 0.0;
                    lb.polyline({toScene(a), toScene(b)}, false, kTrajColour, dim * (front ? 1.0 : 0.45));
                }
                for (const auto& [a, b] : nearSegments(t)) lb.polyline({toScene(a), toScene(b)}, false, kRiskColour, 1.0);
                if (glm::length(*t.target - *t.entry) > 0.0) {
                    std::vector<glm::dvec3> ring;
                    for (const glm::dvec3& q : circle(*t.entry, *t.target - *t.entry, t.craniotomyRadiusMm)) ring.push_back(toScene(q));
                    lb.polyline(ring, true, kCraniotomyColour, dim * 0.8);
                }
            }
            for (const auto& [p, c] : {std::pair{t.entry, kEntryColour}, std::pair{t.target, kTargetColour}}) {
                if (!p) continue;
                const glm::dvec3 q = toScene(*p);
                const bool near = std::abs(dist(*p)) <= 2.0;
                std::vector<glm::dvec3> ring;
                for (int i = 0; i < 24; ++i)
                    ring.push_back(q + mark * glm::dvec3(std::cos(2 * M_PI * i / 24), std::sin(2 * M_PI * i / 24), 0.0));
                lb.polyline(ring, true, c, dim * (near ? 1.0 : 0.5));
                if (near) { // a cross marks a point on this slice
                    lb.polyline({q - glm::dvec3(mark, 0, 0), q + glm::dvec3(mark, 0, 0)}, false, c, dim);
                    lb.polyline({q - glm::dvec3(0, mark, 0), q + glm::dvec3(0, mark, 0)}, false, c, dim);
                }
            }
        }
        d.overlay = lineActor(lb.build(), 2.0);
        d.renderer->AddActor(d.overlay);
    }

    // Outline of a mask: its pixels with a background 4-neighbour, as an RGBA layer on top.
    if (d.outlineMask) {
        const Slice m = reslice(*d.outlineMask, plane, width, height, ps, 0.0);
        d.outlineData->SetDimensions(width, height, 1);
        d.outlineData->SetSpacing(ps, ps, 1);
        d.outlineData->SetOrigin(-0.5 * (width - 1) * ps, -0.5 * (height - 1) * ps, 0.5);
        d.outlineData->AllocateScalars(VTK_UNSIGNED_CHAR, 4);
        auto* px = static_cast<unsigned char*>(d.outlineData->GetScalarPointer());
        auto in = [&](int x, int y) { return x >= 0 && y >= 0 && x < width && y < height && m.at(x, y) >= 0.5f; };
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
                const bool edge = in(x, y) && (!in(x - 1, y) || !in(x + 1, y) || !in(x, y - 1) || !in(x, y + 1));
                unsigned char* p = px + (std::size_t(y) * width + x) * 4;
                p[0] = (unsigned char)(255 * d.outlineColour[0]);
                p[1] = (unsigned char)(255 * d.outlineColour[1]);
                p[2] = (unsigned char)(255 * d.outlineColour[2]);
                p[3] = edge ? 255 : 0;
            }
        d.outlineData->Modified();
        if (!d.outlineActor) {
            d.outlineActor = vtkSmartPointer<vtkImageActor>::New();
            d.outlineActor->GetMapper()->SetInputData(d.outlineData);
            d.outlineActor->GetProperty()->SetInterpolationTypeToNearest();
            d.renderer->AddViewProp(d.outlineActor);
        }
    }
}

std::optional<ViewRay> viewRay(vtkRenderer* r, double x, double y) {
    double a[4], b[4];
    r->SetDisplayPoint(x, y, 0.0);
    r->DisplayToWorld();
    r->GetWorldPoint(a);
    r->SetDisplayPoint(x, y, 1.0);
    r->DisplayToWorld();
    r->GetWorldPoint(b);
    if (a[3] == 0.0 || b[3] == 0.0) return std::nullopt;
    const glm::dvec3 p0(a[0] / a[3], a[1] / a[3], a[2] / a[3]), p1(b[0] / b[3], b[1] / b[3], b[2] / b[3]);
    const double len = glm::length(p1 - p0);
    if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
    return ViewRay{p0, (p1 - p0) / len, len};
}

} // namespace trephine::viewer
