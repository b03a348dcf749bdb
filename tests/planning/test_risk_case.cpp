// SPDX-License-Identifier: GPL-2.0-or-later
// Structures at risk on the default case (a copy of it): the ventricles and sulcal CSF found in
// the registered MRI, the clearance of the README's example plan, the suggested entry, and the
// bad inputs a user may give (a mask of another size or frame, an empty mask, an entry in the air).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "planning/brain/registration.h"
#include "planning/brain/risk_structures.h"
#include "planning/case/image_io.h"
#include "simulation/common/error.h"
#include "simulation/image/ray_march.h"
#include "tests/support/test_data.h"

using namespace trephine;
namespace fs = std::filesystem;

namespace {
/// The default case copied to a fresh folder (the tests add files to it).
std::string caseCopy(const char* tag) {
    const std::string src = test::defaultCaseDir();
    const fs::path dst = fs::temp_directory_path() / (std::string("trephine_risk_") + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(dst);
    fs::create_directories(dst);
    for (const auto& e : fs::directory_iterator(src))
        if (e.is_regular_file() && e.path().filename().string().rfind("risk_", 0) != 0) fs::copy_file(e.path(), dst / e.path().filename());
    // A case that had structures before is copied without them: drop them from case.json too.
    const fs::path cj = dst / "case.json";
    nlohmann::json j;
    {
        std::ifstream f(cj);
        j = nlohmann::json::parse(f);
    }
    j.erase("risk");
    std::ofstream(cj) << j.dump(2) << "\n";
    return dst.string();
}
/// addRiskMask refuses `mask`, saying `what`.
void expectRefused(const std::string& dir, const std::string& mask, const std::string& what) {
    try {
        brain::addRiskMask(dir, "bad", mask);
        ADD_FAILURE() << mask << " was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}
} // namespace

TEST(RiskCase, VentriclesAndSulciFromTheMriThenTheExamplePlansClearanceAndASuggestion) {
    ASSERT_FALSE(test::defaultCaseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest";
    const std::string dir = caseCopy("seg");
    std::vector<double> fractions;
    const brain::RiskSegmentationReport rep = brain::segmentRiskStructures(dir, [&](double f, const std::string&) { fractions.push_back(f); });
    std::printf("%s", rep.text().c_str());
    ASSERT_FALSE(fractions.empty());
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
    EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
    // T1: CSF darkest, white matter brightest.
    EXPECT_LT(rep.classMeans[0], rep.classMeans[1]);
    EXPECT_LT(rep.classMeans[1], rep.classMeans[2]);
    // Colin27 is a healthy man in his thirties: lateral ventricles of healthy young adults hold
    // roughly 7-30 ml (measured here 18.7 ml).
    EXPECT_GT(rep.ventriclesMl, 7.0);
    EXPECT_LT(rep.ventriclesMl, 30.0);
    EXPECT_GT(rep.sulciMl, rep.ventriclesMl);
    const PatientCase c = PatientCase::open(dir);
    ASSERT_EQ(c.riskFiles().size(), 2u);
    const std::vector<risk::Structure> s = brain::loadRiskStructures(c);
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0].name, "ventricles");
    EXPECT_EQ(s[1].name, "sulci");
    // The segmentation for Slicer: both labels present, on the CT's grid, the segments named.
    const LoadedImage seg = readImage(dir + "/risk_labels.seg.nrrd");
    const Image& labels = seg.image;
    EXPECT_TRUE(labels.geometry().sameGrid(c.ct().geometry()));
    EXPECT_EQ(labels.valueRange().second, 2.0);
    auto field = [&](const std::string& k) {
        for (const auto& kv : seg.meta.keyValues)
            if (kv.first == k) return kv.second;
        return std::string();
    };
    EXPECT_EQ(field("Segment0_Name"), "ventricles");
    EXPECT_EQ(field("Segment1_Name"), "sulci");
    EXPECT_EQ(field("Segment1_LabelValue"), "2");
    EXPECT_EQ(field("Segmentation_MasterRepresentation"), "Binary labelmap");
    // Round trip: the segmentation added to another copy of the case keeps the names and shapes.
    {
        const std::string other = caseCopy("seg2");
        brain::addRiskMask(other, "", dir + "/risk_labels.seg.nrrd");
        const std::vector<risk::Structure> back = brain::loadRiskStructures(PatientCase::open(other));
        ASSERT_EQ(back.size(), 2u);
        EXPECT_EQ(back[0].name, "ventricles");
        EXPECT_EQ(back[1].name, "sulci");
        const glm::dvec3 q = c.ct().geometry().centre();
        EXPECT_NEAR(back[0].distanceAt(q), brain::loadRiskStructures(c)[0].distanceAt(q), 1e-3);
        fs::remove_all(other);
    }

    // The README's example plan: its path grazes a sulcus; the suggestion within 15 mm does not
    // do worse (and here better).
    const glm::dvec3 entry(-40, -45, 62), target(-18, 0, 12);
    const risk::ClosestApproach cur = risk::pathClearance(entry, target, s, 1.0);
    const Image& ct = c.ct();
    const auto sug = risk::suggestEntry(entry, target, s, 1.0, 15.0, [&](const glm::dvec3& q) { return ct.samplePatient(q, hu::kAir) >= hu::kSkin; });
    ASSERT_TRUE(sug);
    std::printf("example plan: clearance %.1f mm (%s); suggested %.1f mm (%s), %.1f mm away\n", cur.clearanceMm, cur.structure.c_str(),
                sug->clearance.clearanceMm, sug->clearance.structure.c_str(), sug->movedMm);
    EXPECT_NEAR(sug->current.clearanceMm, cur.clearanceMm, 1e-9);
    EXPECT_GE(sug->clearance.clearanceMm, cur.clearanceMm);
    EXPECT_GT(ct.samplePatient(sug->entry, hu::kAir), hu::kSkin - 200.0) << "on the skin";
    // The example entry lies in front of the skin: said, with the distance.
    const Image brainMask = readImage(c.brainMaskCtPath()).image;
    const auto w = risk::checkTrajectory(entry, target, ct, &brainMask, s);
    ASSERT_FALSE(w.empty());
    EXPECT_NE(w[0].find("in front of the skin"), std::string::npos) << w[0];
    // The new user's entry in front of the face.
    // The new user's point from the issue, (-58.5, -46.7, 0), lies on this CT on the skin of the
    // temple (soft tissue 48 HU, the zygomatic arch 12 mm behind it, then the middle fossa): an
    // entry a surgeon would not choose, but over bone. 20 mm further out it is in the air.
    const Image cavity = readImage(c.cavityPath()).image;
    const glm::dvec3 temple(-58.5, -46.7, 0.0), outward = glm::normalize(temple - target);
    const auto air = risk::checkTrajectory(temple + 20.0 * outward, target, ct, &brainMask, s, &cavity);
    ASSERT_FALSE(air.empty());
    std::printf("in front of the temple: %s\n", air[0].c_str());
    const std::size_t at = air[0].find("in the air, ");
    ASSERT_NE(at, std::string::npos) << air[0];
    const double mm = std::stod(air[0].substr(at + 12));
    EXPECT_GT(mm, 17.0) << air[0]; // 20 mm less the 1.5 mm between the point and the skin
    EXPECT_LT(mm, 21.0) << air[0];
    // Through the jaw and the skull base from below: not over the cranium.
    const auto jaw = risk::checkTrajectory({-18.0, -60.0, -75.0}, target, ct, &brainMask, s, &cavity);
    bool notCranium = false;
    for (const std::string& m : jaw) std::printf("from below the jaw: %s\n", m.c_str()), notCranium = notCranium || m.find("not over the cranium") != std::string::npos;
    EXPECT_TRUE(notCranium);
    // The example plan (over the right frontal bone) is over the cranium.
    for (const std::string& m : risk::checkTrajectory(entry, target, ct, &brainMask, s, &cavity))
        EXPECT_EQ(m.find("not over the cranium"), std::string::npos) << m;
    // An entry inside the brain, a target inside the ventricles.
    const auto inside = risk::checkTrajectory({-18, 0, 30}, s[0].sdf.geometry().centre(), ct, &brainMask, {s[0]});
    bool saysBrain = false;
    for (const std::string& m : inside) saysBrain = saysBrain || m.find("inside the brain") != std::string::npos;
    EXPECT_TRUE(saysBrain);
    fs::remove_all(dir);
}

TEST(RiskCase, AddedMasksMustBeOnTheCtsGridAndNotEmpty) {
    ASSERT_FALSE(test::defaultCaseDir().empty()) << "TREPHINE_TEST_CASE is not set: run through ctest";
    const std::string dir = caseCopy("mask");
    const PatientCase c = PatientCase::open(dir);
    const ImageGeometry g = c.ct().geometry();
    // A "vessel": a 3 mm tube along the patient's z through the middle.
    std::vector<std::uint8_t> bits(g.voxelCount(), 0);
    const glm::dvec3 mid = g.centre();
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const glm::dvec3 p = g.indexToPatient(glm::dvec3(i, j, k));
                bits[g.linearIndex(i, j, k)] = std::hypot(p.x - mid.x, p.y - mid.y) <= 3.0;
            }
    const std::string good = dir + "/vessel_mask.nrrd";
    writeImage(Image(g, bits, Modality::Mask), good);
    brain::addRiskMask(dir, "vessels", good);
    const auto s = brain::loadRiskStructures(PatientCase::open(dir));
    ASSERT_EQ(s.size(), 1u);
    EXPECT_EQ(s[0].name, "vessels");
    EXPECT_NEAR(s[0].distanceAt(mid + glm::dvec3(10, 0, 0)), 7.0, 1.0);
    // Another size.
    ImageGeometry small = g;
    small.dims = g.dims / 2;
    writeImage(Image(small, std::vector<std::uint8_t>(small.voxelCount(), 1), Modality::Mask), dir + "/small.nrrd");
    expectRefused(dir, dir + "/small.nrrd", "voxels, the case's CT has");
    // Another frame.
    ImageGeometry moved = g;
    moved.origin += glm::dvec3(5, 0, 0);
    writeImage(Image(moved, bits, Modality::Mask), dir + "/moved.nrrd");
    expectRefused(dir, dir + "/moved.nrrd", "not in the CT's frame");
    // Empty.
    writeImage(Image(g, std::vector<std::uint8_t>(g.voxelCount(), 0), Modality::Mask), dir + "/empty.nrrd");
    expectRefused(dir, dir + "/empty.nrrd", "empty");
    // Nothing of the refused masks reached the case.
    EXPECT_EQ(PatientCase::open(dir).riskFiles().size(), 1u);
    fs::remove_all(dir);
}
