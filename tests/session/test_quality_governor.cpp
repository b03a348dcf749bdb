// SPDX-License-Identifier: GPL-2.0-or-later
// The quality governor (app/session/quality_governor.h) on synthetic trade tables whose Pareto
// front is known: the front's best point for each budget, never a dominated one, monotone as the
// budget shrinks; two components mixed; the feedback term converging to a budget when the table
// is off by a factor; progressive refinement when still; and the extremes (no setting fits, the
// best fits with room, bad tables).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "app/session/quality_governor.h"
#include "simulation/common/error.h"

using namespace trephine;
using namespace trephine::session;

namespace {

TradePoint pt(const std::string& label, double ms, double db) {
    TradePoint p;
    p.label = label;
    p.knobs["sample_mm"] = ms;
    p.costMs = ms;
    p.errorDb = db;
    return p;
}

// Front: a(10 ms, 20 dB) b(20, 28) c(40, 33) d(80, 36); dominated: x(30, 25) (costlier than b,
// worse), y(90, 35) (costlier than d, worse), z(20, 27) (same cost as b, worse).
TradeTable knownFront() {
    TradeTable t;
    t.component = "skull.iso";
    t.pixels = 1000;
    t.source = "synthetic";
    t.points = {pt("x", 30, 25), pt("d", 80, 36), pt("a", 10, 20), pt("y", 90, 35), pt("c", 40, 33), pt("z", 20, 27), pt("b", 20, 28)};
    return t;
}

std::string label(const QualityGovernor& g, const GovernorChoice& c, std::size_t d = 0) {
    return g.table(c.component[d])->points[std::size_t(c.point[d])].label;
}

} // namespace

TEST(QualityGovernor, TheParetoFrontIsTheUndominatedPointsByCost) {
    const TradeTable t = knownFront();
    std::vector<std::string> labels;
    for (int i : paretoFront(t)) labels.push_back(t.points[std::size_t(i)].label);
    EXPECT_EQ(labels, (std::vector<std::string>{"a", "b", "c", "d"}));
}

TEST(QualityGovernor, EachBudgetGetsTheFrontsBestPointThatFitsAndShrinkingItNeverImproves) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    const std::vector<std::pair<double, std::string>> expect{{200, "d"}, {80, "d"}, {79.9, "c"}, {40, "c"}, {39, "b"},
                                                            {25, "b"}, {20, "b"}, {19.9, "a"}, {10, "a"}};
    for (const auto& [budget, want] : expect) {
        const GovernorChoice c = g.chooseFor(frame, budget);
        EXPECT_EQ(label(g, c), want) << "budget " << budget;
        EXPECT_TRUE(c.fits);
        EXPECT_LE(c.predictedMs, budget);
    }
    // Sweep: never a dominated point, the predicted error never better at a smaller budget.
    double lastDb = std::numeric_limits<double>::infinity();
    for (double b = 300; b >= 10; b *= 0.97) {
        const GovernorChoice c = g.chooseFor(frame, b);
        const std::string l = label(g, c);
        EXPECT_TRUE(l == "a" || l == "b" || l == "c" || l == "d") << "dominated point " << l << " at " << b << " ms";
        EXPECT_LE(c.predictedDb, lastDb + 1e-12) << b;
        lastDb = c.predictedDb;
    }
    // Pixels scale the cost: at twice the pixels, 80 ms buys only c (40 ms at 1000 px is 80 ms).
    EXPECT_EQ(label(g, g.chooseFor({{"skull.iso", 2000, 1}}, 80)), "c");
}

TEST(QualityGovernor, ABudgetNoSettingMeetsTakesTheCheapestAndSaysSo) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    const GovernorChoice c = g.chooseFor({{"skull.iso", 1000, 1}}, 5);
    EXPECT_FALSE(c.fits);
    EXPECT_EQ(label(g, c), "a");
    EXPECT_NE(c.note.find("no setting meets 5.0 ms"), std::string::npos) << c.note;
    EXPECT_NE(c.note.find("10.0 ms"), std::string::npos) << c.note;
}

TEST(QualityGovernor, ABudgetLargerThanTheBestNeedsTakesTheBestAndSaysItFits) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    const GovernorChoice c = g.chooseFor({{"skull.iso", 1000, 1}}, 1000);
    EXPECT_TRUE(c.fits);
    EXPECT_TRUE(c.converged);
    EXPECT_EQ(label(g, c), "d");
    EXPECT_DOUBLE_EQ(c.predictedMs, 80.0); // not the dominated y, which costs more
    EXPECT_NE(c.note.find("most accurate setting fits"), std::string::npos) << c.note;
    const GovernorChoice still = g.chooseFor({{"skull.iso", 1000, 1}}, kBestStillImage);
    EXPECT_EQ(label(g, still), "d");
}

TEST(QualityGovernor, TwoComponentsShareTheBudgetWhereTheMixedErrorGainsMost) {
    // Skull covers 3/4 of the frame, brain 1/4; brute force over every pair is the reference.
    TradeTable brain;
    brain.component = "brain";
    brain.pixels = 1000;
    brain.points = {pt("b1", 5, 18), pt("b2", 15, 30), pt("b3", 45, 40), pt("bx", 50, 29)};
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront(), brain});
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 0.75}, {"brain", 1000, 0.25}};
    const TradeTable skull = knownFront();
    for (double budget : {15.0, 25.0, 35.0, 55.0, 60.0, 95.0, 125.0, 200.0}) {
        const GovernorChoice c = g.chooseFor(frame, budget);
        double bestDb = -1e9, bestMs = 0;
        for (const TradePoint& s : skull.points)
            for (const TradePoint& b : brain.points)
                if (s.costMs + b.costMs <= budget) {
                    const double m = mixPsnr({s.errorDb, b.errorDb}, {0.75, 0.25});
                    if (m > bestDb + 1e-9 || (std::abs(m - bestDb) < 1e-9 && s.costMs + b.costMs < bestMs)) {
                        bestDb = m;
                        bestMs = s.costMs + b.costMs;
                    }
                }
        EXPECT_TRUE(c.fits) << budget;
        EXPECT_NEAR(c.predictedDb, bestDb, 1e-9) << budget;
        EXPECT_NEAR(c.predictedMs, bestMs, 1e-9) << budget;
        EXPECT_LE(c.predictedMs, budget);
    }
    // A component without a table is drawn at its own settings and named in the note.
    const GovernorChoice c = g.chooseFor({{"skull.iso", 1000, 1}, {"tool", 1000, 1}}, 100);
    EXPECT_EQ(c.point[1], -1);
    EXPECT_NE(c.note.find("no trade table for tool"), std::string::npos);
}

TEST(QualityGovernor, TheFeedbackHoldsTheBudgetWhenTheTableIsOffByAFactor) {
    // A dense front (cost 1…100 ms, error rising with log cost); the real machine is 2.5× slower
    // than the table says. Frames "measured" as the true cost with ±5 % noise.
    TradeTable t;
    t.component = "skull.fvr";
    t.pixels = 1;
    for (int i = 0; i <= 40; ++i) {
        const double ms = std::pow(10.0, 2.0 * i / 40.0);
        t.points.push_back(pt("p" + std::to_string(i), ms, 15 + 8 * std::log10(ms)));
    }
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({t});
    g.setBudgetMs(40);
    const std::vector<ComponentDemand> frame{{"skull.fvr", 1, 1}};
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> noise(0.95, 1.05);
    std::vector<double> measured;
    for (int f = 0; f < 60; ++f) {
        g.interacted(); // the camera moves every frame: the budget must hold
        const GovernorChoice c = g.next(frame);
        const double ms = 2.5 * (c.predictedMs / g.costScale()) * noise(rng);
        measured.push_back(ms);
        g.observeFrame(c, ms);
    }
    EXPECT_GT(measured.front(), 1.5 * 40); // the table's first choice overran
    double mean = 0;
    for (int f = 30; f < 60; ++f) mean += measured[std::size_t(f)] / 30.0;
    EXPECT_NEAR(g.costScale(), 2.5, 0.25);
    EXPECT_LE(mean, 40 * 1.05) << "the budget is held";
    EXPECT_GE(mean, 40 * 0.6) << "and not given away (the front is dense)";
}

TEST(QualityGovernor, AStillViewRefinesToTheConvergedSettingAndMovingDropsBackToTheBudget) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    g.setBudgetMs(20);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    EXPECT_EQ(label(g, g.next(frame)), "b");
    g.stillFor(0.1); // not yet still long enough
    EXPECT_EQ(label(g, g.next(frame)), "b");
    g.stillFor(0.5);
    std::vector<std::string> seq;
    for (int i = 0; i < 4; ++i) seq.push_back(label(g, g.next(frame)));
    EXPECT_EQ(seq, (std::vector<std::string>{"c", "d", "d", "d"})); // budget 40, 80, 160, …
    g.interacted();
    EXPECT_EQ(label(g, g.next(frame)), "b");
}

TEST(QualityGovernor, HysteresisKeepsAFittingSettingRatherThanStepUpToTheBudgetsEdge) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    g.setHysteresis(0.1);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    g.setBudgetMs(30);
    EXPECT_EQ(label(g, g.next(frame)), "b");
    g.setBudgetMs(42); // c (40 ms) would use 95 % of it: stay on b
    EXPECT_EQ(label(g, g.next(frame)), "b");
    g.setBudgetMs(50); // c uses 80 %: step up
    EXPECT_EQ(label(g, g.next(frame)), "c");
    g.setBudgetMs(39); // c no longer fits: down at once
    EXPECT_EQ(label(g, g.next(frame)), "b");
}

TEST(QualityGovernor, TheSpeedAccuracySliderSpendsItsShareOfTheBudgetAboveTheCheapest) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    g.setBudgetMs(100);
    g.setHysteresis(0);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    g.setSpeedAccuracy(0);
    EXPECT_EQ(label(g, g.next(frame)), "a");
    g.setSpeedAccuracy(0.4); // 10 + 0.4·90 = 46 ms
    EXPECT_EQ(label(g, g.next(frame)), "c");
    g.setSpeedAccuracy(1);
    EXPECT_EQ(label(g, g.next(frame)), "d");
    EXPECT_THROW(g.setSpeedAccuracy(1.5), Error);
    EXPECT_THROW(g.setBudgetMs(0), Error);
    EXPECT_THROW(g.setBudgetMs(std::nan("")), Error);
}

TEST(QualityGovernor, BadTablesAreRefusedNamingTheComponentAndTheSetting) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    TradeTable t = knownFront();
    t.points[2].costMs = -1;
    try {
        g.setTables({t});
        FAIL() << "accepted a negative cost";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("skull.iso, setting 2 (a)"), std::string::npos) << e.what();
    }
    t = knownFront();
    t.points.clear();
    EXPECT_THROW(g.setTables({t}), Error);
    t = knownFront();
    t.points[0].errorDb = std::nan("");
    EXPECT_THROW(g.setTables({t}), Error);
    EXPECT_THROW(g.setTables({knownFront(), knownFront()}), Error);
    // An exact setting (infinite PSNR) is capped at the table's converged dB, so the mix stays finite.
    t = knownFront();
    t.points.push_back(pt("exact", 500, std::numeric_limits<double>::infinity()));
    g.setTables({t});
    const GovernorChoice c = g.chooseFor({{"skull.iso", 1000, 1}}, 1000);
    EXPECT_EQ(label(g, c), "exact");
    EXPECT_NEAR(c.predictedDb, t.convergedDb, 1e-9);
}

TEST(QualityGovernor, AResolutionKnobsErrorFollowsTheFramesSizeBetweenItsTwoMeasurements) {
    // "half" renders at half resolution: 24 dB at the table's pixels, 33 dB at 4× them. At the
    // table's size full-resolution b (20 ms, 28 dB) dominates it (22 ms); at 4× it is on the front.
    TradeTable t = knownFront();
    TradePoint half = pt("half", 22, 24);
    half.errorDb4x = 33;
    t.points.push_back(half);
    EXPECT_DOUBLE_EQ(errorAt(t, t.points.back(), 0), 24);
    EXPECT_DOUBLE_EQ(errorAt(t, t.points.back(), 1000), 24);
    EXPECT_NEAR(errorAt(t, t.points.back(), 2000), 28.5, 1e-9); // half way in log pixels
    EXPECT_DOUBLE_EQ(errorAt(t, t.points.back(), 4000), 33);
    EXPECT_DOUBLE_EQ(errorAt(t, t.points.back(), 16000), 42);   // extrapolated to 16×
    EXPECT_DOUBLE_EQ(errorAt(t, t.points.back(), 1e9), 42);     // then held
    EXPECT_DOUBLE_EQ(errorAt(t, t.points[0], 1e9), 25);         // a point without it: unchanged
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({t});
    // Budget 25 ms at the table's size (costs ×1): b. At 4× the pixels (costs ×4: b 80, half 88,
    // c 160 ms), budget 90: half.
    EXPECT_EQ(g.table("skull.iso")->points[std::size_t(g.chooseFor({{"skull.iso", 1000, 1}}, 25).point[0])].label, "b");
    EXPECT_EQ(g.table("skull.iso")->points[std::size_t(g.chooseFor({{"skull.iso", 4000, 1}}, 90).point[0])].label, "half");
    const auto front4 = paretoFront(t, 4000);
    EXPECT_NE(std::find(front4.begin(), front4.end(), int(t.points.size() - 1)), front4.end());
    const auto front1 = paretoFront(t, 1000);
    EXPECT_EQ(std::find(front1.begin(), front1.end(), int(t.points.size() - 1)), front1.end());
}

TEST(QualityGovernor, ASettingThatOverranWaitsBeforeItIsTriedAgainSoTheChoiceDoesNotFlipFlop) {
    QualityGovernor g;
    g.setInterpolation(0); // the measured points alone: the labels below are theirs
    g.setTables({knownFront()});
    g.setHysteresis(0);
    g.setFeedbackGain(1); // the scale is the last frame's measured/predicted
    g.setBudgetMs(42);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    GovernorChoice c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    g.observeFrame(c, 60); // c's first frame overran (a shader rebuild, say): not held against it
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "b");
    g.observeFrame(c, 20); // the scale back at 1: c is tried again at once
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    g.observeFrame(c, 41);
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    g.observeFrame(c, 50); // c overran on its second frame: 50 > 42
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "b"); // c now predicted at 50 ms
    g.observeFrame(c, 20);       // b as predicted: the scale is back at 1, c "fits" again
    int framesOnB = 1;
    for (;;) {
        c = g.next(frame);
        if (label(g, c) != "b") break;
        g.observeFrame(c, 20);
        ++framesOnB;
        ASSERT_LT(framesOnB, 100);
    }
    EXPECT_EQ(label(g, c), "c");
    EXPECT_EQ(framesOnB, int(QualityGovernor::kOverrunMemory)); // held for the memory (from the overrun), then tried again
}

// The pattern the real renderer showed under load (CI, QualityRender): the table underestimates
// the dear setting and overestimates the cheap one, so the one feedback scale rises after each
// dear frame and falls after each cheap one, and the choice alternates. No dear frame is ever a
// second frame, so the overrun memory must count a first frame that overran twice.
TEST(QualityGovernor, ASettingWhoseFirstFramesOverranTwiceIsHeldBackThoughTheChoiceAlternates) {
    QualityGovernor g;
    g.setInterpolation(0);
    g.setTables({knownFront()});
    g.setHysteresis(0);
    g.setFeedbackGain(1);
    g.setBudgetMs(42);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    GovernorChoice c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    g.observeFrame(c, 60); // c's first frame overran: maybe one-off work, tried again
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "b");
    g.observeFrame(c, 12); // b cheaper than its table says: the scale falls below 1
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    EXPECT_FALSE(g.heldBack(c.point));
    g.observeFrame(c, 60); // overran again on a first frame: held back now
    EXPECT_TRUE(g.heldBack(c.point));
    int framesOnB = 0;
    for (int f = 0; f < 20; ++f) {
        c = g.next(frame);
        if (label(g, c) == "b") ++framesOnB;
        g.observeFrame(c, label(g, c) == "b" ? 12 : 60);
    }
    EXPECT_EQ(framesOnB, 20) << "the choice went back to the setting that overran";
}

// The memory is of an overrun of the budget of its day: a setting that took 60 ms against a 42 ms
// budget is not held back from a 100 ms budget, and forgetting the feedback forgets it (the GUI
// suite failed in CI on this: settings that overran a 60 Hz budget in earlier tests, under load,
// were held back from the 1 s budget the test then set).
TEST(QualityGovernor, AnOverrunHoldsBackOnlyFromBudgetsItExceededAndIsForgottenWithTheFeedback) {
    QualityGovernor g;
    g.setInterpolation(0);
    g.setTables({knownFront()});
    g.setHysteresis(0);
    g.setFeedbackGain(0); // the tables alone
    g.setBudgetMs(42);
    const std::vector<ComponentDemand> frame{{"skull.iso", 1000, 1}};
    GovernorChoice c = g.next(frame);
    ASSERT_EQ(label(g, c), "c");
    g.observeFrame(c, 60);
    c = g.next(frame);
    g.observeFrame(c, 60); // a second frame of c over the budget: held back
    EXPECT_TRUE(g.heldBack(c.point, 42));
    EXPECT_TRUE(g.heldBack(c.point, 59));
    EXPECT_FALSE(g.heldBack(c.point, 61)) << "60 ms fits a 61 ms budget";
    const std::vector<int> cPoint = c.point;
    g.setBudgetMs(20); // b now
    c = g.next(frame);
    ASSERT_EQ(label(g, c), "b");
    g.setBudgetMs(42);
    c = g.next(frame);
    EXPECT_EQ(label(g, c), "b") << "c overran 42 ms lately: the step up waits";
    g.setBudgetMs(70); // c (40 ms by the table, 60 measured) fits 70: its overrun of 42 is no reason to stay on b
    c = g.next(frame);
    EXPECT_EQ(label(g, c), "c");
    EXPECT_TRUE(g.heldBack(cPoint, 42));
    g.resetFeedback();
    EXPECT_FALSE(g.heldBack(cPoint, 42)) << "forgotten with the feedback";
}

// Between measured sample distances: a budget between two measured costs buys a setting between
// them (cost ~ a + b/step, error linear in log step), never worse than the measured one below it,
// and the interpolated settings' cost and error lie between their neighbours'.
TEST(QualityGovernor, ABudgetBetweenTwoMeasuredSettingsBuysAnInterpolatedOneBetweenThem) {
    TradeTable t;
    t.component = "skull.fvr";
    t.pixels = 1000;
    t.source = "synthetic";
    // A ray caster: 20 ms overhead + 200 ms·mm / step; error 40 dB at 0.5 mm, 30 dB at 2 mm.
    for (double s : {0.5, 1.0, 2.0}) {
        TradePoint p;
        char b[32];
        std::snprintf(b, sizeof b, "%.2f mm, 1/1.5 resolution", s);
        p.label = b;
        p.knobs = {{"sample_mm", s}, {"image_sample", 1.5}};
        p.costMs = 20 + 200 / s;
        p.errorDb = 40 - 10 * std::log(s / 0.5) / std::log(4.0);
        t.points.push_back(p);
    }
    // Another group (full resolution) that must not be mixed with the first.
    TradePoint full;
    full.label = "1.00 mm";
    full.knobs = {{"sample_mm", 1.0}, {"image_sample", 1.0}};
    full.costMs = 500;
    full.errorDb = 38;
    t.points.push_back(full);

    const TradeTable d = interpolated(t, 3);
    ASSERT_EQ(d.points.size(), t.points.size() + 6); // 3 between 0.5 and 1, 3 between 1 and 2; none for the lone full-resolution point
    for (std::size_t i = t.points.size(); i < d.points.size(); ++i) {
        const TradePoint& p = d.points[i];
        EXPECT_EQ(p.knobs.at("interpolated"), 1);
        EXPECT_EQ(p.knobs.at("image_sample"), 1.5) << p.label;
        const double s = p.knobs.at("sample_mm");
        EXPECT_GT(s, 0.5);
        EXPECT_LT(s, 2.0);
        // cost exact for a + b/step, error exact for linear-in-log-step
        EXPECT_NEAR(p.costMs, 20 + 200 / s, 1e-9) << p.label;
        EXPECT_NEAR(p.errorDb, 40 - 10 * std::log(s / 0.5) / std::log(4.0), 1e-9) << p.label;
        EXPECT_NE(p.label.find("1/1.5 resolution (interpolated)"), std::string::npos) << p.label;
        char v[16];
        std::snprintf(v, sizeof v, "%.2f mm", s);
        EXPECT_EQ(p.label.rfind(v, 0), 0u) << p.label;
    }

    QualityGovernor g; // interpolates by default
    g.setTables({t});
    const std::vector<ComponentDemand> frame{{"skull.fvr", 1000, 1}};
    // 200 ms lies between 1 mm (220) and 2 mm (120): the measured choice would be 2 mm (30 dB).
    const GovernorChoice c = g.chooseFor(frame, 200);
    ASSERT_TRUE(c.fits);
    const TradePoint& p = g.table("skull.fvr")->points[std::size_t(c.point[0])];
    EXPECT_EQ(p.knobs.count("interpolated"), 1u) << p.label;
    EXPECT_LE(c.predictedMs, 200.0);
    EXPECT_GT(c.predictedMs, 150.0) << "a setting well below the budget: " << p.label;
    EXPECT_GT(c.predictedDb, 30.0 + 1.0) << p.label;
    EXPECT_LT(c.predictedDb, 35.0) << p.label;
    // Without interpolation the same budget rounds down to the measured 2 mm.
    QualityGovernor m;
    m.setInterpolation(0);
    m.setTables({t});
    EXPECT_EQ(m.table("skull.fvr")->points[std::size_t(m.chooseFor(frame, 200).point[0])].label, "2.00 mm, 1/1.5 resolution");
    // interpolated(…, 0) is the table itself
    EXPECT_EQ(interpolated(t, 0).points.size(), t.points.size());
}
