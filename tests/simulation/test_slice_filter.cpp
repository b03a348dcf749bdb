// SPDX-License-Identifier: GPL-2.0-or-later
// Reconstruction across thick slices (simulation/image/slice_filter.h): the refined image keeps
// every original slice (Catmull-Rom) and the bounds; a scanned sphere (1.5 mm slices, 0.5 mm
// pixels, a 0.7 mm edge) against the analytic surface; a thin plate keeps its thickness; a
// shallow surface's terraces, which no kernel across slices removes, are slid away by the
// shape-based kernel; masks take the nearest slice.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "simulation/image/cell_crossing.h"
#include "simulation/image/slice_filter.h"

using namespace trephine;

namespace {

// A scanner's view of a solid: HU −1000 outside to +1000 inside across an edge of width w (mm)
// around the signed distance d (positive inside).
std::int16_t scanned(double d, double w) { return std::int16_t(std::lround(1000.0 * std::tanh(d / w))); }

Image sphereScan(double sliceMm, double radius, glm::dvec3 centre) {
    ImageGeometry g;
    g.spacing = {0.5, 0.5, sliceMm};
    g.dims = {100, 100, int(std::ceil(50.0 / sliceMm)) + 1};
    std::vector<std::int16_t> v(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i)
                v[g.linearIndex(i, j, k)] = scanned(radius - glm::length(g.indexToPatient({i, j, k}) - centre), 0.7);
    return Image(g, std::move(v), Modality::CT);
}

// The first crossing of 0 HU along a ray (patient mm), exactly on the trilinear field.
std::optional<glm::dvec3> hit(const Image& im, glm::dvec3 from, glm::dvec3 dir) {
    const ImageGeometry& g = im.geometry();
    const glm::dvec3 o = g.patientToIndex(from), d = g.patientToIndex(from + dir) - o;
    double t = 0;
    const auto px = im.pixels<std::int16_t>();
    if (!cellx::firstGridCrossing(g.dims, o, d, 0.0, 200.0, 0.0, [&](int i, int j, int k) { return double(px[g.linearIndex(i, j, k)]); }, t))
        return std::nullopt;
    return from + dir * t;
}

struct SurfaceError {
    double rms = 0, worst = 0;
    int rays = 0;
};

// Rays from above onto the sphere's upper cap (where the surface is tilted to the slices, the
// rings a trainer sees on the calvarium): distance of each hit from the true sphere.
SurfaceError capError(const Image& im, glm::dvec3 c, double r) {
    SurfaceError e;
    double sum = 0;
    for (double x = -14; x <= 14; x += 0.37)
        for (double y = -14; y <= 14; y += 0.41) {
            const auto p = hit(im, c + glm::dvec3(x, y, 40.0), {0, 0, -1});
            if (!p) continue;
            const double err = std::abs(glm::length(*p - c) - r);
            sum += err * err;
            e.worst = std::max(e.worst, err);
            ++e.rays;
        }
    e.rms = e.rays ? std::sqrt(sum / e.rays) : 0.0;
    return e;
}

// The staircase: along scan lines across the cap (rays from above every 0.1 mm), the second
// difference of the surface's height less the true sphere's — the surface's kinks (its normal
// jumping at each slice), not its smooth offset. RMS, mm per 0.1 mm².
double capKinks(const Image& im, glm::dvec3 c, double r) {
    double sum = 0;
    int n = 0;
    const double h = 0.1;
    auto height = [&](double x, double y) -> std::optional<double> {
        const auto p = hit(im, c + glm::dvec3(x, y, 40.0), {0, 0, -1});
        if (!p) return std::nullopt;
        return p->z - c.z;
    };
    auto truth = [&](double x, double y) { return std::sqrt(r * r - x * x - y * y); };
    for (double y = -12; y <= 12; y += 1.3)
        for (double x = -12; x <= 12; x += h) {
            const auto a = height(x - h, y), b = height(x, y), d = height(x + h, y);
            if (!a || !b || !d) continue;
            const double k = (*a - 2 * *b + *d) - (truth(x - h, y) - 2 * truth(x, y) + truth(x + h, y));
            sum += k * k;
            ++n;
        }
    return n ? std::sqrt(sum / n) : 0.0;
}

// The shading normal as VTK's ray caster computes it (central differences one voxel either side
// along each index axis, on the trilinear field) at each hit on the cap, against the sphere's:
// RMS and worst angle (degrees). The rings a trainer sees are these normals jumping at slices.
std::pair<double, double> capNormalError(const Image& im, glm::dvec3 c) {
    const ImageGeometry& g = im.geometry();
    double sum = 0, worst = 0;
    int n = 0;
    for (double x = -12; x <= 12; x += 0.37)
        for (double y = -12; y <= 12; y += 0.41) {
            const auto p = hit(im, c + glm::dvec3(x, y, 40.0), {0, 0, -1});
            if (!p) continue;
            const glm::dvec3 q = g.patientToIndex(*p);
            glm::dvec3 grad;
            for (int a = 0; a < 3; ++a) {
                glm::dvec3 e(0.0);
                e[a] = 1.0;
                grad[a] = (im.sampleIndex(q + e, -1000) - im.sampleIndex(q - e, -1000)) / (2.0 * g.spacing[a]);
            }
            const glm::dvec3 nrm = -glm::normalize(grad), truth = glm::normalize(*p - c);
            const double ang = std::acos(std::clamp(glm::dot(nrm, truth), -1.0, 1.0)) * 180.0 / 3.14159265358979;
            sum += ang * ang;
            worst = std::max(worst, ang);
            ++n;
        }
    return {n ? std::sqrt(sum / n) : 0.0, worst};
}

} // namespace

TEST(SliceFilter, TheFactorBringsTheSlicesToTheInPlaneSpacing) {
    ImageGeometry g;
    g.dims = {4, 4, 4};
    g.spacing = {0.957, 0.957, 1.5};
    EXPECT_EQ(sliceRefinementFactor(g), 2); // the default CT
    g.spacing = {0.5, 0.5, 1.5};
    EXPECT_EQ(sliceRefinementFactor(g), 3);
    g.spacing = {1.0, 1.0, 1.05};
    EXPECT_EQ(sliceRefinementFactor(g), 1); // within 10 %: isotropic enough
    g.spacing = {2.0, 1.0, 1.0};
    EXPECT_EQ(sliceRefinementFactor(g), 1); // the slices are not the coarse axis
    EXPECT_THROW(refineSlices(Image(g, PixelType::Int16), 0), Error);
}

TEST(SliceFilter, CatmullRomKeepsEveryOriginalSliceAndBothKeepTheBounds) {
    ImageGeometry g;
    g.dims = {7, 5, 6};
    g.spacing = {0.8, 0.9, 2.0};
    g.origin = {-3, 4, 10};
    std::mt19937 rng(3);
    std::vector<std::int16_t> v(g.voxelCount());
    for (auto& x : v) x = std::int16_t(int(rng() % 3000) - 1000);
    const Image im(g, v, Modality::CT);
    const Image r = refineSlices(im, 3, SliceKernel::CatmullRom);
    ASSERT_EQ(r.geometry().dims.z, 16);
    EXPECT_DOUBLE_EQ(r.geometry().spacing.z, 2.0 / 3.0);
    EXPECT_EQ(r.geometry().patientBounds(), im.geometry().patientBounds());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) ASSERT_EQ(r.at(i, j, 3 * k), im.at(i, j, k));
    // Between slices: the Catmull–Rom cubic (checked at one voxel by hand).
    const double p0 = im.at(2, 2, 1), p1 = im.at(2, 2, 2), p2 = im.at(2, 2, 3), p3 = im.at(2, 2, 4), t = 1.0 / 3.0;
    const double cr = 0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t + (-p0 + 3 * p1 - 3 * p2 + p3) * t * t * t);
    EXPECT_NEAR(r.at(2, 2, 7), cr, 0.5);
    // The B-spline smooths across slices but keeps a linear ramp along them, and a constant.
    std::vector<std::int16_t> ramp(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) ramp[g.linearIndex(i, j, k)] = std::int16_t(100 * k - 7 * i);
    const Image rb = refineSlices(Image(g, ramp, Modality::CT), 3, SliceKernel::BSpline);
    EXPECT_EQ(rb.geometry().patientBounds(), im.geometry().patientBounds());
    for (int m = 3; m < rb.geometry().dims.z - 3; ++m) ASSERT_NEAR(rb.at(4, 2, m), 100.0 * m / 3.0 - 28.0, 0.5) << m;
    // A mask takes the nearest slice: no value that was not there.
    std::vector<std::uint8_t> m(g.voxelCount());
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = std::uint8_t((i / 35) % 2);
    const Image rm = refineSlices(Image(g, m, Modality::Mask), 3);
    for (int k = 0; k < rm.geometry().dims.z; ++k) ASSERT_EQ(rm.at(1, 1, k), Image(g, m, Modality::Mask).at(1, 1, (k + 1) / 3));
}

TEST(SliceFilter, TheStaircaseOfAScannedSphereIsSmoothed) {
    const glm::dvec3 c(25, 25, 25);
    const double r = 18;
    const Image scan = sphereScan(1.5, r, c);
    const Image fine = refineSlices(scan, sliceRefinementFactor(scan.geometry()));
    ASSERT_EQ(fine.geometry().spacing.z, 0.5);
    const SurfaceError before = capError(scan, c, r), after = capError(fine, c, r);
    std::printf("scanned sphere cap (1.5 mm slices, 0.5 mm pixels, 0.7 mm edge): surface error rms %.4f / worst %.4f mm "
                "trilinear, %.4f / %.4f mm B-spline x3 (%d rays)\n",
                before.rms, before.worst, after.rms, after.worst, after.rays);
    const double kinksBefore = capKinks(scan, c, r), kinksAfter = capKinks(fine, c, r);
    const auto nb = capNormalError(scan, c), na = capNormalError(fine, c);
    std::printf("  staircase (rms second difference of the height less the sphere's, every 0.1 mm): %.5f mm trilinear, %.5f mm B-spline (%.1fx less)\n",
                kinksBefore, kinksAfter, kinksBefore / kinksAfter);
    const Image cr = refineSlices(scan, 3, SliceKernel::CatmullRom);
    const SurfaceError ecr = capError(cr, c, r);
    const auto ncr = capNormalError(cr, c);
    std::printf("  Catmull-Rom: surface rms %.4f / worst %.4f mm, staircase %.5f, normal rms %.3f° / worst %.3f°\n", ecr.rms, ecr.worst,
                capKinks(cr, c, r), ncr.first, ncr.second);
    const Image sbi = refineSlices(scan, 3, SliceKernel::ShapeBased, 0.0);
    const SurfaceError esb = capError(sbi, c, r);
    const auto nsb = capNormalError(sbi, c);
    std::printf("  shape-based: surface rms %.4f / worst %.4f mm, staircase %.5f, normal rms %.3f° / worst %.3f°\n", esb.rms, esb.worst,
                capKinks(sbi, c, r), nsb.first, nsb.second);
    EXPECT_LT(esb.rms, before.rms); // the cap (no contour above) closes as the intensities say
    const Image thin = sphereScan(0.5, r, c);
    const auto nt = capNormalError(thin, c);
    std::printf("  scanned at 0.5 mm slices (the floor): surface rms %.4f, staircase %.5f, normal rms %.3f° / worst %.3f°\n",
                capError(thin, c, r).rms, capKinks(thin, c, r), nt.first, nt.second);
    std::printf("  shading normal off the sphere's: rms %.3f° / worst %.3f° trilinear, %.3f° / %.3f° B-spline\n", nb.first, nb.second,
                na.first, na.second);
    ASSERT_GT(before.rays, 4000);
    EXPECT_NEAR(after.rays, before.rays, 5); // a ray at the rim may graze either
    // Measured: kinks 1.9x, normals 2.2x, surface 1.7x less with the B-spline (Catmull-Rom: ~1.1x).
    EXPECT_LT(kinksAfter, 0.65 * kinksBefore);
    EXPECT_LT(na.first, 0.6 * nb.first);
    EXPECT_LT(na.second, 0.6 * nb.second);
    EXPECT_LT(after.rms, 0.75 * before.rms);
    // Not better than a scan at 0.5 mm slices: the measure can tell (its floor is the in-plane grid).
    EXPECT_GT(na.first, nt.first);
}

TEST(SliceFilter, AThinPlateKeepsItsThickness) {
    // A 2.2 mm plate tilted 20° to the slices (a thin temporal squama), 1.5 mm slices.
    ImageGeometry g;
    g.spacing = {0.5, 0.5, 1.5};
    g.dims = {60, 60, 30};
    const glm::dvec3 n = glm::normalize(glm::dvec3(std::sin(0.35), 0, std::cos(0.35))), mid(15, 15, 22);
    const double half = 1.1;
    std::vector<std::int16_t> v(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i)
                v[g.linearIndex(i, j, k)] = scanned(half - std::abs(glm::dot(g.indexToPatient({i, j, k}) - mid, n)), 0.7);
    const Image scan(g, std::move(v), Modality::CT), fine = refineSlices(scan, 3); // the default kernel
    auto thickness = [&](const Image& im, double& worstDev) {
        double sum = 0;
        int n2 = 0;
        worstDev = 0;
        for (double x = 8; x <= 22; x += 0.7)
            for (double y = 8; y <= 22; y += 0.9) {
                const glm::dvec3 top(x, y, 40.0);
                const auto a = hit(im, top, {0, 0, -1});
                const auto b = hit(im, glm::dvec3(x, y, 2.0), {0, 0, 1});
                if (!a || !b) continue;
                const double th = std::abs(glm::dot(*a - *b, n)); // across the plate
                sum += th;
                worstDev = std::max(worstDev, std::abs(th - 2 * half));
                ++n2;
            }
        return n2 ? sum / n2 : 0.0;
    };
    double devScan = 0, devFine = 0, devCr = 0;
    const double tScan = thickness(scan, devScan), tFine = thickness(fine, devFine);
    const double tCr = thickness(refineSlices(scan, 3, SliceKernel::CatmullRom), devCr);
    double devSb = 0;
    const double tSb = thickness(refineSlices(scan, 3, SliceKernel::ShapeBased, 0.0), devSb);
    std::printf("  shape-based: %.3f mm (worst off %.3f)\n", tSb, devSb);
    EXPECT_NEAR(tSb, 2 * half, 0.15);
    EXPECT_LT(devSb, 0.35);
    std::printf("plate 2.2 mm thick, 20° to 1.5 mm slices: mean thickness %.3f mm (worst off %.3f) trilinear, %.3f mm (worst off %.3f) "
                "B-spline x3, %.3f (worst off %.3f) Catmull-Rom x3\n",
                tScan, devScan, tFine, devFine, tCr, devCr);
    EXPECT_NEAR(tFine, 2 * half, 0.1);
    EXPECT_LT(devFine, 0.2);
    EXPECT_LE(devFine, devScan + 1e-9);
}

TEST(SliceFilter, ATerracedShallowSurfaceIsSlidBetweenSlicesByTheShapeBasedKernel) {
    // The case that makes the rings: a bone surface 10° to 1.5 mm slices with a sharp edge (0.3 mm):
    // slice by slice its contour moves 8.5 mm, and between slices one holds bone, the next air.
    ImageGeometry g;
    g.spacing = {0.5, 0.5, 1.5};
    g.dims = {120, 20, 16};
    const double slope = std::tan(10.0 * 3.14159265358979 / 180.0);
    std::vector<std::int16_t> v(g.voxelCount());
    auto height = [&](double x) { return 8.0 + slope * x; }; // the true surface z(x)
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const glm::dvec3 p = g.indexToPatient({i, j, k});
                v[g.linearIndex(i, j, k)] = scanned((height(p.x) - p.z) * std::cos(std::atan(slope)), 0.3);
            }
    const Image scan(g, std::move(v), Modality::CT);
    auto deviation = [&](const Image& im) {
        double sum = 0, worst = 0;
        int n = 0;
        for (double x = 8; x < 52; x += 0.1) {
            const auto p = hit(im, glm::dvec3(x, 5.0, 30.0), {0, 0, -1});
            if (!p) continue;
            const double e = p->z - height(x);
            sum += e * e, worst = std::max(worst, std::abs(e)), ++n;
        }
        return std::pair{n ? std::sqrt(sum / n) : 1e9, worst};
    };
    const auto tri = deviation(scan), bs = deviation(refineSlices(scan, 3, SliceKernel::BSpline)),
               cr = deviation(refineSlices(scan, 3, SliceKernel::CatmullRom)), sb = deviation(refineSlices(scan, 3, SliceKernel::ShapeBased, 0.0));
    std::printf("surface 10° to 1.5 mm slices, 0.3 mm edge: height off the plane rms / worst: trilinear %.3f / %.3f mm, B-spline %.3f / %.3f, "
                "Catmull-Rom %.3f / %.3f, shape-based %.3f / %.3f\n",
                tri.first, tri.second, bs.first, bs.second, cr.first, cr.second, sb.first, sb.second);
    // Measured: trilinear 0.247 / 0.355 mm, the cubics 0.22-0.25 (no kernel across slices alone
    // helps), shape-based 0.016 / 0.042.
    EXPECT_GT(tri.second, 0.3) << "the terraces the scan makes";
    EXPECT_GT(bs.first, 0.7 * tri.first) << "a cubic across slices cannot slide the contour";
    EXPECT_LT(sb.first, 0.15 * tri.first);
    EXPECT_LT(sb.second, 0.1);
}
