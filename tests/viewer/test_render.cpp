// SPDX-License-Identifier: GPL-2.0-or-later
// Headless renders (VTK off-screen under Xvfb/llvmpipe). Pixels are judged against what must be
// there: the skull in the default case, and an analytic sphere placed in an oblique volume.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "planning/case/patient_case.h"
#include "tests/support/test_data.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/scenes.h"

using namespace trephine;
using namespace trephine::viewer;

namespace {

double luminance(const std::uint8_t* p) { return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]; }
bool grey(const std::uint8_t* p) { return std::abs(int(p[0]) - int(p[1])) < 12 && std::abs(int(p[1]) - int(p[2])) < 12; }

double fraction(const RgbImage& im, int x0, int y0, int x1, int y1, double minLum) {
    int n = 0, all = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x, ++all) n += luminance(im.px(x, y)) > minLum ? 1 : 0;
    return all ? double(n) / all : 0.0;
}

const PatientCase& defaultCase() {
    static PatientCase c = PatientCase::open(test::defaultCaseDir());
    return c;
}

std::string outPath(const std::string& name) {
    static const std::string dir = test::scratchDir("render-out");
    return dir + "/" + name;
}

} // namespace

TEST(Render, ThreeDViewShowsTheSkull) {
    RenderOptions o;
    o.width = o.height = 200;
    const RgbImage im = renderView(defaultCase().ct(), ViewKind::ThreeD, o);
    ASSERT_EQ(im.width, 200);
    // The skull (bright, ivory) covers a good part of the view; the background is dark.
    const double fg = fraction(im, 0, 0, 200, 200, 90);
    EXPECT_GT(fg, 0.20) << "foreground fraction";
    EXPECT_LT(fg, 0.90);
    // Bone in the centre third (the face and forehead), background in the corners.
    EXPECT_GT(fraction(im, 67, 67, 133, 133, 90), 0.4);
    EXPECT_LT(fraction(im, 0, 0, 15, 15, 90), 0.05);
    writePng(im, outPath("3d.png"));
    const RgbImage back = readPng(outPath("3d.png"));
    EXPECT_EQ(back.rgb, im.rgb);
}

TEST(Render, AxialSliceShowsTheSkullRingAroundTheBrain) {
    RenderOptions o;
    o.width = o.height = 200;
    const Image& ct = defaultCase().ct();
    o.cursor = ct.geometry().indexToPatient({127.5, 127.5, 70});
    const RgbImage im = renderView(ct, ViewKind::Axial, o);
    // Along the horizontal line through the centre: dark air, bright bone, grey brain, bright
    // bone, dark air.
    const int y = 100;
    std::string runs;
    char last = 0;
    for (int x = 0; x < 200; ++x) {
        const double l = luminance(im.px(x, y));
        const char c = l > 170 ? 'B' : l > 40 ? 'g' : '.';
        if (c != last) runs += c;
        last = c;
    }
    EXPECT_NE(runs.find("BgB"), std::string::npos) << runs;
    EXPECT_EQ(runs.front(), '.') << runs;
    EXPECT_EQ(runs.back(), '.') << runs;
    const double lc = luminance(im.px(100, 100));
    EXPECT_GT(lc, 40);
    EXPECT_LT(lc, 140) << "brain at the centre, not bone";
    writePng(im, outPath("axial.png"));
}

TEST(Render, SagittalAndCoronalHaveTrueAspect) {
    // The CT's slab is 108 slices 1.5 mm apart (160.5 mm). Tissue spans nearly all of it at the
    // centre column, so with true aspect the tissue's vertical extent is ~150–161 mm; drawn one
    // row per slice at the in-plane pixel size it would be ~100 mm.
    RenderOptions o;
    o.width = o.height = 200;
    const Image& ct = defaultCase().ct();
    for (ViewKind v : {ViewKind::Sagittal, ViewKind::Coronal}) {
        const RgbImage im = renderView(ct, v, o);
        int y0 = 200, y1 = -1;
        for (int y = 24; y < 176; ++y) // rows clear of the orientation letters
            for (int x = 95; x < 105; ++x)
                if (grey(im.px(x, y)) && luminance(im.px(x, y)) > 40) y0 = std::min(y0, y), y1 = std::max(y1, y);
        ASSERT_GT(y1, y0) << toString(v);
        const SlicePlane plane = standardPlane(v == ViewKind::Sagittal ? SliceOrientation::Sagittal : SliceOrientation::Coronal,
                                               ct.geometry().centre());
        const double mm = (y1 - y0 + 1) * fitPixelSize(ct, plane, o.width, o.height);
        EXPECT_GT(mm, 135.0) << toString(v);
        EXPECT_LT(mm, 163.0) << toString(v);
        writePng(im, outPath(std::string(toString(v)) + ".png"));
    }
}

TEST(Render, SphereInAnObliqueVolumeAppearsWhereThePatientFrameSaysItIs) {
    // Analytic oracle: a bright ball at a known patient point, stored in an oblique, flipped
    // volume. The axial slice through it must show it at the pixel the radiological convention
    // gives (patient left on screen right, anterior up), whatever the array order.
    ImageGeometry g;
    g.dims = {64, 64, 48};
    g.spacing = {1.0, 1.0, 1.5};
    const double c = std::cos(0.5), s = std::sin(0.5);
    g.direction = directionFromColumns({c, 0, s}, {0, -1, 0}, {-s, 0, c});
    g.origin = {0, 0, 0};
    g.origin = -g.centre();
    Image im(g, PixelType::Int16, Modality::CT);
    const glm::dvec3 ball(18.0, -12.0, 4.0); // LPS: 18 mm left, 12 mm anterior
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i)
                im.pixels<std::int16_t>()[g.linearIndex(i, j, k)] =
                    glm::length(g.indexToPatient({i, j, k}) - ball) < 6.0 ? 1500 : -1000;
    RenderOptions o;
    o.width = o.height = 160;
    o.cursor = glm::dvec3(0.0, 0.0, ball.z);
    const RgbImage out = renderView(im, ViewKind::Axial, o);
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x)
            if (grey(out.px(x, y)) && luminance(out.px(x, y)) > 150) sx += x, sy += y, n += 1;
    ASSERT_GT(n, 20);
    const SlicePlane plane = standardPlane(SliceOrientation::Axial, *o.cursor);
    const double ps = fitPixelSize(im, plane, o.width, o.height);
    const double ex = 0.5 * (o.width - 1) + glm::dot(ball - plane.centre, plane.u) / ps;
    const double ey = 0.5 * (o.height - 1) - glm::dot(ball - plane.centre, plane.v) / ps; // PNG rows go down
    EXPECT_NEAR(sx / n, ex, 1.5);
    EXPECT_NEAR(sy / n, ey, 1.5);
    EXPECT_GT(ex, 0.5 * o.width) << "patient left is on screen right";
    EXPECT_LT(ey, 0.5 * o.height) << "anterior is up";
}

TEST(Render, BadRequestsGiveClearErrors) {
    RenderOptions o;
    o.width = 4;
    EXPECT_THROW(renderView(defaultCase().ct(), ViewKind::Axial, o), Error);
    EXPECT_THROW(viewKindFromString("oblique"), Error);
    o.width = 64;
    o.height = 64;
    o.preset = "CT-Nonexistent";
    EXPECT_THROW(renderView(defaultCase().ct(), ViewKind::ThreeD, o), Error);
    EXPECT_THROW(readPng("/nonexistent.png"), Error);
}

TEST(Presets, EmbeddedPresetsParseAndBadOnesAreRejected) {
    const auto names = builtinPresetNames();
    EXPECT_NE(std::find(names.begin(), names.end(), "CT-Bone"), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), "CT-Skin"), names.end());
    for (const char* n : {"CT-Soft-Tissue", "MR-Default"})
        EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
    const VolumePreset bone = builtinPreset("CT-Bone");
    EXPECT_GE(bone.scalarOpacity.size(), 3u);
    ASSERT_EQ(bone.isosurfaces.size(), 1u);
    EXPECT_DOUBLE_EQ(bone.isosurfaces[0].value, 400.0);
    const VolumePreset skin = builtinPreset("CT-Skin");
    ASSERT_EQ(skin.isosurfaces.size(), 2u);
    EXPECT_LT(skin.isosurfaces[0].value, skin.isosurfaces[1].value);
    EXPECT_LT(skin.isosurfaces[0].opacity, 1.0); // the skin is translucent over the bone
    EXPECT_THROW(parseVolumePreset(R"({"scalar_opacity": [[0, 1]], "color": [[0,1,1,1]],
        "isosurfaces": [{"value": 400}, {"value": 100}]})", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset(R"({"scalar_opacity": [[0, 1]], "color": [[0,1,1,1]],
        "isosurfaces": [{"value": 400, "color": [1, 2, 0]}]})", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset(R"({"scalar_opacity": [[0, 1]], "color": [[0,1,1,1]],
        "isosurfaces": [{"colour": 4}]})", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset("{", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset(R"({"color": [[0,1,1,1]]})", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset(R"({"scalar_opacity": [[10, 0.5], [0, 0.2]], "color": [[0,1,1,1]]})", "x.json"), Error);
    EXPECT_THROW(parseVolumePreset(R"({"scalar_opacity": [[0, 1.5]], "color": [[0,1,1,1]]})", "x.json"), Error);
}

// ---- The tetrahedral ray caster composited into a VTK scene -------------------------------------

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "planning/brain/surface.h"
#include "viewer/core/brain_layer.h"
#include "viewer/tetray/study.h"

TEST(Render, BrainLayerCompositesBehindOpaquePolygonsAndOverTheBackground) {
    // A 48³ phantom (scaled into the T1 transfer function's range) meshed as a box, an opaque
    // green plane in front of its left half, and VTK's camera driving the ray caster.
    constexpr int n = 48, size = 128;
    const tetray::study::Phantom ph = tetray::study::makePhantom(n);
    std::vector<float> v(ph.voxels.size());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = 40.0f + 160.0f * ph.voxels[i];
    ImageGeometry g;
    g.dims = glm::ivec3(n);
    g.origin = glm::dvec3(-0.5 * (n - 1));
    const Image mri(g, std::move(v), Modality::MR);
    const TetMesh mesh = tetray::study::makeCubeMesh(4, n, glm::vec3(0.0f), glm::vec3(float(n - 1)));

    auto window = newOffscreenWindow(size, size);
    auto ren = vtkSmartPointer<vtkRenderer>::New();
    ren->SetBackground(0, 0, 0);
    window->AddRenderer(ren);
    auto pts = vtkSmartPointer<vtkPoints>::New(); // a quad x ∈ [-80, 0], z ∈ [-80, 80] at y = -40
    pts->InsertNextPoint(-80, -40, -80);
    pts->InsertNextPoint(0, -40, -80);
    pts->InsertNextPoint(0, -40, 80);
    pts->InsertNextPoint(-80, -40, 80);
    auto quad = vtkSmartPointer<vtkCellArray>::New();
    const vtkIdType ids[4] = {0, 1, 2, 3};
    quad->InsertNextCell(4, ids);
    auto poly = vtkSmartPointer<vtkPolyData>::New();
    poly->SetPoints(pts);
    poly->SetPolys(quad);
    auto pm = vtkSmartPointer<vtkPolyDataMapper>::New();
    pm->SetInputData(poly);
    auto actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(pm);
    actor->GetProperty()->SetColor(0, 1, 0);
    actor->GetProperty()->SetLighting(false);
    ren->AddActor(actor);
    vtkCamera* cam = ren->GetActiveCamera();
    cam->SetPosition(0, -150, 0);
    cam->SetFocalPoint(0, 0, 0);
    cam->SetViewUp(0, 0, 1);
    cam->SetViewAngle(30);
    ren->ResetCameraClippingRange(-60, 60, -60, 60, -60, 60);

    BrainLayer brain;
    brain.params().jitter = 0.0f;
    brain.setBrain(mesh, mri);
    window->Render();
    const RgbImage before = capture(window);
    brain.composite(ren);
    const RgbImage im = capture(window);
    ASSERT_EQ(im.width, size);
    // The blend touches only the rectangle the brain covers, and there is "brain over what VTK
    // drew" (premultiplied over, in the window's 8 bits) to within rounding.
    const BrainLayer::PixelRect r = brain.lastBlendedRect();
    ASSERT_FALSE(r.empty());
    EXPECT_GT(r.x0, 0) << "the rectangle is the brain's, not the whole frame";
    int worst = 0;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const glm::vec4 b = brain.lastFrame().rgba[std::size_t(y) * size + std::size_t(x)];
            for (int c = 0; c < 3; ++c) {
                const float under = before.px(x, y)[c] / 255.0f;
                const int want = b.w > 0.0f ? int(std::lround(255.0f * std::clamp(b[c] + (1.0f - b.w) * under, 0.0f, 1.0f)))
                                            : before.px(x, y)[c];
                worst = std::max(worst, std::abs(int(im.px(x, y)[c]) - want));
            }
            if (b.w > 0.0f) {
                EXPECT_TRUE(x >= r.x0 && x <= r.x1 && y >= r.y0 && y <= r.y1) << x << "," << y << " outside the blended rectangle";
            }
        }
    EXPECT_LE(worst, 1) << "the composite is not the brain over the window's picture";
    // Left of centre: the plane is in front, the brain's rays are skipped and the plane stays.
    const std::uint8_t* left = im.px(size / 2 - 20, size / 2);
    EXPECT_LT(left[0], 20);
    EXPECT_GT(left[1], 230);
    EXPECT_GT(brain.lastFrame().pixelsSkipped, size * size / 8);
    // Right of centre: the phantom, drawn over black.
    const std::uint8_t* right = im.px(size / 2 + 10, size / 2);
    EXPECT_GT(luminance(right), 60.0);
    EXPECT_GT(right[0], right[1]) << "the T1 transfer function is rose";
    // Outside the phantom's silhouette: black background.
    EXPECT_LT(luminance(im.px(size - 3, 3)), 5.0);
    writePng(im, outPath("brain_layer.png"));
}

TEST(Render, DefaultBrainDrawnByTheTetrahedralRayCasterInsideTheCutSkull) {
    const auto f = std::filesystem::path(test::defaultCaseDir());
    ASSERT_TRUE(std::filesystem::exists(f / "brain.vtu"));
    const TetMesh mesh = brain::readVtu((f / "brain.vtu").string());
    RenderOptions o;
    o.width = o.height = 160;
    o.mesh = &mesh;
    const Image mri = defaultCase().mri();
    o.brainMri = &mri;
    std::string report;
    o.report = &report;
    const RgbImage with = renderView(defaultCase().ct(), ViewKind::ThreeD, o);
    o.skull = false;
    const RgbImage alone = renderView(defaultCase().ct(), ViewKind::ThreeD, o);
    EXPECT_NE(report.find("rays traced"), std::string::npos);
    // The brain alone: rose pixels in the middle of the view.
    int rose = 0;
    for (int y = 40; y < 120; ++y)
        for (int x = 40; x < 120; ++x) {
            const std::uint8_t* p = alone.px(x, y);
            rose += p[0] > p[2] + 25 && luminance(p) > 60;
        }
    EXPECT_GT(rose, 80 * 80 / 3);
    // With the skull, its rim and the face hide part of the brain: the images differ there.
    int differ = 0;
    for (std::size_t i = 0; i < with.rgb.size(); i += 3) differ += std::abs(int(with.rgb[i]) - int(alone.rgb[i])) > 40;
    EXPECT_GT(differ, 500);
    writePng(with, outPath("brain_in_skull.png"));
}

// ---- Transforms voxel ↔ patient ↔ slice ↔ screen (oblique directions, anisotropic spacing) ----

#include <random>

#include <glm/gtc/matrix_transform.hpp>

TEST(SliceTransforms, VoxelPatientSliceScreenRoundTripsOnObliqueAnisotropicImages) {
    std::mt19937 rng(20261214);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 6; ++trial) {
        ImageGeometry g;
        g.dims = glm::ivec3(40, 36, 22);
        g.spacing = glm::dvec3(0.7 + 0.3 * u(rng), 0.9 + 0.2 * u(rng), 2.5 + 0.5 * u(rng));
        g.origin = glm::dvec3(10 * u(rng), 10 * u(rng), 10 * u(rng));
        const glm::dvec3 axis = glm::normalize(glm::dvec3(u(rng), u(rng), u(rng)));
        g.direction = glm::dmat3(glm::rotate(glm::dmat4(1.0), 0.6 * u(rng), axis));
        // A smooth, non-symmetric field so that positions matter.
        std::vector<float> v(std::size_t(g.voxelCount()));
        for (int k = 0; k < g.dims.z; ++k)
            for (int j = 0; j < g.dims.y; ++j)
                for (int i = 0; i < g.dims.x; ++i) {
                    const glm::dvec3 p = g.indexToPatient(glm::dvec3(i, j, k));
                    v[g.linearIndex(i, j, k)] = float(p.x + 2.0 * p.y - 0.5 * p.z);
                }
        const Image img(g, std::move(v), Modality::CT);
        // voxel → patient → voxel
        for (int n = 0; n < 200; ++n) {
            const glm::dvec3 ijk(20 + 20 * u(rng), 18 + 18 * u(rng), 11 + 11 * u(rng));
            ASSERT_LT(glm::length(g.patientToIndex(g.indexToPatient(ijk)) - ijk), 1e-9);
        }
        auto ren = vtkSmartPointer<vtkRenderer>::New();
        for (SliceOrientation o : {SliceOrientation::Axial, SliceOrientation::Sagittal, SliceOrientation::Coronal}) {
            SliceScene sc(ren, o);
            sc.setImage(&img);
            sc.setCursor(g.centre() + glm::dvec3(3 * u(rng), 3 * u(rng), 3 * u(rng)));
            if (trial % 2) // an oblique (along-trajectory) plane
                sc.setPlane(trajectoryPlane(g.centre() + glm::dvec3(0, 0, 20), g.centre() + glm::dvec3(8 * u(rng), 8 * u(rng), -10), 12.0));
            const int w = 173, h = 131;
            sc.update(w, h);
            const SlicePlane pl = sc.plane();
            for (int n = 0; n < 300; ++n) {
                // screen → patient → screen, and the point lies on the plane
                const double x = w * 0.5 * (1 + u(rng)), y = h * 0.5 * (1 + u(rng));
                const glm::dvec3 p = sc.displayToPatient(x, y);
                const glm::dvec3 back = sc.patientToDisplay(p);
                ASSERT_LT(std::abs(back.x - x) + std::abs(back.y - y), 1e-9);
                ASSERT_LT(std::abs(back.z), 1e-9);
                ASSERT_LT(std::abs(glm::dot(p - pl.centre, pl.normal())), 1e-9);
                // patient → screen keeps the distance to the plane as z
                const glm::dvec3 off = p + 4.5 * pl.normal();
                ASSERT_NEAR(sc.patientToDisplay(off).z, 4.5, 1e-9);
            }
            // The resliced pixel under a screen position is the image at that patient point
            // (pixel centres at x + 0.5, row 0 at the bottom): picking and drawing agree.
            const Slice& s = sc.slice();
            int checked = 0;
            for (int n = 0; n < 1500; ++n) {
                const int px = int(w * 0.5 * (1 + 0.9 * u(rng))), py = int(h * 0.5 * (1 + 0.9 * u(rng)));
                const glm::dvec3 p = sc.displayToPatient(px + 0.5, py + 0.5);
                const double expect = img.samplePatient(p, std::nan(""));
                if (std::isnan(expect)) continue;
                ASSERT_NEAR(s.at(px, py), expect, 1e-3 * (1.0 + std::abs(expect))) << "pixel " << px << "," << py;
                ++checked;
            }
            EXPECT_GT(checked, 60);
        }
    }
}
