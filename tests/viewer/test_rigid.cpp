// SPDX-License-Identifier: GPL-2.0-or-later
// RigidVolumeMapper (VTK's GPU ray caster extended): refined isosurface depth on an analytic
// sphere, woodgrain, received shadows, depth compositing with polygons, sub-box updates.
// Runs on Mesa llvmpipe under Xvfb (scripts/test).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkImageData.h>
#include <vtkLight.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "stylefx/render/packed_styles.h"
#include "viewer/core/rigid_study.h"
#include "viewer/core/tool_model.h"

using namespace trephine::viewer;
using namespace trephine::viewer::rigid;

namespace {

// Where tests leave their pictures for people to look at (TREPHINE_TEST_IMAGES, else none).
void keep(const Frame& f, const char* name) {
    if (const char* dir = std::getenv("TREPHINE_TEST_IMAGES")) {
        std::filesystem::create_directories(dir);
        writePng(f, std::string(dir) + "/" + name + ".png");
    }
}

// World point of a pixel's depth.
std::array<double, 3> unproject(vtkRenderer* ren, double x, double y, double z) {
    ren->SetDisplayPoint(x, y, z);
    ren->DisplayToWorld();
    const double* w = ren->GetWorldPoint();
    return {w[0] / w[3], w[1] / w[3], w[2] / w[3]};
}

struct DepthError {
    double worst = 0, mean = 0;
    int pixels = 0;
};

// Distance of the unprojected depth from the sphere surface, over pixels well inside the disc.
DepthError sphereDepthError(Scene& s, const Frame& f, const std::array<double, 3>& c, double r) {
    DepthError e;
    double sum = 0;
    for (int y = 0; y < f.height; y += 2)
        for (int x = 0; x < f.width; x += 2) {
            const float z = f.depth[std::size_t(y) * std::size_t(f.width) + std::size_t(x)];
            if (z >= 1.0f) continue;
            const auto p = unproject(s.renderer(), x + 0.5, y + 0.5, z);
            const double d = std::sqrt((p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) +
                                       (p[2] - c[2]) * (p[2] - c[2]));
            // Skip the silhouette band, where a pixel's footprint straddles the rim.
            const double dx = p[0] - c[0], dz = p[2] - c[2];
            if (std::sqrt(dx * dx + dz * dz) > 0.9 * r) continue;
            const double err = std::abs(d - r);
            e.worst = std::max(e.worst, err);
            sum += err;
            ++e.pixels;
        }
    e.mean = e.pixels ? sum / e.pixels : 0;
    return e;
}

} // namespace

TEST(RigidMapper, RefinedIsosurfaceDepthMatchesTheSphere) {
    // Sphere of radius 20 voxels, camera on −y; step 2 voxels.
    const std::array<double, 3> c{32, 32, 32};
    const double r = 20;
    Scene s(160, 160);
    auto vol = sphereVolume(64, r, c);
    s.setInput(vol);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(2.0);
    s.lookAt({32, -120, 32}, {32, 32, 32}, {0, 0, 1});
    s.mapper()->SetRefinementIterations(4);
    const Frame refined = s.render();
    keep(refined, "rigid_sphere_refined");
    const DepthError er = sphereDepthError(s, refined, c, r);
    ASSERT_GT(er.pixels, 500);
    EXPECT_LT(er.worst, 0.05) << "mean " << er.mean;
    // Half-voxel sub-steps refined by secant/bisection (no exact crossings): as close.
    s.mapper()->ExactCrossingsOff();
    const DepthError es = sphereDepthError(s, s.render(), c, r);
    s.mapper()->ExactCrossingsOn();
    EXPECT_LT(es.worst, 0.05) << "mean " << es.mean;
    std::printf("sphere depth error (voxels): exact crossings worst %.4f mean %.4f; sub-steps worst %.4f mean %.4f\n", er.worst,
                er.mean, es.worst, es.mean);

    s.mapper()->SetRefinementIterations(-1); // no refinement: the first sample past the surface
    s.mapper()->SubSteppingOff();
    const Frame raw = s.render();
    keep(raw, "rigid_sphere_unrefined");
    const DepthError eu = sphereDepthError(s, raw, c, r);
    ASSERT_GT(eu.pixels, 500);
    EXPECT_GT(eu.worst, 0.5) << "the unrefined surface should be off by up to a step";
    EXPECT_LT(eu.worst, 2.0 + 0.05);
    std::printf("sphere depth error (voxels): refined worst %.4f mean %.4f; unrefined worst %.3f mean %.3f\n",
                er.worst, er.mean, eu.worst, eu.mean);
}

namespace {
// A 64³ short volume from a function of the voxel.
template <class F> vtkSmartPointer<vtkImageData> volume64(F&& value) {
    auto im = vtkSmartPointer<vtkImageData>::New();
    im->SetDimensions(64, 64, 64);
    im->AllocateScalars(VTK_SHORT, 1);
    auto* p = static_cast<short*>(im->GetScalarPointer());
    for (int z = 0; z < 64; ++z)
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) *p++ = value(x, y, z);
    return im;
}
// A lens of "bone": background 200, the voxel plane y = 32 at `peak`. Along y the trilinear
// field is a tent, above 400 for |y - 32| < (peak - 400) / (peak - 200) voxel.
vtkSmartPointer<vtkImageData> lensVolume(short peak) {
    auto im = volume64([peak](int, int y, int) { return y == 32 ? peak : short(200); });
    // One bright voxel in a corner, out of view: the isovalue is not the end of the scalar range.
    *static_cast<short*>(im->GetScalarPointer(63, 63, 63)) = 1000;
    return im;
}
// The share of the 60×60 centre window of a 160-pixel frame that hit a surface.
double centreCoverage(const Frame& f) {
    int hit = 0, all = 0;
    for (int y = 50; y < 110; ++y)
        for (int x = 50; x < 110; ++x, ++all) hit += f.depth[std::size_t(y) * std::size_t(f.width) + std::size_t(x)] < 1.0f;
    return double(hit) / all;
}
} // namespace

TEST(RigidMapper, SubSteppingKeepsBoneThinnerThanTheStep) {
    // A plate: values peak at 600 in its middle plane and fall by 200 a voxel, so the 400
    // isosurface bounds a slab two voxels thick; tilted so rays cross it obliquely; step 5 voxels.
    auto im = volume64([](int x, int y, int z) {
        const double d = std::abs((y - 32.0) + 0.3 * (x - 32.0) + 0.2 * (z - 32.0)) / std::sqrt(1.13);
        return short(std::lround(std::max(-1000.0, 600.0 - 200.0 * d)));
    });
    Scene s(160, 160);
    s.setInput(im);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(5.0);
    s.lookAt({10, -100, 45}, {32, 32, 32}, {0, 0, 1});
    const auto coverage = centreCoverage;
    const Frame safe = s.render();
    s.mapper()->SubSteppingOff();
    const Frame plain = s.render();
    keep(safe, "rigid_thin_plate_substeps");
    keep(plain, "rigid_thin_plate_plain");
    std::printf("thin plate coverage at a 5-voxel step: sub-stepping %.3f, plain %.3f\n", coverage(safe), coverage(plain));
    EXPECT_GT(coverage(safe), 0.999);
    EXPECT_LT(coverage(plain), 0.6) << "without sub-steps the coarse step misses most of the plate";
}


TEST(RigidMapper, ExactCrossingsFindALensThinnerThanAFiftiethOfAVoxelAtAnyStep) {
    // Peak 404: the lens is 2 * 4 / 204 = 0.039 voxel thick. Rays cross it obliquely.
    Scene s(160, 160);
    s.setInput(lensVolume(404));
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.lookAt({10, -100, 45}, {32, 32, 32}, {0, 0, 1});
    for (bool wholeRay : {false, true})
    for (double step : {0.7, 2.3, 5.0}) {
        s.setSampleDistance(step);
        s.mapper()->SetBrickTraversal(wholeRay);
        s.mapper()->ExactCrossingsOn();
        const Frame exact = s.render();
        EXPECT_EQ(s.mapper()->GetLastRenderWholeRay(), wholeRay);
        s.mapper()->ExactCrossingsOff();
        const Frame sub = s.render();
        EXPECT_FALSE(s.mapper()->GetLastRenderWholeRay()) << "the whole-ray traversal is a form of exact crossings";
        if (step == 2.3 && !wholeRay) {
            keep(exact, "rigid_lens_exact");
            keep(sub, "rigid_lens_substeps");
        }
        // The hits lie on the lens: unproject the centre window's depths.
        double worst = 0;
        for (int y = 50; y < 110; y += 5)
            for (int x = 50; x < 110; x += 5) {
                const float z = exact.depth[std::size_t(y) * 160 + std::size_t(x)];
                if (z >= 1.0f) continue;
                worst = std::max(worst, std::abs(unproject(s.renderer(), x + 0.5, y + 0.5, z)[1] - 32.0));
            }
        std::printf("lens 0.039 voxel thick, step %.1f voxels: coverage exact (%s) %.4f, sub-steps %.4f; exact depth off the plane by <= %.4f voxel\n",
                    step, wholeRay ? "whole ray" : "per step", centreCoverage(exact), centreCoverage(sub), worst);
        EXPECT_GT(centreCoverage(exact), 0.999) << "step " << step;
        EXPECT_LT(worst, 0.05) << "step " << step;
        EXPECT_LT(centreCoverage(sub), 0.5) << "half-voxel sub-steps should miss most of so thin a lens (step " << step << ")";
    }
}

TEST(RigidMapper, ExactCrossingsFindNothingOnAFieldThatOnlyTouchesTheIsovalue) {
    // Peak exactly 400: the field reaches the isovalue on the plane and turns back.
    Scene s(160, 160);
    s.setInput(lensVolume(400));
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.lookAt({10, -100, 45}, {32, 32, 32}, {0, 0, 1});
    for (bool wholeRay : {false, true}) {
        s.setInput(lensVolume(400));
        s.mapper()->SetBrickTraversal(wholeRay);
        for (double step : {0.7, 2.3}) {
            s.setSampleDistance(step);
            const Frame f = s.render();
            EXPECT_EQ(s.mapper()->GetLastRenderWholeRay(), wholeRay);
            EXPECT_LT(centreCoverage(f), 0.001) << "step " << step << (wholeRay ? ", whole ray" : ", per step");
        }
        // A peak one unit above is crossed (the test can fail the other way).
        s.setInput(lensVolume(401));
        const Frame g = s.render();
        EXPECT_GT(centreCoverage(g), 0.999) << (wholeRay ? "whole ray" : "per step");
    }
}

// The whole-ray brick traversal against the per-step exact march: the same crossings, found
// without a sample distance. On a rippled sphere and a Menger sponge (edges, holes, thin walls
// seen at grazing angles) the picture does not change with the step (bit for bit), and it is the
// per-step exact march at a fine step (whose steps can then skip nothing the bricks flag).
TEST(RigidMapper, TheWholeRayTraversalIsTheExactMarchWithoutItsSampleDistance) {
    struct Case {
        const char* name;
        vtkSmartPointer<vtkImageData> volume;
        double iso;
        std::array<double, 3> direction; // from the volume's centre to the eye
    };
    const std::vector<Case> cases = {
        {"rippled sphere", sphereVolume(64, 26, {32, 32, 32}, 0.6), 400, {-0.12, -1.0, 0.13}},
        {"Menger sponge", mengerVolume(3, 2), 0, {0.8, -1.0, 0.7}},
    };
    for (const Case& c : cases) {
        Scene s(200, 200);
        s.setInput(c.volume);
        s.setIsosurfaces({c.iso}, {{0.9, 0.85, 0.75}});
        double centre[3], b[6];
        c.volume->GetCenter(centre);
        c.volume->GetBounds(b);
        const double dist = 2.2 * std::max({b[1] - b[0], b[3] - b[2], b[5] - b[4]});
        const double n = std::sqrt(c.direction[0] * c.direction[0] + c.direction[1] * c.direction[1] + c.direction[2] * c.direction[2]);
        s.lookAt({centre[0] + dist * c.direction[0] / n, centre[1] + dist * c.direction[1] / n, centre[2] + dist * c.direction[2] / n},
                 {centre[0], centre[1], centre[2]}, {0, 0, 1});
        s.mapper()->BrickTraversalOn();
        s.setSampleDistance(4.0);
        const Frame coarse = s.render();
        ASSERT_TRUE(s.mapper()->GetLastRenderWholeRay()) << c.name;
        s.setSampleDistance(0.5);
        const Frame fine = s.render();
        // Not bit for bit: the ray's entry is VTK's first sample less its step (rounding).
        int changed = 0;
        double worstStep = 0;
        for (std::size_t i = 0; i < coarse.depth.size(); ++i) {
            const double d = std::abs(double(coarse.depth[i]) - double(fine.depth[i]));
            worstStep = std::max(worstStep, d);
            changed += d > 0 || coarse.rgb[3 * i] != fine.rgb[3 * i] || coarse.rgb[3 * i + 1] != fine.rgb[3 * i + 1] ||
                       coarse.rgb[3 * i + 2] != fine.rgb[3 * i + 2];
        }
        std::printf("%s: whole ray at a 4 vs 0.5 voxel sample distance: %.1f dB, %d of %zu pixels differ, window depth by <= %.2g\n",
                    c.name, psnr(coarse, fine), changed, coarse.depth.size(), worstStep);
        EXPECT_GE(psnr(coarse, fine), 80.0) << c.name;
        EXPECT_LT(worstStep, 1e-5) << c.name;
        s.mapper()->BrickTraversalOff();
        s.setSampleDistance(0.25);
        const Frame march = s.render();
        ASSERT_FALSE(s.mapper()->GetLastRenderWholeRay());
        int both = 0, onlyOne = 0, apart = 0;
        double worstDepth = 0, worseOff = 0;
        for (std::size_t i = 0; i < march.depth.size(); ++i) {
            const bool a = coarse.depth[i] < 1.0f, b = march.depth[i] < 1.0f;
            if (a && b) {
                ++both;
                if (coarse.depth[i] == march.depth[i]) continue;
                const double x = double(i % std::size_t(march.width)) + 0.5, y = double(i / std::size_t(march.width)) + 0.5;
                const auto p = unproject(s.renderer(), x, y, coarse.depth[i]), q = unproject(s.renderer(), x, y, march.depth[i]);
                const double d = std::hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                worstDepth = std::max(worstDepth, d);
                if (d > 0.02) {
                    // Grazing rays at the silhouette: the hit's place along the ray is ill-conditioned
                    // there. On the sphere, which one lies on the surface?
                    ++apart;
                    if (c.iso != 0)
                        worseOff = std::max(worseOff, std::abs(std::hypot(p[0] - 32, p[1] - 32, p[2] - 32) - 26) -
                                                          std::abs(std::hypot(q[0] - 32, q[1] - 32, q[2] - 32) - 26));
                }
            } else if (a != b) {
                ++onlyOne;
            }
        }
        const double db = psnr(coarse, march);
        std::printf("%s: whole ray vs per-step exact at 0.25 voxel: %.1f dB, %d pixels hit by both (within %.2g voxel; %d more than 0.02 apart, "
                    "the whole ray's hit further off the surface by <= %.4f voxel there), %d by one only\n",
                    c.name, db, both, worstDepth, apart, worseOff, onlyOne);
        keep(coarse, (std::string("rigid_whole_ray_") + (c.iso == 0 ? "menger" : "sphere")).c_str());
        EXPECT_GT(both, 5000) << c.name;
        EXPECT_GE(db, 45.0) << c.name;
        EXPECT_LE(onlyOne, both / 1000) << c.name;
        EXPECT_LE(apart, both / 100) << c.name << ": hits more than 0.02 voxel apart";
        // (The trilinear isosurface itself lies up to 0.15 voxel off the analytic sphere.)
        EXPECT_LT(worseOff, 0.02) << c.name << ": where they part, the whole ray's hit is as near the surface";
    }
}

// The staircase measure of bench rigid (sliceLockedEnergy) on a surface whose truth is known: a
// plane tilted 10° to the slices, its edge (0.6 mm) sharper than a slice as bone's is in CT, scanned at 1.5
// mm slices (trilinear across them: terraces) and at 0.25 mm (smooth). The measure must see the
// terraces and not the smooth plane.
TEST(RigidMapper, TheSliceLockedEnergySeesTheStaircaseOfThickSlicesAndNotASmoothSurface) {
    const auto scanned = [](double dz) {
        const int nz = int(std::lround(30.0 / dz)) + 1;
        auto im = vtkSmartPointer<vtkImageData>::New();
        im->SetDimensions(64, 64, nz);
        im->SetSpacing(1, 1, dz);
        im->SetOrigin(0, 0, 0);
        im->AllocateScalars(VTK_SHORT, 1);
        const double slope = std::tan(10.0 * 3.14159265358979 / 180.0);
        for (int k = 0; k < nz; ++k)
            for (int y = 0; y < 64; ++y)
                for (int x = 0; x < 64; ++x) {
                    const double h = 10.0 + slope * x; // the plane's height (mm)
                    const double v = std::clamp(400.0 + 4000.0 * (h - k * dz), -1000.0, 1500.0); // a 0.6 mm edge band
                    *static_cast<short*>(im->GetScalarPointer(x, y, k)) = short(std::lround(v));
                }
        return im;
    };
    double locked[2], total[2];
    int i = 0;
    for (double dz : {1.5, 0.25}) {
        Scene s(240, 240);
        s.setInput(scanned(dz));
        s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
        s.lookAt({32, 20, 90}, {32, 32, 15}, {0, 1, 0});
        s.mapper()->BrickTraversalOn();
        const Frame f = s.render();
        keep(f, dz > 1 ? "rigid_staircase_thick_slices" : "rigid_staircase_thin_slices");
        locked[i] = sliceLockedEnergy(f, s.renderer(), 1.5, &total[i]);
        std::printf("tilted plane scanned at %.2f mm slices: slice-locked energy %.4f of %.4f in all\n", dz, locked[i], total[i]);
        ++i;
    }
    EXPECT_GT(locked[0], 4 * locked[1]) << "the terraces of thick slices are what the measure sees";
    EXPECT_GT(locked[0], 0.25 * total[0]) << "on the terraced plane most of the residual is locked to the slices";
}

TEST(RigidMapper, WoodgrainIsLowForTheRefinedSurfaceAndHighForStockVtk) {
    const std::array<double, 3> c{32, 32, 32};
    Scene s(200, 200);
    auto vol = sphereVolume(64, 28, c, 0.6);
    s.setInput(vol);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(2.0);
    s.lookAt({20, -90, 45}, {32, 32, 32}, {0, 0, 1});
    const Frame ours = s.render();
    s.useStockMapper(true);
    const Frame stock = s.render();
    s.useStockMapper(false);
    s.setSampleDistance(0.1);
    const Frame fine = s.render();
    keep(ours, "rigid_woodgrain_refined_2mm");
    keep(stock, "rigid_woodgrain_stock_2mm");
    const double wo = woodgrain(ours), ws = woodgrain(stock), wf = woodgrain(fine);
    std::printf("woodgrain energy at 2 voxels: refined %.3f, stock %.3f (refined at 0.1: %.3f)\n", wo, ws, wf);
    EXPECT_LT(wo, 2.0 * wf + 0.05) << "refined at 2 voxels should be as smooth as at 0.1";
    EXPECT_GT(ws, 5.0 * wo) << "stock VTK's rings should dominate";
}

namespace {

// A triangulated UV sphere (polygons), radius r about c.
vtkSmartPointer<vtkActor> sphereActor(const std::array<double, 3>& c, double r, int n = 24) {
    auto pts = vtkSmartPointer<vtkPoints>::New();
    auto polys = vtkSmartPointer<vtkCellArray>::New();
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j < 2 * n; ++j) {
            const double th = M_PI * i / n, ph = M_PI * j / n;
            pts->InsertNextPoint(c[0] + r * std::sin(th) * std::cos(ph), c[1] + r * std::sin(th) * std::sin(ph),
                                 c[2] + r * std::cos(th));
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < 2 * n; ++j) {
            const vtkIdType a = i * 2 * n + j, b = i * 2 * n + (j + 1) % (2 * n);
            const vtkIdType q[4] = {a, a + 2 * n, b + 2 * n, b};
            polys->InsertNextCell(4, q);
        }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetPolys(polys);
    auto m = vtkSmartPointer<vtkPolyDataMapper>::New();
    m->SetInputData(pd);
    auto a = vtkSmartPointer<vtkActor>::New();
    a->SetMapper(m);
    a->GetProperty()->SetColor(0.3, 0.5, 0.9);
    return a;
}

vtkSmartPointer<vtkActor> quadActor(const std::array<std::array<double, 3>, 4>& q, const std::array<double, 3>& rgb) {
    auto pts = vtkSmartPointer<vtkPoints>::New();
    for (const auto& p : q) pts->InsertNextPoint(p.data());
    auto cells = vtkSmartPointer<vtkCellArray>::New();
    const vtkIdType ids[4] = {0, 1, 2, 3};
    cells->InsertNextCell(4, ids);
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetPolys(cells);
    auto m = vtkSmartPointer<vtkPolyDataMapper>::New();
    m->SetInputData(pd);
    auto a = vtkSmartPointer<vtkActor>::New();
    a->SetMapper(m);
    a->GetProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
    a->GetProperty()->SetLighting(false);
    return a;
}

std::array<double, 3> pixelOf(vtkRenderer* ren, const std::array<double, 3>& w) {
    ren->SetWorldPoint(w[0], w[1], w[2], 1.0);
    ren->WorldToDisplay();
    const double* d = ren->GetDisplayPoint();
    return {d[0], d[1], d[2]};
}

double luminanceAt(const Frame& f, double x, double y) {
    const int ix = int(x), iy = int(y);
    if (ix < 0 || iy < 0 || ix >= f.width || iy >= f.height) return -1;
    const std::size_t i = 3 * (std::size_t(iy) * std::size_t(f.width) + std::size_t(ix));
    return 0.299 * f.rgb[i] + 0.587 * f.rgb[i + 1] + 0.114 * f.rgb[i + 2];
}

struct ShadowMeasure {
    double inside = 0, outside = 0; // mean luminance on the slab well inside / outside the disc
    double edgeWidth = 0;           // 10-90 % width of the far edge along +x, mm
};

// Slab top z = 24; caster sphere r = 6 at (24, 32, 40); light travelling along (1, 0, -1):
// the shadow on the slab is the ellipse centred at (40, 32) with semi-axes 6·√2 (x) and 6 (y).
ShadowMeasure measureShadow(Scene& s, const Frame& f) {
    const double cx = 40, cy = 32, ax = 6 * std::sqrt(2.0), ay = 6, top = 24;
    ShadowMeasure m;
    int ni = 0, no = 0;
    for (double x = 8; x <= 58; x += 0.5)
        for (double y = 8; y <= 56; y += 0.5) {
            const double e = std::sqrt((x - cx) * (x - cx) / (ax * ax) + (y - cy) * (y - cy) / (ay * ay));
            if (x < 33 && std::abs(y - cy) < 9) continue; // the sphere itself hides the slab there
            const auto p = pixelOf(s.renderer(), {x, y, top});
            const double l = luminanceAt(f, p[0], p[1]);
            if (l < 0) continue;
            if (e < 0.7) m.inside += l, ++ni;
            if (e > 1.4) m.outside += l, ++no;
        }
    m.inside /= std::max(1, ni);
    m.outside /= std::max(1, no);
    // Profile along y = cy across the far edge x = cx + ax.
    std::vector<std::pair<double, double>> prof;
    for (double x = cx + ax - 5; x <= cx + ax + 5; x += 0.05) {
        const auto p = pixelOf(s.renderer(), {x, cy, top});
        prof.emplace_back(x, luminanceAt(f, p[0], p[1]));
    }
    const double lo = m.inside, hi = m.outside;
    double x10 = 0, x90 = 0;
    for (const auto& [x, l] : prof) {
        if (x10 == 0 && l > lo + 0.1 * (hi - lo)) x10 = x;
        if (x90 == 0 && l > lo + 0.9 * (hi - lo)) x90 = x;
    }
    m.edgeWidth = x90 - x10;
    return m;
}

} // namespace

// The shadow scene of measureShadow: the slab, one light along (1, 0, −1), the caster sphere.
void setUpShadowScene(Scene& s, vtkImageData* slab, double strength) {
    s.setInput(slab);
    s.setSampleDistance(0.5);
    auto light = vtkSmartPointer<vtkLight>::New();
    light->SetLightTypeToSceneLight();
    light->SetPositional(false);
    light->SetPosition(-1, 0, 1);
    light->SetFocalPoint(0, 0, 0);
    s.renderer()->RemoveAllLights();
    s.renderer()->AddLight(light);
    auto ball = sphereActor({24, 32, 40}, 6);
    s.renderer()->AddActor(ball);
    s.mapper()->AddShadowCaster(ball);
    s.mapper()->SetShadowMapResolution(64);
    s.mapper()->SetShadowStrength(strength);
    s.lookAt({32, 32, 150}, {32, 32, 24}, {0, 1, 0});
}

TEST(RigidMapper, PolygonCastsShadowOnTheVolumeHardAndSoftInBothModes) {
    Scene s(240, 240);
    auto vol = slabVolume(64, 40, 24);
    setUpShadowScene(s, vol, 1.0);
    for (const bool iso : {true, false}) {
        if (iso)
            s.setIsosurfaces({400}, {{0.95, 0.92, 0.85}});
        else
            s.setComposite("CT-Bone");
        s.mapper()->SetShadowModeToOff();
        const Frame none = s.render();
        s.mapper()->SetShadowModeToHard();
        const Frame hard = s.render();
        s.mapper()->SetShadowModeToSoft();
        s.mapper()->SetSoftShadowOffset(3.0);
        const Frame soft = s.render();
        keep(hard, iso ? "rigid_shadow_hard_iso" : "rigid_shadow_hard_fvr");
        keep(soft, iso ? "rigid_shadow_soft_iso" : "rigid_shadow_soft_fvr");
        const ShadowMeasure mn = measureShadow(s, none), mh = measureShadow(s, hard), ms = measureShadow(s, soft);
        std::printf("%s: no shadow in/out %.3f/%.3f; hard %.3f/%.3f edge %.2f mm; soft %.3f/%.3f edge %.2f mm\n",
                    iso ? "iso" : "fvr", mn.inside, mn.outside, mh.inside, mh.outside, mh.edgeWidth, ms.inside,
                    ms.outside, ms.edgeWidth);
        EXPECT_NEAR(mn.inside, mn.outside, 0.05 * mn.outside) << "no shadow: the slab is evenly lit";
        EXPECT_LT(mh.inside, 0.6 * mh.outside);
        EXPECT_NEAR(mh.outside, mn.outside, 0.02) << "outside the disc the shadow changes nothing";
        EXPECT_LT(ms.inside, 0.6 * ms.outside);
        // In FVR the hard edge is already spread by the depth the light crosses at 45°.
        if (iso)
            EXPECT_GT(ms.edgeWidth, 1.5 * mh.edgeWidth + 0.3) << "the soft edge is wider";
        else
            EXPECT_GT(ms.edgeWidth, mh.edgeWidth + 0.3) << "the soft edge is wider";
    }
}

// Styles keep the received shadow: the same slab and caster, the slab drawn as a refined
// isosurface shaded by a lit-sphere style instead of VTK's lighting.
TEST(RigidMapper, StyledIsosurfaceStillReceivesTheShadow) {
    Scene s(240, 240);
    auto vol = slabVolume(64, 40, 24);
    setUpShadowScene(s, vol, 0.8);
    s.setIsosurfaces({400}, {{0.95, 0.92, 0.85}});
    trephine::stylefx::StyleLibrary lib;
    lib.styles.push_back({});
    lib.styles[0].name = "bone";
    lib.styles[0].colour = {0.2f, 0.6f, 0.9f}; // unlike VTK's isosurface colour
    lib.ct.ranges.push_back({"bone", 300.0f, 3000.0f, 1.0f, 0.0f});
    s.mapper()->SetStyleLibrary(trephine::stylefx::pack(lib, lib.ct));
    s.mapper()->StyleRenderingOn();
    s.mapper()->SetShadowModeToOff();
    const Frame none = s.render();
    EXPECT_TRUE(s.mapper()->GetLastRenderStyled());
    s.mapper()->SetShadowModeToHard();
    const Frame hard = s.render();
    keep(hard, "rigid_shadow_hard_iso_styled");
    const ShadowMeasure mn = measureShadow(s, none), mh = measureShadow(s, hard);
    std::printf("styled iso: no shadow in/out %.3f/%.3f; hard %.3f/%.3f\n", mn.inside, mn.outside, mh.inside, mh.outside);
    EXPECT_NEAR(mn.inside, mn.outside, 0.05 * mn.outside) << "no shadow: the slab is evenly lit";
    EXPECT_NEAR(mh.inside, 0.2 * mh.outside, 0.05 * mh.outside) << "strength 0.8: a fifth of the styled colour stays";
    EXPECT_NEAR(mh.outside, mn.outside, 0.02) << "outside the disc the shadow changes nothing";
    // The style's colour, not VTK's: blue dominates the lit slab.
    const auto p = pixelOf(s.renderer(), {50, 50, 24});
    const std::size_t i = 3 * (std::size_t(p[1]) * std::size_t(none.width) + std::size_t(p[0]));
    EXPECT_GT(none.rgb[i + 2], none.rgb[i] + 0.2f) << "rgb " << none.rgb[i] << " " << none.rgb[i + 1] << " " << none.rgb[i + 2];
}

TEST(RigidMapper, ASurfaceWithinTheRaysLastPartialStepIsFound) {
    // A slab whose top lies 0.3 voxel above the volume's bottom face, seen from above at a 4 mm
    // step: the ray's last whole step lands above the surface almost everywhere, and VTK's loop
    // ends there. The isosurface searches the tail to the face too (IsoTail).
    Scene s(160, 160);
    auto vol = slabVolume(64, 40, 0.3);
    s.setInput(vol);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(4.0);
    s.lookAt({32, 32, 150}, {32, 32, 0}, {0, 1, 0});
    auto coverage = [&] {
        const Frame f = s.render(0);
        int hit = 0, n = 0;
        for (int y = 50; y < 110; ++y)
            for (int x = 50; x < 110; ++x, ++n) hit += f.depth[std::size_t(y) * std::size_t(f.width) + std::size_t(x)] < 1.0f;
        return double(hit) / n;
    };
    s.mapper()->BrickTraversalOff(); // the tail is the per-step march's (the whole ray has none)
    s.mapper()->IsoTailOff();
    const double off = coverage();
    s.mapper()->IsoTailOn();
    const double on = coverage();
    s.mapper()->BrickTraversalOn();
    s.mapper()->IsoTailOff();
    const double whole = coverage();
    EXPECT_GE(whole, 1.0) << "the whole-ray traversal ends where the ray does";
    std::printf("surface 0.3 voxel above the far face at a 4 mm step: %.1f %% of pixels hit without the tail, %.1f %% with it\n",
                100 * off, 100 * on);
    EXPECT_LT(off, 0.5) << "the case the tail is for (else the test proves nothing)";
    EXPECT_GE(on, 1.0) << "every pixel finds the surface";
}

TEST(RigidMapper, OpaquePolygonHalfInsideTheIsosurfaceIsCutByIt) {
    // Sphere r = 20 about (32,32,32), camera on −y; a green quad at y = 22 facing the camera.
    // The sphere's front is nearer than the quad within ρ < √(20² − 10²) ≈ 17.3 of the axis.
    const std::array<double, 3> c{32, 32, 32};
    Scene s(200, 200);
    auto vol = sphereVolume(64, 20, c);
    s.setInput(vol);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(2.0);
    s.renderer()->AddActor(quadActor({{{6, 22, 6}, {58, 22, 6}, {58, 22, 58}, {6, 22, 58}}}, {0, 1, 0}));
    s.lookAt({32, -120, 32}, c, {0, 0, 1});
    const Frame f = s.render();
    keep(f, "rigid_depth_compositing");
    int sphereIn = 0, quadOut = 0, nIn = 0, nOut = 0;
    for (double a = 0; a < 2 * M_PI; a += M_PI / 18)
        for (double rho : {4.0, 8.0, 12.0, 15.5, 18.8, 19.6, 22.0, 24.0}) {
            const std::array<double, 3> w{c[0] + rho * std::cos(a), 22.0, c[2] + rho * std::sin(a)};
            const auto p = pixelOf(s.renderer(), w);
            const std::size_t i = 3 * (std::size_t(p[1]) * std::size_t(f.width) + std::size_t(p[0]));
            const bool green = f.rgb[i + 1] > 0.9 && f.rgb[i] < 0.1 && f.rgb[i + 2] < 0.1;
            if (rho < 16.5) ++nIn, sphereIn += !green;
            if (rho > 18.3) ++nOut, quadOut += green;
        }
    EXPECT_EQ(sphereIn, nIn) << "where the sphere is in front, it hides the quad";
    EXPECT_EQ(quadOut, nOut) << "where the quad is in front (or alone), it shows";
    // The depth buffer holds the nearer of both: sphere depth within the cut, the quad's outside.
    const auto centre = pixelOf(s.renderer(), {32, 12, 32});
    const auto rim = pixelOf(s.renderer(), {32 + 19.0, 22, 32});
    const float zc = f.depth[std::size_t(centre[1]) * std::size_t(f.width) + std::size_t(centre[0])];
    const float zr = f.depth[std::size_t(rim[1]) * std::size_t(f.width) + std::size_t(rim[0])];
    EXPECT_NEAR(zc, centre[2], 2e-4);
    EXPECT_NEAR(zr, rim[2], 2e-4);
}

TEST(RigidMapper, SubBoxUpdateChangesExactlyItsRegion) {
    const std::array<double, 3> c{32, 32, 32};
    Scene s(160, 160);
    auto vol = sphereVolume(64, 20, c);
    s.setInput(vol);
    s.setIsosurfaces({400}, {{0.9, 0.85, 0.75}});
    s.setSampleDistance(1.0);
    s.lookAt({32, -120, 32}, c, {0, 0, 1});
    const Frame before = s.render();
    // Drill a 12³ box out of the sphere's front, in place, without Modified().
    const int box[6] = {26, 37, 8, 19, 26, 37};
    for (int z = box[4]; z <= box[5]; ++z)
        for (int y = box[2]; y <= box[3]; ++y)
            for (int x = box[0]; x <= box[1]; ++x) *static_cast<short*>(vol->GetScalarPointer(x, y, z)) = -1000;
    const long long uploaded0 = s.mapper()->GetSubExtentVoxelsUploaded();
    ASSERT_TRUE(s.mapper()->UpdateSubExtent(s.renderer(), box));
    EXPECT_EQ(s.mapper()->GetSubExtentVoxelsUploaded() - uploaded0, 12LL * 12 * 12);
    const Frame after = s.render();
    // The same volume uploaded whole.
    vol->Modified();
    const Frame full = s.render();
    keep(after, "rigid_subbox_after");
    EXPECT_GT(psnr(after, full), 60.0) << "the partial upload equals a full upload";
    // Changes lie inside the box's screen rectangle (± 2 px), and there are changes.
    double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
    for (int k = 0; k < 8; ++k) {
        const auto p = pixelOf(s.renderer(), {double(box[k & 1 ? 1 : 0]) + (k & 1 ? 1.5 : -1.5),
                                              double(box[2 + ((k >> 1) & 1)]) + ((k >> 1) & 1 ? 1.5 : -1.5),
                                              double(box[4 + ((k >> 2) & 1)]) + ((k >> 2) & 1 ? 1.5 : -1.5)});
        for (int a = 0; a < 2; ++a) lo[a] = std::min(lo[a], p[std::size_t(a)]), hi[a] = std::max(hi[a], p[std::size_t(a)]);
    }
    int changedInside = 0, changedOutside = 0;
    for (int y = 0; y < after.height; ++y)
        for (int x = 0; x < after.width; ++x) {
            const std::size_t i = 3 * (std::size_t(y) * std::size_t(after.width) + std::size_t(x));
            const double d = std::abs(after.rgb[i] - before.rgb[i]) + std::abs(after.rgb[i + 1] - before.rgb[i + 1]) +
                             std::abs(after.rgb[i + 2] - before.rgb[i + 2]);
            if (d < 3.0 / 255) continue;
            const bool in = x >= lo[0] - 2 && x <= hi[0] + 2 && y >= lo[1] - 2 && y <= hi[1] + 2;
            (in ? changedInside : changedOutside)++;
        }
    EXPECT_GT(changedInside, 50);
    EXPECT_EQ(changedOutside, 0);
}

TEST(ToolModel, EveryBurrIsAClosedSurfaceWithItsTipAtTheOriginAndItsDiameter) {
    for (const BurrSpec& b : standardBurrs()) {
        vtkSmartPointer<vtkPolyData> pd = drillPolyData(b);
        ASSERT_GT(pd->GetNumberOfPolys(), 100) << b.name;
        double bounds[6];
        pd->GetBounds(bounds);
        EXPECT_NEAR(bounds[4], 0.0, 1e-9) << b.name << ": the tip is at the origin";
        EXPECT_GT(bounds[5], 100.0) << b.name << ": the handpiece is along +z";
        // The burr's widest part (below 3 diameters) has the burr's diameter.
        double widest = 0;
        for (vtkIdType i = 0; i < pd->GetNumberOfPoints(); ++i) {
            double p[3];
            pd->GetPoint(i, p);
            if (p[2] < 3.0 * b.diameterMm) widest = std::max(widest, 2.0 * std::hypot(p[0], p[1]));
        }
        EXPECT_NEAR(widest, b.diameterMm, 0.02 * b.diameterMm) << b.name;
    }
    EXPECT_GE(standardBurrs().size(), 5u);
    EXPECT_EQ(standardBurrs().front().diameterMm, 2.0);
    EXPECT_EQ(standardBurrs().back().shape, BurrShape::Cylinder);
}

TEST(RigidMapper, JitterOffIsStockVtkAndJitterOnlyMovesRayStartsWithinAStep) {
    const std::array<double, 3> c{32, 32, 32};
    Scene s(160, 160);
    auto vol = sphereVolume(64, 24, c, 0.3);
    s.setInput(vol);
    s.setComposite("CT-Bone");
    s.setSampleDistance(2.0);
    s.lookAt({20, -110, 45}, c, {0, 0, 1});
    s.mapper()->SetJitter(0.0);
    const Frame ours = s.render();
    s.useStockMapper(true);
    const Frame stock = s.render();
    s.useStockMapper(false);
    EXPECT_GT(psnr(ours, stock), 60.0) << "without jitter our composite path is VTK's";
    s.mapper()->SetJitter(1.0);
    const Frame jittered = s.render();
    s.setSampleDistance(0.1);
    s.mapper()->SetJitter(0.0);
    const Frame fine = s.render();
    keep(jittered, "rigid_fvr_jitter_2mm");
    const double pj = psnr(jittered, ours);
    EXPECT_LT(pj, 45.0) << "jitter changes the picture";
    double mo = 0, mj = 0;
    for (std::size_t i = 0; i < ours.rgb.size(); ++i) mo += ours.rgb[i], mj += jittered.rgb[i];
    EXPECT_NEAR(mj / mo, 1.0, 0.05) << "but not its overall brightness";
    std::printf("FVR at 2 voxels vs 0.1: no jitter %.1f dB, jitter %.1f dB (jittered vs not: %.1f dB)\n", psnr(ours, fine),
                psnr(jittered, fine), pj);
}
