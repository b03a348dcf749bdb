// SPDX-License-Identifier: GPL-2.0-or-later
// Distance maps: exact against brute force on anisotropic grids, a ball's signed distance against
// the analytic one, the extremes (empty and full masks, a single voxel, a 1-voxel-thick grid).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "simulation/image/distance_map.h"

using namespace trephine;

namespace {
ImageGeometry grid(glm::ivec3 dims, glm::dvec3 spacing) {
    ImageGeometry g;
    g.dims = dims;
    g.spacing = spacing;
    g.origin = glm::dvec3(-3.0, 1.0, 2.0);
    return g;
}
} // namespace

TEST(DistanceMap, SquaredDistancesAreExactAgainstBruteForceOnAnisotropicGrids) {
    std::mt19937 rng(7);
    for (const glm::dvec3 sp : {glm::dvec3(1.0), glm::dvec3(0.5, 0.5, 1.5), glm::dvec3(0.957, 0.3, 2.0)}) {
        const ImageGeometry g = grid({13, 9, 7}, sp);
        std::vector<std::uint8_t> seed(g.voxelCount(), 0);
        std::bernoulli_distribution pick(0.03);
        for (auto& s : seed) s = pick(rng);
        seed[5] = 1;
        const std::vector<float> d2 = squaredDistanceToSeedsMm2(g, seed);
        double worst = 0.0;
        for (int k = 0; k < g.dims.z; ++k)
            for (int j = 0; j < g.dims.y; ++j)
                for (int i = 0; i < g.dims.x; ++i) {
                    double best = 1e300;
                    for (int c = 0; c < g.dims.z; ++c)
                        for (int b = 0; b < g.dims.y; ++b)
                            for (int a = 0; a < g.dims.x; ++a)
                                if (seed[g.linearIndex(a, b, c)]) {
                                    const glm::dvec3 dd = glm::dvec3(i - a, j - b, k - c) * sp;
                                    best = std::min(best, glm::dot(dd, dd));
                                }
                    worst = std::max(worst, std::abs(best - double(d2[g.linearIndex(i, j, k)])) / std::max(1.0, best));
                }
        EXPECT_LT(worst, 1e-5) << sp.x << " " << sp.y << " " << sp.z;
    }
}

TEST(DistanceMap, ABallsSignedDistanceIsTheAnalyticOneWithinAVoxel) {
    const glm::dvec3 sp(0.5, 0.5, 1.5);
    ImageGeometry g = grid({60, 60, 24}, sp);
    // An oblique grid: distances do not depend on the direction matrix.
    g.direction = glm::dmat3(glm::dvec3(0.8, 0.6, 0), glm::dvec3(-0.6, 0.8, 0), glm::dvec3(0, 0, 1));
    const glm::dvec3 c = g.indexToPatient(glm::dvec3(29.3, 30.1, 11.6));
    const double r = 8.0;
    std::vector<std::uint8_t> m(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) m[g.linearIndex(i, j, k)] = glm::length(g.indexToPatient(glm::dvec3(i, j, k)) - c) <= r;
    const Image mask(g, std::move(m), Modality::Mask);
    double lastProgress = -1.0;
    const Image sdf = signedDistanceMm(mask, [](double v) { return v > 0.5; }, [&](double p) {
        EXPECT_GE(p, lastProgress);
        lastProgress = p;
    });
    EXPECT_DOUBLE_EQ(lastProgress, 1.0);
    ASSERT_EQ(sdf.pixelType(), PixelType::Float32);
    double worst = 0.0, sum = 0.0;
    int negative = 0, positive = 0;
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const double exact = glm::length(g.indexToPatient(glm::dvec3(i, j, k)) - c) - r;
                const double v = sdf.at(i, j, k);
                worst = std::max(worst, std::abs(v - exact));
                sum += std::abs(v - exact);
                (v < 0 ? negative : positive)++;
                if (exact < -1.0) EXPECT_LT(v, 0.0);
                if (exact > 1.0) EXPECT_GT(v, 0.0);
            }
    // Within a voxel (the largest spacing): the nearest centre of the other class lies up to a
    // slice away from the sphere's nearest point; on average a fraction of the smallest spacing.
    const double mean = sum / double(g.voxelCount());
    std::printf("ball on 0.5 x 0.5 x 1.5 mm: worst %.3f mm, mean %.3f mm\n", worst, mean);
    EXPECT_LT(worst, 1.5);
    EXPECT_LT(mean, 0.25);
    EXPECT_GT(negative, 0);
    EXPECT_GT(positive, 0);
}

TEST(DistanceMap, EmptyFullAndSingleVoxelMasks) {
    const ImageGeometry g = grid({5, 4, 1}, glm::dvec3(1.0, 2.0, 3.0)); // one slice thick
    const auto inside = [](double v) { return v > 0.5; };
    const Image none(g, std::vector<std::uint8_t>(g.voxelCount(), 0));
    const Image all(g, std::vector<std::uint8_t>(g.voxelCount(), 1));
    EXPECT_GT(signedDistanceMm(none, inside).at(2, 2, 0), 1e30);
    EXPECT_LT(signedDistanceMm(all, inside).at(2, 2, 0), -1e30);
    std::vector<std::uint8_t> one(g.voxelCount(), 0);
    one[g.linearIndex(1, 1, 0)] = 1;
    const Image s = signedDistanceMm(Image(g, std::move(one)), inside);
    EXPECT_FLOAT_EQ(float(s.at(1, 1, 0)), -0.5f);       // 1 mm to the nearest outside centre, less half a spacing
    EXPECT_FLOAT_EQ(float(s.at(4, 1, 0)), 3.0f - 0.5f);  // along x
    EXPECT_FLOAT_EQ(float(s.at(1, 3, 0)), 4.0f - 0.5f);  // along y, 2 mm per voxel
    EXPECT_NEAR(s.at(4, 3, 0), std::sqrt(9.0 + 16.0) - 0.5, 1e-5);
}
