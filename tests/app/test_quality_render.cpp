// SPDX-License-Identifier: GPL-2.0-or-later
// The quality governor with the real renderer (VolumeScene on Mesa llvmpipe under Xvfb) on the
// default case's CT: a calibration, then a camera path in an 800×600 3D pane held to a frame
// budget, then the still view refined to the converged reference; and `render --budget-ms`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "app/quality_calibration.h"
#include "planning/case/patient_case.h"
#include "tests/support/test_data.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/volume_preset.h"

using namespace trephine;
using namespace trephine::app;
namespace fs = std::filesystem;

namespace {

const PatientCase& defaultCase() {
    static PatientCase c = PatientCase::open(test::defaultCaseDir());
    return c;
}

// One quick calibration for the whole binary (about 12 s here).
const std::vector<session::TradeTable>& tables() {
    static const std::vector<session::TradeTable> t = [] {
        CalibrationOptions o;
        o.quick = true;
        return calibrateSkull(defaultCase().ct(), viewer::builtinPreset("CT-Bone"), o);
    }();
    return t;
}

} // namespace

TEST(QualityRender, TheCalibrationMeasuresACostlierMoreAccurateFrontOnTheRealRenderer) {
    ASSERT_TRUE(viewer::haveOffscreenGL()) << viewer::noOffscreenGLReason() << " (scripts/test runs this under Xvfb)";
    const auto& t = tables();
    ASSERT_EQ(t.size(), 2u);
    for (const session::TradeTable& tab : t) {
        const auto front = session::paretoFront(tab, 800.0 * 600.0); // the front at the pane's size, as the governor sees it
        ASSERT_GE(front.size(), 3u) << tab.component;
        const auto& lo = tab.points[std::size_t(front.front())];
        const auto& hi = tab.points[std::size_t(front.back())];
        EXPECT_GT(hi.costMs, 2 * lo.costMs) << tab.component;
        EXPECT_GT(std::min(hi.errorDb, tab.convergedDb), lo.errorDb + 10) << tab.component;
        // The frame's fixed part (what no knob changes) is below the dearest setting's whole frame.
        // (Against the cheapest setting's it failed once in CI while another job loaded both
        // cores between the two measurements: timings taken apart, not a property of the code.)
        EXPECT_GE(tab.fixedMs, 0.0);
        EXPECT_LT(tab.fixedMs, hi.costMs);
        EXPECT_NE(tab.source.find("calibrated on"), std::string::npos);
    }
}

TEST(QualityRender, ACameraPathHoldsTheBudgetAndTheStillViewConvergesToTheReference) {
    ASSERT_TRUE(viewer::haveOffscreenGL()) << viewer::noOffscreenGLReason() << " (scripts/test runs this under Xvfb)";
    GovernedPane pane(defaultCase().ct(), viewer::builtinPreset("CT-Bone"), viewer::VolumeMode::Composite, 800, 600, tables());
    session::QualityGovernor& g = pane.governor();
    // A budget this machine can hold now: 400 ms, or 1.5× the cheapest setting's measured frame
    // where the machine is loaded (CI beside other work) so that 400 ms cannot be held at all.
    const session::TradeTable& tab = *g.table(kSkullFvr);
    const auto front = session::paretoFront(tab, 800.0 * 600.0); // the front at the pane's size, as the governor sees it
    double cheapestMs = 0;
    pane.renderWith(tab.points[std::size_t(front.front())].knobs, &cheapestMs);
    const double budget = std::max(400.0, 1.5 * cheapestMs);
    g.setBudgetMs(budget);
    std::vector<double> ms;
    std::vector<session::GovernorChoice> choices;
    for (int f = 0; f < 14; ++f) {
        g.interacted();
        pane.azimuth(4.0);
        const GovernedPane::Frame fr = pane.frame();
        ms.push_back(fr.ms);
        choices.push_back(fr.choice);
        std::printf("frame %2d: %7.1f ms (budget %.0f) %s\n", f, fr.ms, budget, fr.choice.summary(g.tables()).c_str());
    }
    // Held: the second half's frames within 20 % of the budget on average. (Single frames are
    // not checked against it: under load one may overrun whatever the choice; an earlier "all but
    // one" check failed in CI for that.)
    double mean = 0;
    for (std::size_t f = 7; f < ms.size(); ++f) mean += ms[f] / 7.0;
    EXPECT_LE(mean, 1.2 * budget);
    // No flip-flop, whatever the machine's speed: the governor never steps to a setting whose
    // frames overran the budget twice within its memory (the CI run that failed alternated
    // between 2.38 and 1.00 mm every frame, each 1.00 mm frame over budget: a first frame, which
    // the memory then did not count).
    for (std::size_t f = 1; f < choices.size(); ++f) {
        if (choices[f].point == choices[f - 1].point) continue;
        int overran = 0;
        for (std::size_t e = f > std::size_t(session::QualityGovernor::kOverrunMemory) ? f - std::size_t(session::QualityGovernor::kOverrunMemory) : 0; e < f; ++e)
            if (choices[e].point == choices[f].point && ms[e] > budget) ++overran;
        EXPECT_LT(overran, 2) << "frame " << f << " stepped to a setting that overran twice lately";
    }
    // Not given away: the next setting up the front would not fit by the governor's learned scale.
    const session::GovernorChoice& last = choices.back();
    const auto it = std::find(front.begin(), front.end(), last.point[0]);
    ASSERT_NE(it, front.end()) << "a dominated setting was chosen";
    if (it + 1 != front.end()) {
        const double nextMs = session::scaledCost(tab, tab.points[std::size_t(*(it + 1))].costMs, 800.0 * 600.0) * g.costScale();
        // (Unless the better one overran the budget on this machine within the last frames: then
        // holding back is the point.)
        if (!g.heldBack({*(it + 1)})) EXPECT_GT(nextMs, budget * 0.9) << "a better setting fitted";
        else std::printf("the next setting up overran lately: held back\n");
    }
    // Still: each frame doubles the budget until the converged setting; the image is then the
    // converged reference's (same camera, rendered alone with the reference's knobs).
    g.stillFor(1.0);
    GovernedPane::Frame fr;
    int frames = 0;
    do {
        fr = pane.frame();
        ++frames;
    } while (!fr.choice.converged && frames < 12);
    EXPECT_TRUE(fr.choice.converged);
    const viewer::RgbImage still = pane.capture();
    const auto& top = tab.points[std::size_t(front.back())];
    EXPECT_NE(top.label.find("converged reference"), std::string::npos) << top.label;
    const viewer::RgbImage ref = pane.renderWith(top.knobs, nullptr);
    const double db = psnr(still, ref);
    std::printf("still after %d frames: %.1f dB against the converged reference\n", frames, db);
    EXPECT_GE(db, tab.convergedDb - 0.5);
    // And moving again drops back to a setting the budget holds (the learned scale may have moved
    // during the refinement, so not necessarily the same one).
    g.interacted();
    const GovernedPane::Frame moving = pane.frame();
    EXPECT_FALSE(moving.choice.converged);
    EXPECT_LE(moving.choice.predictedMs, budget);
}

TEST(QualityRender, RenderWithABudgetPrintsTheChoiceAndABudgetNoSettingMeetsSaysSo) {
    ASSERT_TRUE(viewer::haveOffscreenGL()) << viewer::noOffscreenGLReason() << " (scripts/test runs this under Xvfb)";
    const fs::path cfg = fs::temp_directory_path() / ("trephine_quality_cli_" + std::to_string(::getpid()));
    fs::create_directories(cfg / "trephine");
    // This machine's cache, pre-seeded with the calibration above (no second calibration).
    saveTables(tables(), currentMachine(), (cfg / "trephine").string());
    const auto run = [&](const std::string& args) {
        const std::string cmd = "XDG_CONFIG_HOME=" + cfg.string() + " " + TREPHINE_BINARY + " render --case " +
                                test::defaultCaseDir() + " --view 3d --size 320x240 --out " + (cfg / "out.png").string() + " " + args + " 2>&1";
        std::string out;
        FILE* p = popen(cmd.c_str(), "r");
        char buf[4096];
        while (p && std::fgets(buf, sizeof buf, p)) out += buf;
        const int rc = p ? pclose(p) : -1;
        return std::make_pair(rc, out);
    };
    auto [rc, out] = run("--budget-ms 2");
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("no setting meets 2.0 ms"), std::string::npos) << out;
    EXPECT_NE(out.find("[tables: cache "), std::string::npos) << out;
    EXPECT_TRUE(fs::exists(cfg / "out.png"));
    std::tie(rc, out) = run("--budget-ms 100000");
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("converged reference"), std::string::npos) << out;
    std::tie(rc, out) = run("--budget-ms 500 --sample-distance 1");
    EXPECT_NE(rc, 0);
    EXPECT_NE(out.find("give either it or them"), std::string::npos) << out;
    fs::remove_all(cfg);
}
