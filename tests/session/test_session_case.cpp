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
