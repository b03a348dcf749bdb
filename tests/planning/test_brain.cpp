// SPDX-License-Identifier: GPL-2.0-or-later
// The brain model: masks and morphology, meshing with TetGen (synthetic shapes with analytic
// volumes), mesh files, registration on a synthetic pair with a known affine, and the default
// case's fit.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "planning/brain/brain_model.h"
#include "planning/brain/surface.h"
#include "simulation/mesh/mesh_io.h"
#include "tests/support/test_data.h"

using namespace trephine;
using namespace trephine::brain;

namespace {

/// A mask from an implicit shape sampled at voxel centres (1 mm grid unless told).
Image shapeMask(glm::ivec3 dims, glm::dvec3 spacing, const std::function<bool(const glm::dvec3&)>& in) {
    ImageGeometry g;
    g.dims = dims;
    g.spacing = spacing;
    g.origin = -0.5 * glm::dvec3(dims - 1) * spacing;
    Image m(g, PixelType::UInt8, Modality::Mask);
    auto px = m.pixels<std::uint8_t>();
    for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) px[g.linearIndex(x, y, z)] = in(g.indexToPatient({x, y, z}));
    return m;
}

Image sphereMask(double r) {
    return shapeMask({80, 80, 80}, {1, 1, 1}, [r](const glm::dvec3& p) { return glm::length(p) <= r; });
}

void expectGoodMesh(const TetMesh& m, const Image& mask, int target, double volumeTolerance, int expectedEuler) {
    const MeshQuality q = meshQuality(m);
    EXPECT_GT(q.minVolume, 0.0) << "every tet positive";
    EXPECT_TRUE(q.boundaryManifold);
    EXPECT_EQ(q.eulerCharacteristic, expectedEuler);
    EXPECT_NEAR(double(m.tetCount()), target, 0.15 * target) << "element count within ±15 %";
    EXPECT_NEAR(m.totalVolume(), volumeMm3(mask), volumeTolerance * volumeMm3(mask)) << "mesh volume vs mask volume";
    // Neighbour table symmetric.
    for (std::size_t t = 0; t < m.tets.size(); ++t)
        for (int f = 0; f < 4; ++f) {
            const int n = m.neighbours[t][f];
            if (n < 0) continue;
            const glm::ivec4 nb = m.neighbours[std::size_t(n)];
            ASSERT_TRUE(nb.x == int(t) || nb.y == int(t) || nb.z == int(t) || nb.w == int(t));
        }
    // Volume coordinates map into the mask: every vertex lies in a voxel cell with a mask voxel at
    // one of its corners (boundary vertices sit on the smoothed 0.5 surface, within a voxel of
    // the staircase).
    ASSERT_EQ(m.volumeCoords.size(), m.vertexCount());
    int outside = 0;
    for (const glm::vec3& vc : m.volumeCoords) {
        const glm::ivec3 c(glm::floor(glm::dvec3(vc)));
        bool any = false;
        for (int k = 0; k < 8; ++k) {
            const glm::ivec3 q = c + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
            any |= mask.geometry().containsIndex(q) && mask.at(q.x, q.y, q.z) > 0;
        }
        outside += any ? 0 : 1;
    }
    EXPECT_EQ(outside, 0) << "vertices whose volume coordinate falls outside the mask";
}

} // namespace

TEST(Masks, MorphologyUsesMillimetres) {
    // A single voxel dilated by 3 mm on a 1 × 1 × 1.5 mm grid: a ball, fewer slices than columns.
    ImageGeometry g;
    g.dims = {21, 21, 21};
    g.spacing = {1, 1, 1.5};
    Image m(g, PixelType::UInt8, Modality::Mask);
    m.pixels<std::uint8_t>()[g.linearIndex(10, 10, 10)] = 1;
    const Image d = dilate(m, 3.0);
    EXPECT_EQ(d.at(13, 10, 10), 1);
    EXPECT_EQ(d.at(14, 10, 10), 0);
    EXPECT_EQ(d.at(10, 10, 12), 1); // 3 mm
    EXPECT_EQ(d.at(10, 10, 13), 0); // 4.5 mm
    const Image e = erode(d, 3.0);
    EXPECT_EQ(count(e), 1u);
    // Closing seals a 2-voxel gap in a wall, opening removes a thin strand.
    const Image hollow = shapeMask({40, 40, 40}, {1, 1, 1}, [](const glm::dvec3& p) {
        const double r = glm::length(p);
        return r > 12 && r < 15 && !(std::abs(p.x) < 1 && std::abs(p.y) < 1 && p.z > 0);
    });
    EXPECT_LT(count(fillHoles(hollow)), count(fillHoles(closing(hollow, 2.0))));
    int parts = 0;
    largestComponent(hollow, &parts);
    EXPECT_EQ(parts, 1);
}

TEST(Masks, OverlapFigures) {
    const Image a = sphereMask(20), b = sphereMask(25);
    const Overlap o = overlap(a, b);
    EXPECT_DOUBLE_EQ(o.inside, 1.0);
    EXPECT_NEAR(o.dice, 2.0 * std::pow(20, 3) / (std::pow(20, 3) + std::pow(25, 3)), 0.02);
}

TEST(Meshing, SphereMeetsCountVolumeAndTopology) {
    const Image mask = sphereMask(30);
    const ImageGeometry g = mask.geometry();
    int comps = 0;
    const TetMesh m = meshMask(mask, 20000, [&](const glm::dvec3& p) { return g.patientToIndex(p); }, &comps);
    EXPECT_EQ(comps, 1);
    expectGoodMesh(m, mask, 20000, 0.03, 2);
}
