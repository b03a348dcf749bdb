// SPDX-License-Identifier: GPL-2.0-or-later
// The surgical plan as data and files: metrics, JSON round trips, Slicer markups both ways, every
// bad-input case refused with a message naming the file, undo/redo and autosave.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "planning/plan/plan.h"
#include "tests/support/test_data.h"

using namespace trephine;
using namespace trephine::plan;

namespace {

Plan samplePlan() {
    Plan p;
    p.caseName = "default";
    Trajectory a;
    a.name = "Left frontal";
    a.entry = glm::dvec3(35.5, -60.25, 70.0);
    a.target = glm::dvec3(20.0, -10.0, 10.125);
    a.craniotomyRadiusMm = 12.5;
    Trajectory b;
    b.name = "Right parietal (entry only)";
    b.entry = glm::dvec3(-40.0, 30.0, 65.0);
    p.trajectories = {a, b};
    p.selected = 0;
    return p;
}

} // namespace

TEST(Plan, TrajectoryLengthAndAnglesFollowTheirDefinitions) {
    Trajectory t;
    EXPECT_EQ(t.lengthMm(), 0.0);
    t.entry = glm::dvec3(0, 0, 50);
    t.target = glm::dvec3(0, 0, 0); // straight down: perpendicular to the axial plane, in the mid-sagittal one
    EXPECT_NEAR(t.lengthMm(), 50.0, 1e-12);
    EXPECT_NEAR(t.angleToAxialDeg(), 90.0, 1e-9);
    EXPECT_NEAR(t.angleToMidSagittalDeg(), 0.0, 1e-9);
    t.target = glm::dvec3(30, 0, 20); // 45° down and sideways
    EXPECT_NEAR(t.angleToAxialDeg(), 45.0, 1e-9);
    EXPECT_NEAR(t.angleToMidSagittalDeg(), 45.0, 1e-9);
}

TEST(Plan, JsonRoundTripIsExactAndAtomic) {
    const std::string dir = test::scratchDir("plan-json");
    const Plan p = samplePlan();
    savePlan(p, dir + "/plan.json");
    const Plan back = loadPlan(dir + "/plan.json");
    EXPECT_EQ(back, p);
    for (const auto& e : std::filesystem::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary left behind: " << e.path();
    EXPECT_NE(describe(back).find("Left frontal"), std::string::npos);
}

TEST(Plan, BadPlanFilesAreRefusedNamingTheFileAndTheProblem) {
    const std::string dir = test::scratchDir("plan-bad");
    const std::string f = dir + "/plan.json";
    test::writeFile(f, "{ this is not json");
    EXPECT_NE(test::errorOf([&] { loadPlan(f); }).find("not valid JSON"), std::string::npos);
    EXPECT_NE(test::errorOf([&] { loadPlan(f); }).find(f), std::string::npos);
    nlohmann::json j = nlohmann::json::parse(toJson(samplePlan()));
    j["version"] = 99;
    test::writeFile(f, j.dump());
    EXPECT_NE(test::errorOf([&] { loadPlan(f); }).find("version 99 is not supported"), std::string::npos);
    j["version"] = kPlanVersion;
    j["schema"] = "something-else";
    test::writeFile(f, j.dump());
    EXPECT_NE(test::errorOf([&] { loadPlan(f); }).find("not a Trephine plan"), std::string::npos);
    // Fields of the wrong JSON type are refused as malformed (fuzz_plan_json found a schema that
    // was an array: an uncaught nlohmann::type_error, i.e. a crash).
    for (const char* key : {"schema", "coordinateSystem", "case", "selected"}) {
        nlohmann::json k = j;
        if (std::string(key) != "schema") k["schema"] = "trephine-plan";
        k[key] = nlohmann::json::array({1, 2});
        test::writeFile(f, k.dump());
        const std::string e = test::errorOf([&] { loadPlan(f); });
        EXPECT_NE(e.find(f), std::string::npos) << key << ": " << e;
    }
    j["schema"] = "trephine-plan";
    j["trajectories"][0]["entry"] = {1.0, 2.0};
    test::writeFile(f, j.dump());
    EXPECT_NE(test::errorOf([&] { loadPlan(f); }).find("three numbers"), std::string::npos);
    // A point outside the image.
    savePlan(samplePlan(), f);
    Bounds b;
    b.lo = glm::dvec3(-50.0);
    b.hi = glm::dvec3(50.0);
    const std::string e = test::errorOf([&] { loadPlan(f, b); });
    EXPECT_NE(e.find("outside the image"), std::string::npos) << e;
    EXPECT_NE(e.find("Left frontal"), std::string::npos) << e;
    EXPECT_NE(test::errorOf([&] { loadPlan(dir + "/missing.json"); }).find("not found"), std::string::npos);
}

TEST(Plan, MarkupsExportHasWhatSlicerReadsAndImportsBack) {
    const std::string dir = test::scratchDir("plan-markups");
    const Plan p = samplePlan();
    exportMarkups(p, dir + "/plan.mrk.json");
    std::ifstream in(dir + "/plan.mrk.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    // Required keys of Slicer's markups-schema-v1.0.3: "@schema" and "markups"; each markup a
    // "type" from the schema's enum; what Slicer needs to place the points.
    ASSERT_TRUE(j.contains("@schema"));
    EXPECT_NE(j["@schema"].get<std::string>().find("markups-schema-v1.0.3"), std::string::npos);
    ASSERT_TRUE(j["markups"].is_array());
    ASSERT_EQ(j["markups"].size(), 1u) << "only complete trajectories are exported";
    const auto& m = j["markups"][0];
    EXPECT_EQ(m["type"], "Line");
    EXPECT_EQ(m["coordinateSystem"], "LPS");
    EXPECT_EQ(m["coordinateUnits"], "mm");
    ASSERT_EQ(m["controlPoints"].size(), 2u);
    for (const auto& c : m["controlPoints"]) {
        EXPECT_TRUE(c["id"].is_string());
        EXPECT_TRUE(c["label"].is_string());
        EXPECT_EQ(c["position"].size(), 3u);
        EXPECT_EQ(c["positionStatus"], "defined");
    }
    const Plan back = importMarkups(dir + "/plan.mrk.json");
    ASSERT_EQ(back.trajectories.size(), 1u);
    EXPECT_EQ(back.trajectories[0].name, "Left frontal");
    EXPECT_EQ(*back.trajectories[0].entry, *p.trajectories[0].entry);
    EXPECT_EQ(*back.trajectories[0].target, *p.trajectories[0].target);
    EXPECT_EQ(back.trajectories[0].craniotomyRadiusMm, 12.5);
}

TEST(Plan, MarkupsMadeInSlicerImportAndBadOnesAreRefused) {
    const std::string dir = test::scratchDir("plan-markups-bad");
    // As 3D Slicer writes a line drawn from the skull inwards: unlabelled points, LPS.
    const std::string slicer = R"({"@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#",
      "markups": [{"type": "Line", "coordinateSystem": "LPS", "coordinateUnits": "mm", "name": "L",
        "controlPoints": [{"id": "1", "label": "L-1", "position": [10.0, -50.0, 60.0], "positionStatus": "defined"},
                          {"id": "2", "label": "L-2", "position": [5.0, -5.0, 5.0], "positionStatus": "defined"}]}]})";
    test::writeFile(dir + "/s.mrk.json", slicer);
    const Plan p = importMarkups(dir + "/s.mrk.json");
    ASSERT_EQ(p.trajectories.size(), 1u);
    EXPECT_EQ(*p.trajectories[0].entry, glm::dvec3(10.0, -50.0, 60.0));
    EXPECT_EQ(*p.trajectories[0].target, glm::dvec3(5.0, -5.0, 5.0));

    std::string ras = slicer;
    ras.replace(ras.find("\"LPS\""), 5, "\"RAS\"");
    test::writeFile(dir + "/ras.mrk.json", ras);
    std::string e = test::errorOf([&] { importMarkups(dir + "/ras.mrk.json"); });
    EXPECT_NE(e.find("RAS"), std::string::npos) << e;
    EXPECT_NE(e.find(dir + "/ras.mrk.json"), std::string::npos) << e;

    nlohmann::json one = nlohmann::json::parse(slicer);
    one["markups"][0]["controlPoints"].erase(1);
    test::writeFile(dir + "/one.mrk.json", one.dump());
    e = test::errorOf([&] { importMarkups(dir + "/one.mrk.json"); });
    EXPECT_NE(e.find("lacks a target"), std::string::npos) << e;

    test::writeFile(dir + "/junk.mrk.json", "[1, 2, 3]");
    EXPECT_NE(test::errorOf([&] { importMarkups(dir + "/junk.mrk.json"); }).find("not a 3D Slicer markups file"), std::string::npos);
    Plan empty;
    EXPECT_NE(test::errorOf([&] { exportMarkups(empty, dir + "/e.mrk.json"); }).find("no complete trajectory"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(dir + "/e.mrk.json"));
}

TEST(Plan, EveryEditIsUndoableAndAutosaved) {
    const std::string dir = test::scratchDir("plan-undo");
    PlanDocument doc;
    doc.setAutosavePath(dir + "/plan.json");
    int notified = 0;
    doc.addListener([&](const Plan&) { ++notified; });
    Plan p;
    p.trajectories.push_back(Trajectory{});
    p.selected = 0;
    doc.apply(p, "add trajectory");
    p.trajectories[0].target = glm::dvec3(1, 2, 3);
    doc.apply(p, "place target");
    p.trajectories[0].entry = glm::dvec3(4, 5, 60);
    doc.apply(p, "place entry");
    EXPECT_EQ(notified, 3);
    EXPECT_EQ(loadPlan(dir + "/plan.json"), doc.plan()) << "autosaved after every edit";
    EXPECT_EQ(doc.undoText(), "place entry");
    doc.undo();
    EXPECT_FALSE(doc.plan().trajectories[0].entry.has_value());
    EXPECT_EQ(loadPlan(dir + "/plan.json"), doc.plan());
    doc.undo();
    EXPECT_FALSE(doc.plan().trajectories[0].target.has_value());
    EXPECT_TRUE(doc.canRedo());
    doc.redo();
    doc.redo();
    EXPECT_EQ(doc.plan(), p);
    EXPECT_FALSE(doc.canRedo());
    doc.apply(doc.plan(), "no change");
    EXPECT_EQ(doc.undoText(), "place entry") << "an edit that changes nothing is not recorded";
    // A failing autosave is reported, and the plan in memory is untouched.
    doc.setAutosavePath("/nonexistent-dir/plan.json");
    Plan q = doc.plan();
    q.trajectories[0].craniotomyRadiusMm = 20.0;
    doc.apply(q, "radius");
    EXPECT_NE(doc.autosaveError().find("/nonexistent-dir/plan.json"), std::string::npos) << doc.autosaveError();
    EXPECT_EQ(doc.plan().trajectories[0].craniotomyRadiusMm, 20.0);
}
