// SPDX-License-Identifier: GPL-2.0-or-later
// The brain model: masks and morphology, meshing with TetGen (synthetic shapes with analytic
// volumes), mesh files, registration on a synthetic pair with a known affine, and the default
// case's fit.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include <fstream>

#include <nlohmann/json.hpp>

#include "planning/brain/brain_model.h"
#include "planning/case/patient_case.h"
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

void expectGoodMesh(const TetMesh& m, const Image& mask, int target, double volumeTolerance, int expectedEuler,
                    double nearVoxels = 1.5) {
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
    // Volume coordinates map into the mask: every vertex is within `nearVoxels` of a mask voxel
    // (boundary vertices sit on the smoothed 0.5 surface, which at sharp concave edges lies up to
    // about a smoothing radius outside the staircase).
    ASSERT_EQ(m.volumeCoords.size(), m.vertexCount());
    const Image near = dilate(mask, nearVoxels * std::max({mask.geometry().spacing.x, mask.geometry().spacing.y, mask.geometry().spacing.z}));
    int outside = 0;
    for (const glm::vec3& vc : m.volumeCoords) {
        const glm::ivec3 q(glm::round(glm::dvec3(vc)));
        outside += near.geometry().containsIndex(q) && near.at(q.x, q.y, q.z) > 0 ? 0 : 1;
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

TEST(Meshing, CubeAndNonConvexShapeWithACavity) {
    // A cube (flat faces, sharp edges) and a C-shaped body with an internal spherical void: the
    // void is not meshed (TetGen regions outside the mask are dropped), so the boundary is two
    // closed surfaces (Euler characteristic 2 + 2) and the mesh volume is the shell's.
    const Image cube = shapeMask({50, 50, 50}, {1, 1, 1}, [](const glm::dvec3& p) {
        return std::abs(p.x) < 18 && std::abs(p.y) < 18 && std::abs(p.z) < 18;
    });
    const ImageGeometry gc = cube.geometry();
    const TetMesh mc = meshMask(cube, 20000, [&](const glm::dvec3& p) { return gc.patientToIndex(p); });
    // The smoothed surface rounds the cube's edges and corners: a few per cent of its volume.
    expectGoodMesh(mc, cube, 20000, 0.05, 2);

    const Image shell = shapeMask({90, 90, 90}, {1, 1, 1}, [](const glm::dvec3& p) {
        const bool body = glm::length(p) < 38 && !(p.x > 8 && std::abs(p.z) < 10); // a notch: non-convex
        const bool voidBall = glm::length(p - glm::dvec3(-12, 0, 0)) < 12;
        return body && !voidBall;
    });
    const ImageGeometry gs = shell.geometry();
    const TetMesh ms = meshMask(shell, 30000, [&](const glm::dvec3& p) { return gs.patientToIndex(p); });
    expectGoodMesh(ms, shell, 30000, 0.04, 4, 3.0); // the notch's right-angled inner edges
}

TEST(Meshing, SeveralComponentsKeepTheLargestAndSaySo) {
    const Image two = shapeMask({70, 50, 50}, {1, 1, 1}, [](const glm::dvec3& p) {
        return glm::length(p - glm::dvec3(-14, 0, 0)) < 15 || glm::length(p - glm::dvec3(22, 0, 0)) < 8;
    });
    const ImageGeometry g = two.geometry();
    int comps = 0;
    const TetMesh m = meshMask(two, 4000, [&](const glm::dvec3& p) { return g.patientToIndex(p); }, &comps);
    EXPECT_EQ(comps, 2);
    for (const glm::vec3& p : m.positions) EXPECT_LT(p.x, 4.0f) << "only the big ball";
}

TEST(Meshing, BadInputGivesClearErrors) {
    const Image empty = shapeMask({20, 20, 20}, {1, 1, 1}, [](const glm::dvec3&) { return false; });
    try {
        meshMask(empty, 1000, [](const glm::dvec3& p) { return p; });
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos);
    }
    // A surface that intersects itself: TetGen's rejection names the step.
    // Two closed tetrahedral surfaces that pass through each other.
    SurfaceMesh bowtie;
    bowtie.points = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}, {3, 3, 3}, {13, 3, 3}, {3, 13, 3}, {3, 3, 13}};
    bowtie.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {4, 6, 5}, {4, 5, 7}, {4, 7, 6}, {5, 6, 7}};
    try {
        tetrahedralizeSurface(bowtie, TetgenOptions{});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("TetGen rejected the surface"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("step"), std::string::npos) << e.what();
    }
}

TEST(MeshFiles, VtuAndTetgenRoundTripsAreExact) {
    const Image mask = sphereMask(20);
    const ImageGeometry g = mask.geometry();
    TetMesh m = meshMask(mask, 3000, [&](const glm::dvec3& p) { return g.patientToIndex(p); });
    for (std::size_t t = 0; t < m.tets.size(); ++t) m.labels[t] = std::uint8_t(t % 3);
    const std::string dir = test::scratchDir("meshfiles");
    writeVtu(m, dir + "/m.vtu");
    writeTetgenMesh(m, dir + "/m");
    for (const TetMesh& r : {readVtu(dir + "/m.vtu"), readTetgenMesh(dir + "/m")}) {
        ASSERT_EQ(r.positions.size(), m.positions.size());
        ASSERT_EQ(r.tets.size(), m.tets.size());
        for (std::size_t i = 0; i < m.positions.size(); ++i) {
            EXPECT_EQ(r.positions[i], m.positions[i]);
            EXPECT_EQ(r.volumeCoords[i], m.volumeCoords[i]);
        }
        for (std::size_t t = 0; t < m.tets.size(); ++t) {
            EXPECT_EQ(r.tets[t], m.tets[t]);
            EXPECT_EQ(r.labels[t], m.labels[t]);
        }
        EXPECT_EQ(r.boundaryFaces.size(), m.boundaryFaces.size());
    }
}

TEST(MeshFiles, BrokenFilesAreRejectedWithFileAndProblem) {
    const std::string dir = test::scratchDir("badmesh");
    test::writeFile(dir + "/a.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n");
    test::writeFile(dir + "/a.ele", "1 4 0\n0 0 1 3 2\n"); // negative orientation
    try {
        readTetgenMesh(dir + "/a");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("a.ele"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("negative"), std::string::npos) << e.what();
    }
    test::writeFile(dir + "/b.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n");
    test::writeFile(dir + "/b.ele", "1 4 0\n0 0 1 2 7\n"); // out of range
    try {
        readTetgenMesh(dir + "/b");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
    }
    test::writeFile(dir + "/c.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 2 0 0\n3 3 0 0\n");
    test::writeFile(dir + "/c.ele", "1 4 0\n0 0 1 2 3\n"); // zero volume
    EXPECT_THROW(readTetgenMesh(dir + "/c"), Error);
    test::writeFile(dir + "/bad.vtu", "<VTKFile type='UnstructuredGrid'><broken");
    EXPECT_THROW(readVtu(dir + "/bad.vtu"), Error);
    EXPECT_THROW(readVtu(dir + "/missing.vtu"), Error);
}

TEST(Registration, RecoversAKnownAffineOnASyntheticPair) {
    // An ellipsoidal "brain" with an off-centre bump (so orientation is defined), and the same
    // shape moved by a known affine as the "cavity" on another grid: the registration must find
    // the affine within 1 mm and 1°.
    auto brain = [](const glm::dvec3& p) {
        const glm::dvec3 q = p / glm::dvec3(32, 26, 22);
        return glm::dot(q, q) < 1.0 || glm::length(p - glm::dvec3(20, 12, 8)) < 10;
    };
    const Image mri = shapeMask({90, 80, 70}, {1, 1, 1}, brain);
    const double a = 6.0 * std::numbers::pi / 180.0;
    // ctToMri: CT point → MRI point. Rotation about z by 6°, scale 1.05, shift.
    glm::dmat4 truth(1.0);
    truth[0] = glm::dvec4(1.05 * std::cos(a), 1.05 * std::sin(a), 0, 0);
    truth[1] = glm::dvec4(-1.05 * std::sin(a), 1.05 * std::cos(a), 0, 0);
    truth[2] = glm::dvec4(0, 0, 1.05, 0);
    truth[3] = glm::dvec4(3.0, -4.0, 2.0, 1);
    ImageGeometry cg;
    cg.dims = {84, 76, 60};
    cg.spacing = {1.1, 1.1, 1.5};
    cg.origin = -0.5 * glm::dvec3(cg.dims - 1) * cg.spacing;
    const Image cavity = brainMaskInCt(mri, cg, truth);
    // Intensity images: the masks themselves scaled (CT ~ 40 HU brain, MRI ~ 100).
    Image ct(cg, PixelType::Float32), mr(mri.geometry(), PixelType::Float32);
    for (std::size_t i = 0; i < ct.pixels<float>().size(); ++i) ct.pixels<float>()[i] = 40.0f * cavity.pixels<std::uint8_t>()[i];
    for (std::size_t i = 0; i < mr.pixels<float>().size(); ++i) mr.pixels<float>()[i] = 100.0f * mri.pixels<std::uint8_t>()[i];
    RegistrationOptions opt;
    opt.refineWithMutualInformation = false;
    const RegistrationResult r = registerMriToCt(ct, cavity, mr, mri, opt);
    double maxErr = 0;
    for (const glm::dvec3& p : {glm::dvec3(0), glm::dvec3(25, 0, 0), glm::dvec3(0, 20, 0), glm::dvec3(0, 0, 18), glm::dvec3(-20, -15, 10)}) {
        const glm::dvec3 e = glm::dvec3(r.ctToMri * glm::dvec4(p, 1)) - glm::dvec3(truth * glm::dvec4(p, 1));
        maxErr = std::max(maxErr, glm::length(e));
    }
    EXPECT_LT(maxErr, 1.0) << r.log;
    // Rotation angle of the recovered linear part (after removing the scale).
    const glm::dmat3 L(r.ctToMri);
    const double s = std::cbrt(glm::determinant(L));
    const double angle = std::atan2(L[0][1] / s, L[0][0] / s);
    EXPECT_NEAR(angle * 180 / std::numbers::pi, 6.0, 1.0);
    EXPECT_GT(r.final.dice, 0.97);
    // The transform file round trip.
    const std::string dir = test::scratchDir("tfm");
    writeTransform(r.ctToMri, dir + "/t.tfm");
    const glm::dmat4 back = readTransform(dir + "/t.tfm");
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[c][k], r.ctToMri[c][k], 1e-9);
}

TEST(BrainModel, DefaultCaseMeetsItsFitTargetsAndHasItsMesh) {
    // Built by the ctest fixture (trephine case build --default).
    const std::string dir = test::defaultCaseDir();
    ASSERT_TRUE(std::filesystem::exists(dir + "/brain.vtu")) << "the default case carries its brain mesh";
    std::ifstream f(dir + "/case.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    ASSERT_TRUE(j.contains("brain"));
    EXPECT_GE(j["brain"]["fit_inside"].get<double>(), 0.97);
    EXPECT_GE(j["brain"]["fit_dice"].get<double>(), 0.85);
    const TetMesh m = readVtu(dir + "/brain.vtu");
    EXPECT_NEAR(double(m.tetCount()), 50000, 0.15 * 50000);
    const MeshQuality q = meshQuality(m);
    EXPECT_TRUE(q.boundaryManifold);
    EXPECT_GT(q.minVolume, 0);
    // Mesh volume vs the brain mask in CT space.
    PatientCase c = PatientCase::open(dir);
    const Image brainCt = readImage(dir + "/brain_mask_ct.nrrd").image;
    EXPECT_NEAR(m.totalVolume(), volumeMm3(largestComponent(brainCt)), 0.03 * volumeMm3(brainCt));
    // Volume coordinates land in the MRI's brain mask: within 4 mm of it. A 50k-tet brain has
    // ~6 mm elements, so its surface bridges the sulci; its vertices lie on that smoothed surface.
    const Image near = dilate(c.brainMask(), 4.0);
    int outside = 0;
    for (const glm::vec3& vc : m.volumeCoords) {
        const glm::ivec3 q(glm::round(glm::dvec3(vc)));
        outside += near.geometry().containsIndex(q) && near.at(q.x, q.y, q.z) > 0 ? 0 : 1;
    }
    EXPECT_LE(outside, int(m.vertexCount() / 1000)) << "at most 0.1 % of the vertices";
    // The transform file reads back.
    EXPECT_NO_THROW(readTransform(dir + "/mri_to_ct.tfm"));
}

TEST(Registration, SamePatientRigidWithMutualInformation) {
    // Same patient: the "CT" and the "MRI" show one head with different contrasts (a bright
    // skull ring in one, a bright brain in the other), moved by a known rigid transform.
    auto head = [](const glm::dvec3& p, bool ct) -> float {
        const glm::dvec3 q = p / glm::dvec3(34, 28, 24);
        const double r = glm::length(q);
        const bool bump = glm::length(p - glm::dvec3(18, 14, 6)) < 8;
        if (r < 0.85 || bump) return ct ? 40.0f : 120.0f;
        if (r < 1.0) return ct ? 1000.0f : 20.0f;
        return ct ? -1000.0f : 0.0f;
    };
    const double a = 5.0 * std::numbers::pi / 180.0;
    glm::dmat4 truth(1.0); // CT → MRI: rotation about x by 5°, shift
    truth[1] = glm::dvec4(0, std::cos(a), std::sin(a), 0);
    truth[2] = glm::dvec4(0, -std::sin(a), std::cos(a), 0);
    truth[3] = glm::dvec4(2.0, -3.0, 1.5, 1);
    ImageGeometry mg;
    mg.dims = {90, 80, 70};
    mg.origin = -0.5 * glm::dvec3(mg.dims - 1);
    Image mri(mg, PixelType::Float32), mask(mg, PixelType::UInt8, Modality::Mask);
    for (int z = 0; z < mg.dims.z; ++z)
        for (int y = 0; y < mg.dims.y; ++y)
            for (int x = 0; x < mg.dims.x; ++x) {
                const glm::dvec3 p = mg.indexToPatient({x, y, z});
                mri.pixels<float>()[mg.linearIndex(x, y, z)] = head(p, false);
                mask.pixels<std::uint8_t>()[mg.linearIndex(x, y, z)] = head(p, false) > 100;
            }
    ImageGeometry cg;
    cg.dims = {80, 72, 56};
    cg.spacing = {1.1, 1.1, 1.4};
    cg.origin = -0.5 * glm::dvec3(cg.dims - 1) * cg.spacing;
    Image ct(cg, PixelType::Float32);
    for (int z = 0; z < cg.dims.z; ++z)
        for (int y = 0; y < cg.dims.y; ++y)
            for (int x = 0; x < cg.dims.x; ++x) {
                const glm::dvec3 p = glm::dvec3(truth * glm::dvec4(cg.indexToPatient({x, y, z}), 1.0));
                ct.pixels<float>()[cg.linearIndex(x, y, z)] = head(p, true);
            }
    const Image cavity = brainMaskInCt(mask, cg, truth);
    RegistrationOptions opt;
    opt.samePatient = true;
    const RegistrationResult r = registerMriToCt(ct, cavity, mri, mask, opt);
    // Run again: the very same transform, to the last bit (a case must not depend on threads).
    const RegistrationResult again = registerMriToCt(ct, cavity, mri, mask, opt);
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) EXPECT_EQ(r.ctToMri[c][k], again.ctToMri[c][k]) << "column " << c << " row " << k;
    double maxErr = 0;
    for (const glm::dvec3& p : {glm::dvec3(0), glm::dvec3(25, 0, 0), glm::dvec3(0, 20, 0), glm::dvec3(0, 0, 18)})
        maxErr = std::max(maxErr, glm::length(glm::dvec3(r.ctToMri * glm::dvec4(p, 1)) - glm::dvec3(truth * glm::dvec4(p, 1))));
    EXPECT_LT(maxErr, 1.0) << r.log;
    EXPECT_GT(r.final.dice, 0.95) << r.log;
}
