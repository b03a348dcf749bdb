// SPDX-License-Identifier: GPL-2.0-or-later
// The patient case folder: building, reusing, loading, and never leaving half a case.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "planning/case/patient_case.h"
#include "tests/support/test_data.h"

using namespace trephine;
using namespace trephine::test;
namespace fs = std::filesystem;

namespace {
struct Sources {
    std::string ct, mri, mask, badMask;
};

Sources makeSources(const std::string& dir) {
    ImageGeometry g;
    g.dims = {20, 22, 18};
    g.spacing = {1.0, 1.0, 1.5};
    Image ct(g, PixelType::Int16, Modality::CT);
    auto px = ct.pixels<std::int16_t>();
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = std::int16_t(int(i % 3000) - 1000);
    ImageGeometry gm;
    gm.dims = {16, 16, 16};
    Image mri(gm, PixelType::UInt8, Modality::MR);
    for (auto& v : mri.pixels<std::uint8_t>()) v = 80;
    Image mask(gm, PixelType::UInt8);
    mask.pixels<std::uint8_t>()[100] = 17; // skull-stripped style: any value > 0 is brain
    ImageGeometry gb = gm;
    gb.dims = {16, 16, 15};
    Image bad(gb, PixelType::UInt8);
    Sources s{dir + "/ct.mha", dir + "/mri.nrrd", dir + "/mask.nrrd", dir + "/badmask.nrrd"};
    writeImage(ct, s.ct);
    writeImage(mri, s.mri);
    writeImage(mask, s.mask);
    writeImage(bad, s.badMask);
    return s;
}
} // namespace

TEST(PatientCase, BuildsLoadsAndReuses) {
    const std::string dir = scratchDir("case1");
    const Sources s = makeSources(dir);
    CaseBuildOptions o;
    o.ct = s.ct;
    o.mri = s.mri;
    o.brainMask = s.mask;
    o.name = "synthetic";
    std::vector<double> progress;
    CaseBuildResult r = buildCase(o, dir + "/case", [&](double f, const std::string&) { progress.push_back(f); });
    EXPECT_FALSE(r.reused);
    ASSERT_FALSE(progress.empty());
    EXPECT_DOUBLE_EQ(progress.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));

    PatientCase c = PatientCase::open(dir + "/case");
    EXPECT_EQ(c.name(), "synthetic");
    EXPECT_EQ(c.ct().geometry().dims, glm::ivec3(20, 22, 18));
    EXPECT_EQ(c.ct().modality(), Modality::CT);
    ASSERT_TRUE(c.hasMri());
    ASSERT_TRUE(c.hasBrainMask());
    auto m = c.brainMask().pixels<std::uint8_t>();
    EXPECT_EQ(std::count(m.begin(), m.end(), 1), 1); // binarised
    EXPECT_EQ(m[100], 1);

    // Second build: reused, the files are untouched.
    const auto t0 = fs::last_write_time(dir + "/case/ct.nrrd");
    CaseBuildResult r2 = buildCase(o, dir + "/case");
    EXPECT_TRUE(r2.reused);
    EXPECT_EQ(fs::last_write_time(dir + "/case/ct.nrrd"), t0);
    // A changed source forces a rebuild.
    {
        std::ofstream f(s.ct, std::ios::app);
        f << " ";
    }
    CaseBuildResult r3 = buildCase(o, dir + "/case");
    EXPECT_FALSE(r3.reused);
}

TEST(PatientCase, FailedBuildLeavesTheOldCaseIntactAndNoHalfCase) {
    const std::string dir = scratchDir("case2");
    const Sources s = makeSources(dir);
    CaseBuildOptions o;
    o.ct = s.ct;
    o.mri = s.mri;
    buildCase(o, dir + "/case");
    const std::string before = readFile(dir + "/case/case.json");

    CaseBuildOptions bad = o;
    bad.brainMask = s.badMask;
    bad.force = true;
    try {
        buildCase(bad, dir + "/case");
        FAIL() << "a mask on another grid must fail";
    } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("badmask.nrrd"), std::string::npos) << msg;
        EXPECT_NE(msg.find("grid"), std::string::npos) << msg;
    }
    EXPECT_EQ(readFile(dir + "/case/case.json"), before);
    EXPECT_NO_THROW(PatientCase::open(dir + "/case").ct());

    // A rebuild keeps what people made in the case: the plan, the training history and
    // reference, an unfinished session; derived files are not carried over.
    {
        std::ofstream(dir + "/case/plan.json") << "{\"plan\": 1}";
        fs::create_directories(dir + "/case/sessions/20261218T100000Z");
        std::ofstream(dir + "/case/sessions/20261218T100000Z/metrics.json") << "{}";
        fs::create_directories(dir + "/case/reference");
        std::ofstream(dir + "/case/reference/reference.json") << "{}";
        std::ofstream(dir + "/case/session_2026-12-18T09:00:00Z_unfinished_trajectory.csv") << "t,x\n";
        std::ofstream(dir + "/case/stale_derived.nrrd") << "x";
        CaseBuildOptions again = o;
        again.force = true;
        buildCase(again, dir + "/case");
        EXPECT_EQ(readFile(dir + "/case/plan.json"), "{\"plan\": 1}");
        EXPECT_TRUE(fs::exists(dir + "/case/sessions/20261218T100000Z/metrics.json"));
        EXPECT_TRUE(fs::exists(dir + "/case/reference/reference.json"));
        EXPECT_TRUE(fs::exists(dir + "/case/session_2026-12-18T09:00:00Z_unfinished_trajectory.csv"));
        EXPECT_FALSE(fs::exists(dir + "/case/stale_derived.nrrd"));
    }
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".building-"), std::string::npos) << e.path();

    // Missing inputs: nothing is created.
    CaseBuildOptions missing;
    missing.ct = dir + "/nope.nrrd";
    EXPECT_THROW(buildCase(missing, dir + "/case_missing"), Error);
    EXPECT_FALSE(fs::exists(dir + "/case_missing"));
    CaseBuildOptions maskOnly;
    maskOnly.ct = s.ct;
    maskOnly.brainMask = s.mask;
    EXPECT_THROW(buildCase(maskOnly, dir + "/case_x"), Error);
    // An MRI passed as CT (not int16 HU).
    CaseBuildOptions mriAsCt;
    mriAsCt.ct = s.mri;
    try {
        buildCase(mriAsCt, dir + "/case_y");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("int16"), std::string::npos);
    }
}

TEST(PatientCase, OpenRejectsBrokenCaseFiles) {
    const std::string dir = scratchDir("case3");
    EXPECT_THROW(PatientCase::open(dir + "/none"), Error);
    fs::create_directories(dir + "/a");
    EXPECT_THROW(PatientCase::open(dir + "/a"), Error); // no case.json
    writeFile(dir + "/a/case.json", "{ not json");
    try {
        PatientCase::open(dir + "/a");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("case.json"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("JSON"), std::string::npos);
    }
    writeFile(dir + "/a/case.json", R"({"format": "other", "version": 1})");
    EXPECT_THROW(PatientCase::open(dir + "/a"), Error);
    writeFile(dir + "/a/case.json", R"({"format": "trephine-case", "version": 99, "volumes": {"ct": {"file": "ct.nrrd"}}})");
    EXPECT_THROW(PatientCase::open(dir + "/a"), Error);
    writeFile(dir + "/a/case.json", R"({"format": "trephine-case", "version": 1, "volumes": {"ct": {"file": "ct.nrrd"}}})");
    try {
        PatientCase::open(dir + "/a");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
    }
    writeFile(dir + "/a/case.json", R"({"format": "trephine-case", "version": 1, "volumes": {"ct": {"file": "../../etc/passwd"}}})");
    EXPECT_THROW(PatientCase::open(dir + "/a"), Error);
}

TEST(PatientCase, DefaultCaseFromThePackagedScans) {
    const std::string dir = defaultCaseDir();
    ASSERT_FALSE(dir.empty()) << "TREPHINE_TEST_CASE is set by ctest (fixture default_case)";
    PatientCase c = PatientCase::open(dir);
    EXPECT_EQ(c.name(), "default");
    EXPECT_EQ(c.ct().geometry().dims, glm::ivec3(256, 256, 108));
    ASSERT_TRUE(c.hasMri());
    EXPECT_EQ(c.mri().geometry().dims, glm::ivec3(181, 217, 181));
    ASSERT_TRUE(c.hasBrainMask());
    auto m = c.brainMask().pixels<std::uint8_t>();
    const auto inside = std::count(m.begin(), m.end(), 1);
    // Colin27's brain is ~1.2–1.5 litres at 1 mm³ voxels.
    EXPECT_GT(inside, 1'000'000);
    EXPECT_LT(inside, 2'000'000);
    std::ifstream f(dir + "/case.json");
    nlohmann::json j = nlohmann::json::parse(f);
    EXPECT_EQ(j["frame"], "LPS mm");
    EXPECT_EQ(j["volumes"]["ct"]["dims"], nlohmann::json({256, 256, 108}));
}

TEST(PatientCase, MissingDefaultScanNamesItsPackage) {
    DefaultCaseSources s;
    s.ct = "/nonexistent/Cranium.inv3";
    try {
        s.check();
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("invesalius-examples"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("/nonexistent/Cranium.inv3"), std::string::npos);
    }
}
