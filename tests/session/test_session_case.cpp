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

TEST(DefaultCaseBurrHole, EveryBurrGoesThroughBothTablesAtTheExamplePlansEntry) {
    ASSERT_FALSE(caseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest (its default_case fixture builds the case)";
    // The README's example plan (right frontal) on the shipped CT (0.957 × 0.957 × 1.5 mm voxels,
    // its slices oblique to the line), pushed straight in at 0.5 mm/s with every burr of the
    // catalogue: every burr stalled ~1.7 mm into the bone before round 2.
    const PatientCase c = PatientCase::open(caseDir());
    const Image ct = c.ct();
    const drill::BoneField pristine(ct);
    for (const drill::BurrSpec& spec : drill::standardBurrs()) {
        const char* name = spec.name.c_str();
        drill::BoneField bone = pristine;
        drill::PlungeOptions o;
        o.entry = {-40, -45, 62};
        o.target = {-18, 0, 12};
        o.speedMmS = 0.5;
        o.limitS = 60.0;
        const drill::BurrGeometry g = spec.geometry();
        const drill::PlungeResult r = drill::plungeBurr(bone, g, o);
        std::printf("%s: %s\n", name, r.summary().c_str());
        EXPECT_GT(r.innerMm - r.outerMm, 5.0) << "the skull along the example plan";
        ASSERT_TRUE(r.through) << name << ": " << r.summary();
        // At the hand's speed: the skull plus the 1 mm past it at 0.5 mm/s, with 10 s to spare,
        // asking at most 1.5 N of the hand (measured: 0.16-0.50 N).
        EXPECT_LT(r.throughS, (r.innerMm - r.outerMm + 1.0) / 0.5 + 10.0) << name;
        EXPECT_LT(r.maxForceN, 1.5) << name;
        // The cue: the outer table pushes back harder than the diploë under it.
        ASSERT_GE(r.layers.size(), 2u) << r.summary();
        EXPECT_TRUE(r.layers[0].cortical && !r.layers[1].cortical) << r.summary();
        EXPECT_GT(r.layers[0].meanForceN, 1.5 * r.layers[1].meanForceN) << name << ": " << r.summary();
        // The bone inside the volume the head swept, from the CT's own occupancy: the head (each
        // is turned about its axis, tip first along the line) at every tip position from the
        // start to where it stopped. Per lateral distance the head spans an interval of heights
        // above its tip, so a point is swept when its depth lies within the path minus that span.
        const glm::dvec3 dir = glm::normalize(o.target - o.entry);
        const glm::dvec3 u = glm::normalize(glm::cross(dir, glm::dvec3(0, 0, 1))), v = glm::cross(dir, u);
        const double rad = g.radius, h = 0.2, dz = 0.01;
        const double s0 = r.outerMm - 3.0, s1 = r.outerMm + r.samples.back().tipMm;
        const int nLat = int(std::ceil(rad / dz)) + 1;
        std::vector<double> zLo(std::size_t(nLat), 1e9), zHi(std::size_t(nLat), -1e9);
        for (int l = 0; l < nLat; ++l)
            for (double z = -0.5; z <= 4.0 * rad; z += dz)
                if (g.sdf({double(l) * dz, 0.0, z}) <= 0.0) {
                    zLo[std::size_t(l)] = std::min(zLo[std::size_t(l)], z);
                    zHi[std::size_t(l)] = std::max(zHi[std::size_t(l)], z);
                }
        double swept = 0.0, headTop = 0.0;
        for (double z : zHi) headTop = std::max(headTop, z);
        for (double a = -rad; a <= rad; a += h)
            for (double b = -rad; b <= rad; b += h) {
                const double lat = std::sqrt(a * a + b * b);
                const std::size_t l = std::size_t(std::lround(lat / dz));
                if (l >= zLo.size() || zLo[l] > zHi[l]) continue;
                for (double along = s0 - headTop; along <= s1 + 0.5; along += h) {
                    if (along < s0 - zHi[l] || along > s1 - zLo[l]) continue;
                    swept += double(pristine.sample(o.entry + a * u + b * v + along * dir)) * h * h * h;
                }
            }
        const double removed = pristine.boneVolume() - bone.boneVolume();
        // Nothing removed beyond the burr's reach: its radius plus the largest spacing (the cells
        // its shell points sit in) around the line.
        double beyond = 0.0;
        const glm::ivec3 d = bone.dims();
        for (int k = 0; k < d.z; ++k)
            for (int j = 0; j < d.y; ++j)
                for (int i = 0; i < d.x; ++i) {
                    const double lost = double(pristine.at(i, j, k)) - double(bone.at(i, j, k));
                    if (lost <= 0.0) continue;
                    const glm::dvec3 q = bone.toPatient(glm::dvec3(i, j, k)) - o.entry;
                    if (glm::length(q - glm::dot(q, dir) * dir) > rad + 1.5) beyond += lost * bone.voxelVolume();
                }
        std::printf("  removed %.1f mm3, bone in the swept volume %.1f mm3 (%+.1f %%), beyond its reach %.2f mm3\n", removed, swept,
                    100.0 * (removed / swept - 1.0), beyond);
        EXPECT_LT(beyond, 0.01 * swept) << name;
        // Within 5 % plus the partial voxels of the hole's wall, which weigh more the smaller the
        // burr against the 1.5 mm slices: 0.9·(1.5/d)². Measured: round 2 mm +41 % (its hole two
        // slices wide; cortical bone holds it longer, so the cells of its leading shell points are
        // ground down beside it), 3 mm +8.2 %, 4 mm +2.6 %, 6 mm +1.3 %, 8 mm +1.9 %; acorn 6 and
        // 8 mm +2.5 / +2.0 %; cylinder 3 and 5 mm +13.9 / +7.9 %. The analytic plates keep
        // 0.5·(voxel/d)².
        const double tol = 0.05 + 0.9 * (1.5 / spec.diameterMm) * (1.5 / spec.diameterMm);
        EXPECT_NEAR(removed, swept, tol * swept) << name;
    }
}
