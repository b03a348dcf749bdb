// SPDX-License-Identifier: GPL-2.0-or-later
// Touching the default case's brain (brain.vtu, Colin27 MRI registered into the CT): a scripted
// push, and what the tetrahedral ray caster shows of it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "planning/brain/mesh_vtu.h"
#include "planning/case/patient_case.h"
#include "simulation/brain/brain_sim.h"
#include "tests/simulation/contact_reference.h"
#include "tests/support/test_data.h"
#include "viewer/tetray/tetray.h"

using namespace trephine;
using namespace trephine::brainsim;

namespace {

std::string caseDir() { return trephine::test::defaultCaseDir(); }

struct Fixture {
    TetMesh brain;
    glm::dvec3 top{0.0}; ///< the brain's highest vertex: where the tool goes in (a vertex exactly)
};

const Fixture& fixture() {
    static const Fixture f = [] {
        Fixture x;
        x.brain = brain::readVtu((std::filesystem::path(caseDir()) / "brain.vtu").string());
        for (const glm::vec3& p : x.brain.positions)
            if (p.z > x.top.z || x.top == glm::dvec3(0.0)) x.top = glm::dvec3(p);
        return x;
    }();
    return f;
}

BrainParams params() {
    BrainParams p;
    p.preferGpu = false;
    return p;
}

ToolSphere tool(double depth) { return {fixture().top + glm::dvec3(0, 0, 3.0 - depth), 3.0, true}; }

} // namespace

TEST(DefaultBrain, AScriptedPushDentsOnlyTheContactRegionWithoutInversionAndLetsGo) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    const Fixture& f = fixture();
    BrainSimulator s(f.brain, f.top, params());
    const Region& r = s.region();
    EXPECT_GT(s.dynamicElements(), 500);
    EXPECT_LT(s.dynamicElements(), s.brainElements() / 4); // the region, not the brain
    std::vector<double> forceAt;
    for (int k = 1; k <= 900; ++k) { // 6 mm over 0.6 s, held 0.3 s
        const double depth = std::min(6.0, 6.0 * k / 600.0);
        s.setTool(tool(depth));
        ASSERT_TRUE(s.advance(1e-3)) << s.failure();
        if (k == 200 || k == 400 || k == 600) forceAt.push_back(s.status().force.z);
    }
    ASSERT_EQ(forceAt.size(), 3u);
    // The reaction pushes the tool out (+z, up) and grows with depth.
    EXPECT_GT(forceAt[0], 0.0);
    EXPECT_GT(forceAt[1], forceAt[0]);
    EXPECT_GT(forceAt[2], forceAt[1]);
    EXPECT_LT(forceAt[2], 3.0) << "a 6 mm dent of a 2 kPa brain is a soft push";
    std::vector<glm::vec3> pos;
    s.positions(pos);
    // The contact region moved; the held nodes and everything outside the region did not.
    double nearMove = 0;
    for (std::size_t v = 0; v < pos.size(); ++v)
        if (glm::length(glm::dvec3(f.brain.positions[v]) - f.top) < 6.0) nearMove = std::max(nearMove, double(glm::length(pos[v] - f.brain.positions[v])));
    EXPECT_GT(nearMove, 4.0);
    std::vector<char> inRegion(pos.size(), 0);
    for (int v : r.toFull) inRegion[std::size_t(v)] = 1;
    for (int v : r.fixed) EXPECT_EQ(pos[std::size_t(r.toFull[std::size_t(v)])], f.brain.positions[std::size_t(r.toFull[std::size_t(v)])]);
    for (std::size_t v = 0; v < pos.size(); ++v)
        if (!inRegion[v]) ASSERT_EQ(pos[v], f.brain.positions[v]) << "vertex " << v << " outside the region moved";
    const auto [minJ, inverted] = s.solver().inversionReport();
    EXPECT_EQ(inverted, 0);
    EXPECT_GT(minJ, 0.1f);
    // Let go: no force at once, and the dent comes back out.
    for (int k = 0; k < 600; ++k) {
        s.setTool({f.top + glm::dvec3(0, 0, 30.0), 3.0, true});
        ASSERT_TRUE(s.advance(1e-3)) << s.failure();
        if (k == 0) EXPECT_EQ(glm::length(s.status().force), 0.0);
    }
    EXPECT_LT(s.status().maxDisplacementMm, 0.5);
}

TEST(DefaultBrain, TheRayCastersPictureIsTheRestPictureUntilTouchedAndThenChangesOnlyAroundTheContact) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    const Fixture& f = fixture();
    const Image mri = PatientCase::open(caseDir()).mri();
    std::vector<float> vox(std::size_t(mri.geometry().voxelCount()));
    std::visit([&](const auto& v) { for (std::size_t i = 0; i < vox.size(); ++i) vox[i] = float(v[i]); }, mri.buffer());
    auto ren = tetray::makeCpuRenderer();
    ren->setMesh(tetray::prepareMesh(f.brain));
    ren->setVolume(vox, mri.geometry().dims);
    tetray::TransferFunction tf;
    tf.points = {{0.0f, {0, 0, 0}, 0.0f}, {45.0f, {0.55f, 0.25f, 0.25f}, 0.0f}, {110.0f, {0.92f, 0.7f, 0.62f}, 0.25f}, {255.0f, {1, 0.97f, 0.92f}, 0.6f}};
    ren->setTransferFunction(tf);
    // From above and a little in front, at the contact.
    const glm::vec3 c(f.top);
    const int W = 160, H = 120;
    const tetray::Camera cam = tetray::lookAt(c + glm::vec3(0, -60, 120), c, glm::vec3(0, 1, 0), 40.0f, W, H);
    tetray::Params p;
    p.mode = tetray::Mode::Fvr;
    p.step = 0.5f;
    p.jitter = 0.0f;
    tetray::Image rest, still, touched;
    ren->render(cam, p, rest);
    BrainSimulator s(f.brain, f.top, params());
    for (int k = 0; k < 50; ++k) ASSERT_TRUE(s.advance(1e-3)); // nothing touches
    std::vector<glm::vec3> pos;
    s.positions(pos);
    ren->setPositions(pos);
    ren->render(cam, p, still);
    ASSERT_EQ(still.rgba.size(), rest.rgba.size());
    double worstStill = 0;
    for (std::size_t i = 0; i < rest.rgba.size(); ++i) worstStill = std::max(worstStill, double(glm::length(still.rgba[i] - rest.rgba[i])));
    EXPECT_EQ(worstStill, 0.0) << "the untouched brain must render exactly as at rest";
    for (int k = 1; k <= 700; ++k) {
        s.setTool(tool(std::min(6.0, 6.0 * k / 600.0)));
        ASSERT_TRUE(s.advance(1e-3)) << s.failure();
    }
    s.positions(pos);
    ren->setPositions(pos);
    ren->render(cam, p, touched);
    // Where the contact projects; every changed pixel lies within the region's projection around it.
    const glm::vec3 d = glm::normalize(c - cam.eye);
    const float dist = glm::length(c - cam.eye);
    const float pixelsPerMm = float(H) / (2.0f * dist * std::tan(glm::radians(20.0f)));
    int changed = 0;
    double farthest = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::size_t i = std::size_t(y) * W + std::size_t(x);
            if (glm::length(touched.rgba[i] - rest.rgba[i]) < 0.02f) continue;
            ++changed;
            const glm::vec3 ray = tetray::pixelRay(cam, x + 0.5f, y + 0.5f);
            const float angle = std::acos(std::clamp(glm::dot(ray, d), -1.0f, 1.0f));
            farthest = std::max(farthest, double(angle * dist));
        }
    EXPECT_GT(changed, 20) << "the dent shows";
    // 35 mm: the dynamic region's radius; nothing beyond it can move.
    EXPECT_LT(farthest, 35.0 + 2.0 / pixelsPerMm) << changed << " changed pixels, the farthest " << farthest << " mm from the contact";
}

TEST(DefaultBrain, TheBackendsContactIsTheHostContactOnTheDefaultBrain) {
    // As BrainContact.TheBackendsContactIsTheHostContact… on the slab, on the default brain's
    // 35 mm region (CPU backend): the 3 mm tool onto the brain's highest vertex, 6 mm in.
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    const Fixture& f = fixture();
    BrainSimulator s(f.brain, f.top, params());
    test::expectAgreement(test::compareWithReference(s, test::scriptedPush(f.top, 3.0, 6.0, 120)), "default brain, 35 mm region");
}
