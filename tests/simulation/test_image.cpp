// SPDX-License-Identifier: GPL-2.0-or-later
// The image type and reslicing: geometry round trips (oblique and flipped directions), validation
// at the extremes, trilinear sampling and patient-frame reslicing against analytic oracles.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include "simulation/image/image.h"
#include "simulation/image/reslice.h"

using namespace trephine;

namespace {

glm::dmat3 randomRotation(std::mt19937& rng, bool flip) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    glm::dvec3 axis(u(rng), u(rng), u(rng));
    if (glm::length(axis) < 1e-3) axis = {0, 0, 1};
    const double angle = u(rng) * 3.14159;
    glm::dmat3 r(glm::rotate(glm::dmat4(1.0), angle, glm::normalize(axis)));
    if (flip) r[1] = -r[1]; // a left-handed direction, as scanners that flip rows produce
    return r;
}

/// A volume whose voxel values are a linear function of the patient position: trilinear
/// interpolation reproduces it exactly, so any sample is checkable.
Image linearVolume(const ImageGeometry& g, const glm::dvec3& coef, double c0) {
    Image im(g, PixelType::Float32);
    auto px = im.pixels<float>();
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i)
                px[g.linearIndex(i, j, k)] = float(glm::dot(coef, g.indexToPatient({i, j, k})) + c0);
    return im;
}

} // namespace

TEST(ImageGeometry, RoundTripHoldsForObliqueAndFlippedDirections) {
    std::mt19937 rng(1234);
    std::uniform_real_distribution<double> u(-200.0, 200.0), s(0.2, 3.0);
    for (int t = 0; t < 200; ++t) {
        ImageGeometry g;
        g.dims = {64, 48, 32};
        g.spacing = {s(rng), s(rng), s(rng)};
        g.origin = {u(rng), u(rng), u(rng)};
        g.direction = randomRotation(rng, t % 2 == 1);
        ASSERT_NO_THROW(g.validate("test"));
        const glm::dvec3 ijk(u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1);
        const glm::dvec3 p = g.indexToPatient(ijk);
        const glm::dvec3 back = g.patientToIndex(p);
        EXPECT_NEAR(glm::length(back - ijk), 0.0, 1e-9);
        // The 4×4 matrix agrees with the function.
        const glm::dvec4 p4 = g.indexToPatientMatrix() * glm::dvec4(ijk, 1.0);
        EXPECT_NEAR(glm::length(glm::dvec3(p4) - p), 0.0, 1e-9);
    }
}

TEST(ImageGeometry, IndexAxesFollowTheDirectionColumns) {
    ImageGeometry g;
    g.dims = {10, 10, 10};
    g.spacing = {0.5, 2.0, 3.0};
    g.origin = {1, 2, 3};
    g.direction = directionFromColumns({0, 1, 0}, {-1, 0, 0}, {0, 0, 1}); // i → P, j → R
    const glm::dvec3 di = g.indexToPatient({1, 0, 0}) - g.origin;
    const glm::dvec3 dj = g.indexToPatient({0, 1, 0}) - g.origin;
    EXPECT_NEAR(di.y, 0.5, 1e-12);
    EXPECT_NEAR(di.x, 0.0, 1e-12);
    EXPECT_NEAR(dj.x, -2.0, 1e-12);
}

TEST(ImageGeometry, ValidateRejectsZeroAbsurdAndSingular) {
    ImageGeometry g;
    g.dims = {0, 10, 10};
    EXPECT_THROW(g.validate("x"), Error);
    g.dims = {10, 10, -1};
    EXPECT_THROW(g.validate("x"), Error);
    g.dims = {100000, 10, 10};
    EXPECT_THROW(g.validate("x"), Error);
    g.dims = {8000, 8000, 8000}; // each plausible, together 5e11 voxels
    EXPECT_THROW(g.validate("x"), Error);
    g.dims = {10, 10, 10};
    g.spacing = {1, 0, 1};
    EXPECT_THROW(g.validate("x"), Error);
    g.spacing = {1, NAN, 1};
    EXPECT_THROW(g.validate("x"), Error);
    g.spacing = {1, 1, 1};
    g.direction = glm::dmat3(0.0);
    EXPECT_THROW(g.validate("x"), Error);
    g.direction = glm::dmat3(2.0);
    EXPECT_THROW(g.validate("x"), Error);
    g.direction = glm::dmat3(1.0);
    EXPECT_NO_THROW(g.validate("x"));
    try {
        ImageGeometry z;
        z.dims = {0, 1, 1};
        z.validate("scan.nrrd");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("scan.nrrd"), std::string::npos);
    }
}

TEST(Image, TrilinearSamplingReproducesLinearFunctions) {
    std::mt19937 rng(7);
    ImageGeometry g;
    g.dims = {12, 9, 7};
    g.spacing = {0.9, 1.3, 2.0};
    g.origin = {-5, 3, 10};
    g.direction = randomRotation(rng, true);
    const glm::dvec3 coef(0.3, -1.2, 2.5);
    Image im = linearVolume(g, coef, 17.0);
    std::uniform_real_distribution<double> ux(0, 11), uy(0, 8), uz(0, 6);
    for (int t = 0; t < 500; ++t) {
        const glm::dvec3 ijk(ux(rng), uy(rng), uz(rng));
        const glm::dvec3 p = g.indexToPatient(ijk);
        EXPECT_NEAR(im.samplePatient(p, -999), glm::dot(coef, p) + 17.0, 1e-3);
    }
    // Exactly on the last voxel centre is inside; beyond is outside.
    EXPECT_NEAR(im.sampleIndex({11, 8, 6}, -999), im.at(11, 8, 6), 1e-6);
    EXPECT_EQ(im.sampleIndex({11.01, 8, 6}, -999), -999);
    EXPECT_EQ(im.sampleIndex({-0.01, 0, 0}, -999), -999);
}

TEST(Image, SingleVoxelThickVolumesSample) {
    ImageGeometry g;
    g.dims = {4, 4, 1};
    Image im(g, PixelType::Int16);
    for (auto& v : im.pixels<std::int16_t>()) v = 42;
    EXPECT_NEAR(im.sampleIndex({1.5, 2.5, 0.0}, 0), 42.0, 1e-12);
    auto [lo, hi] = im.valueRange();
    EXPECT_EQ(lo, 42);
    EXPECT_EQ(hi, 42);
}

TEST(Reslice, SamplesThePatientPlaneNotTheArrayOrder) {
    // An oblique, flipped volume: the axial reslice at patient z = c must equal the function
    // evaluated on that plane, pixel by pixel, whatever the array order.
    std::mt19937 rng(99);
    ImageGeometry g;
    g.dims = {40, 40, 40};
    g.spacing = {1.0, 1.0, 1.5};
    g.direction = randomRotation(rng, true);
    g.origin = -g.direction * (g.spacing * glm::dvec3(19.5));
    const glm::dvec3 coef(1.0, 2.0, -3.0);
    Image im = linearVolume(g, coef, 0.0);
    for (SliceOrientation o : {SliceOrientation::Axial, SliceOrientation::Sagittal, SliceOrientation::Coronal}) {
        const SlicePlane plane = standardPlane(o, {1.0, -2.0, 3.0});
        Slice s = reslice(im, plane, 21, 17, 0.7, -1e9);
        int checked = 0;
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                if (s.at(x, y) == -1e9f) continue;
                const glm::dvec3 p = plane.toPatient((x - 10) * 0.7, (y - 8) * 0.7);
                EXPECT_NEAR(s.at(x, y), glm::dot(coef, p), 2e-3) << toString(o) << " " << x << "," << y;
                ++checked;
            }
        EXPECT_GT(checked, 300) << toString(o);
    }
}

TEST(Reslice, StandardPlanesFollowTheRadiologicalConvention) {
    const SlicePlane ax = standardPlane(SliceOrientation::Axial, {});
    EXPECT_EQ(orientationLetter(ax.u), 'L'); // patient left on screen right
    EXPECT_EQ(orientationLetter(-ax.u), 'R');
    EXPECT_EQ(orientationLetter(ax.v), 'A'); // anterior up
    const SlicePlane sag = standardPlane(SliceOrientation::Sagittal, {});
    EXPECT_EQ(orientationLetter(sag.u), 'P');
    EXPECT_EQ(orientationLetter(sag.v), 'S');
    const SlicePlane cor = standardPlane(SliceOrientation::Coronal, {});
    EXPECT_EQ(orientationLetter(cor.u), 'L');
    EXPECT_EQ(orientationLetter(cor.v), 'S');
    // Normals are unit and orthogonal to both axes.
    for (const SlicePlane& p : {ax, sag, cor}) {
        EXPECT_NEAR(glm::length(p.normal()), 1.0, 1e-12);
        EXPECT_NEAR(glm::dot(p.normal(), p.u), 0.0, 1e-12);
    }
}

TEST(Reslice, TrueAspectForAnisotropicVoxels) {
    // 1.5 mm slices: a coronal reslice of a volume 20 slices deep spans 30 mm vertically, so at
    // 0.5 mm pixels the volume covers ~60 rows, not 20.
    ImageGeometry g;
    g.dims = {40, 40, 21};
    g.spacing = {0.5, 0.5, 1.5};
    g.origin = {-9.75, -9.75, -15.0};
    Image im(g, PixelType::Int16);
    for (auto& v : im.pixels<std::int16_t>()) v = 100;
    Slice s = reslice(im, standardPlane(SliceOrientation::Coronal, g.centre()), 40, 100, 0.5, 0.0);
    int rows = 0;
    for (int y = 0; y < s.height; ++y) rows += s.at(20, y) > 50 ? 1 : 0;
    EXPECT_NEAR(rows, 61, 2);
}

TEST(Reslice, RejectsBadOutputSizes) {
    ImageGeometry g;
    g.dims = {4, 4, 4};
    Image im(g, PixelType::UInt8);
    EXPECT_THROW(reslice(im, SlicePlane{}, 0, 10, 1.0, 0), Error);
    EXPECT_THROW(reslice(im, SlicePlane{}, 10, 10, 0.0, 0), Error);
}
