// SPDX-License-Identifier: GPL-2.0-or-later
// The session on the default case (the real CT, its brain mask and brain model), no display: the
// demonstration craniotomy and a 6 mm press on the brain, replayed by the session every caller
// runs; and the case's files as the session reads them.
#include <gtest/gtest.h>

#include <filesystem>

#include "app/simulation.h"
#include "planning/case/patient_case.h"
#include "simulation/common/error.h"
#include "tests/support/test_data.h"

using namespace trephine;

namespace {
std::string caseDir() { return trephine::test::defaultCaseDir(); }
} // namespace

TEST(DefaultCaseSession, DrillLiftTheFlapPressTheBrainAndReport) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    // No plan in the case: the session starts at the top of the head and says so.
    const app::CraniotomySetup s = app::loadCraniotomySetup(caseDir(), "");
    EXPECT_NE(s.note.find("top of the head"), std::string::npos) << s.note;
    ASSERT_TRUE(s.brainMask && s.cavity);
    EXPECT_GT(session::skullThicknessMm(s), 3.0);
    const drill::Trajectory t = session::flapTrajectory(s, drill::standardBurr(drill::kDefaultBurr), 20.0, true);
    session::SessionOptions o;
    o.brainParams.preferGpu = false;
    o.brainParams.threads = 1;
    std::vector<std::string> log;
    o.log = [&](const std::string& m) { log.push_back(m); };
    const auto ses = app::makeCaseSession(s, o);
    std::vector<drill::FlapResult> flaps;
    const drill::SessionReport r = ses->replay(t, {}, &flaps);
    EXPECT_TRUE(r.flapLifted) << r.text();
    EXPECT_GT(r.flapMm3, 1000.0) << r.text();
    ASSERT_TRUE(ses->brainActive()) << ses->brainMessage();
    ASSERT_FALSE(log.empty());
    EXPECT_NE(log.front().find("open to touch"), std::string::npos) << log.front();
    EXPECT_TRUE(r.brainSimulated) << r.text();
    EXPECT_GT(r.brainPeakForceN, 0.05) << r.text();
    EXPECT_GT(r.brainMaxDisplacementMm, 2.0) << r.text();
    EXPECT_GT(r.femDynamicElements, 500);
    EXPECT_LT(r.femDynamicElements, r.femBrainElements / 4) << "the region near the opening, not the whole brain";
    EXPECT_NE(r.toJson().find("\"brain\": {\"simulated\": true"), std::string::npos);
    // The drilled CT the renderer shows: bone gone under the flap's centre.
    ses->takeBoneChanges();
    EXPECT_LT(ses->drilledCt().samplePatient(s.entry - s.outward * 2.0, -1000.0), 400.0);
}

TEST(DefaultCaseSession, TheCaseNamesItsFilesAndAMissingOneIsAClearError) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest";
    const PatientCase c = PatientCase::open(caseDir());
    ASSERT_TRUE(c.hasBrainModel());
    for (const std::string& p : {c.brainMeshPath(), c.brainMaskCtPath(), c.cavityPath(), c.transformPath()})
        EXPECT_TRUE(std::filesystem::exists(p)) << p;
    EXPECT_EQ(std::filesystem::path(c.planPath()).filename(), "plan.json");
    // A copy without its mesh: the accessor names the file and what to run; the session's
    // loader is empty (the brain stays still) instead of failing at the flap.
    const std::string dir = trephine::test::scratchDir("case-without-mesh");
    std::filesystem::copy(caseDir(), dir, std::filesystem::copy_options::recursive | std::filesystem::copy_options::overwrite_existing);
    std::filesystem::remove(std::filesystem::path(dir) / "brain.vtu");
    const PatientCase broken = PatientCase::open(dir);
    EXPECT_FALSE(broken.hasBrainModel());
    const std::string e = trephine::test::errorOf([&] { broken.brainMeshPath(); });
    EXPECT_NE(e.find("brain.vtu"), std::string::npos) << e;
    EXPECT_NE(e.find("case register"), std::string::npos) << e;
    EXPECT_FALSE(app::caseBrainLoader(dir));
}

#include "simulation/drill/burrs.h"
#include "simulation/drill/plunge.h"

TEST(DefaultCaseBurrHole, EveryRoundBurrGoesThroughBothTablesAtTheExamplePlansEntry) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    // The README's example plan (right frontal) on the shipped CT (0.957 × 0.957 × 1.5 mm voxels),
    // pushed straight in at 0.5 mm/s: every burr stalled ~1.7 mm into the bone before round 2.
    const PatientCase c = PatientCase::open(caseDir());
    const Image ct = c.ct();
    for (const char* name : {"Round 2 mm", "Round 4 mm", "Round 6 mm", "Round 8 mm"}) {
        const drill::BurrSpec* spec = nullptr;
        for (const drill::BurrSpec& b : drill::standardBurrs())
            if (b.name == name) spec = &b;
        ASSERT_TRUE(spec) << name;
        drill::BoneField bone(ct);
        const drill::BoneField original = bone;
        drill::PlungeOptions o;
        o.entry = {-40, -45, 62};
        o.target = {-18, 0, 12};
        o.speedMmS = 0.5;
        o.limitS = 60.0;
        const drill::PlungeResult r = drill::plungeBurr(bone, spec->geometry(), o);
        std::printf("%s: %s\n", name, r.summary().c_str());
        EXPECT_GT(r.innerMm - r.outerMm, 5.0) << "the skull along the example plan";
        ASSERT_TRUE(r.through) << name << ": " << r.summary();
        // At the hand's speed: the skull plus the 1 mm past it at 0.5 mm/s, with 10 s to spare.
        EXPECT_LT(r.throughS, (r.innerMm - r.outerMm + 1.0) / 0.5 + 10.0) << name;
        // The bone inside the cylinder the burr swept (its radius around the line, from the outer
        // table to where it stopped), from the CT's own occupancy: what was removed.
        const glm::dvec3 dir = glm::normalize(o.target - o.entry);
        glm::dvec3 u = glm::normalize(glm::cross(dir, glm::dvec3(0, 0, 1))), v = glm::cross(dir, u);
        const double rad = 0.5 * spec->diameterMm, h = 0.2, end = r.samples.back().tipMm;
        double swept = 0.0;
        for (double a = -rad; a <= rad; a += h)
            for (double b = -rad; b <= rad; b += h) {
                if (a * a + b * b > rad * rad) continue;
                for (double z = r.outerMm - 1.0; z <= r.outerMm + end + rad; z += h) {
                    const glm::dvec3 p = o.entry + a * u + b * v + z * dir;
                    // inside the swept capsule: the cylinder plus the round tip at the end
                    const double below = z - (r.outerMm + end - rad);
                    if (below > 0 && a * a + b * b + below * below > rad * rad) continue;
                    swept += double(original.sample(p)) * h * h * h;
                }
            }
        const double removed = original.boneVolume() - bone.boneVolume();
        // Nothing removed beyond the burr's reach: its radius plus the largest spacing (the cells
        // its shell points sit in) around the line.
        double beyond = 0.0;
        const glm::ivec3 d = bone.dims();
        for (int k = 0; k < d.z; ++k)
            for (int j = 0; j < d.y; ++j)
                for (int i = 0; i < d.x; ++i) {
                    const double lost = double(original.at(i, j, k)) - double(bone.at(i, j, k));
                    if (lost <= 0.0) continue;
                    const glm::dvec3 q = bone.toPatient(glm::dvec3(i, j, k)) - o.entry;
                    if (glm::length(q - glm::dot(q, dir) * dir) > rad + 1.5) beyond += lost * bone.voxelVolume();
                }
        std::printf("  removed %.1f mm3, bone in the swept volume %.1f mm3 (%+.1f %%), beyond its reach %.2f mm3\n", removed, swept,
                    100.0 * (removed / swept - 1.0), beyond);
        EXPECT_LT(beyond, 0.01 * swept) << name;
        // Within 5 % plus the partial voxels of the hole's wall, which weigh more the smaller the
        // burr against the 1.5 mm slices: 0.9·(1.5/d)². Measured: 2 mm +48 % (its hole two slices
        // wide; cortical bone holds it longer, so the cells of its leading shell points are ground
        // down beside it: +33 % where cortical bone cuts as fast as cancellous), 4 mm +3.3 %,
        // 6 mm +2.0 %. The analytic plates keep 0.5·(voxel/d)².
        const double tol = 0.05 + 0.9 * (1.5 / spec->diameterMm) * (1.5 / spec->diameterMm);
        EXPECT_NEAR(removed, swept, tol * swept) << name;
    }
}

