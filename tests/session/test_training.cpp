// SPDX-License-Identifier: GPL-2.0-or-later
// Training metrics, scores and the history on the synthetic head: scripted sessions whose answers
// are known (a circle cut at a known offset from the plan, a plunge of known depth past the inner
// table, a session that only idles), replays that recompute the same metrics, and a history
// that keeps unfinished and unreadable sessions and says why.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "app/training/history.h"
#include "app/training/metrics.h"
#include "app/training/report_html.h"
#include "app/training/score.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "tests/session/synthetic_head.h"

using namespace trephine;
using namespace trephine::training;
using namespace trephine::test;
namespace fs = std::filesystem;

namespace {

constexpr double kBurrRadius = 1.5; // options(): Round 3 mm

/// The whole craniotomy with the burr's outer edge `offsetMm` outside the planned circle (just
/// through the plate), then the flap lifted.
drill::Trajectory circleCut(const CraniotomySetup& s, double offsetMm) {
    const double radius = s.flap.radiusMm + offsetMm - kBurrRadius;
    return drill::makeFlapTrajectory(s.entry, s.outward, radius, (kPlateTop - kPlateBottom) + 0.3, 5.0);
}

SessionMetrics measure(const CraniotomySetup& setup, const drill::Trajectory& t, SessionOptions o = options()) {
    o.brain = false;
    SimulationSession s(setup, o);
    return computeMetrics(s, t);
}

/// The circle cut on the plan (measured once: several tests compare against it).
const SessionMetrics& onPlanCut() {
    static const SessionMetrics m = [] {
        const CraniotomySetup s = syntheticSetup();
        return measure(s, circleCut(s, 0.0));
    }();
    return m;
}

/// The tool held still 10 mm above the entry, drill off.
drill::Trajectory idle(const CraniotomySetup& s, double seconds) {
    drill::Trajectory t;
    for (int i = 0; i <= int(seconds * 100); ++i) {
        drill::TrajectorySample smp;
        smp.t = i * 0.01;
        smp.tip = s.entry + s.outward * 10.0;
        smp.orientation = drill::orientationOf(s.outward);
        t.samples.push_back(smp);
    }
    return t;
}

struct TempDir {
    fs::path path;
    TempDir() {
        path = fs::temp_directory_path() / ("trephine_training_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++));
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() { fs::remove_all(path); }
    static int& counter() {
        static int c = 0;
        return c;
    }
};

} // namespace

TEST(TrainingMetrics, ACircleCutAtAKnownOffsetFromThePlanGivesThatDeviation) {
    const CraniotomySetup setup = syntheticSetup();
    const SessionMetrics& onPlan = onPlanCut();
    const SessionMetrics outside = measure(setup, circleCut(setup, 2.0));
    for (const SessionMetrics* m : {&onPlan, &outside}) {
        EXPECT_TRUE(m->flapLifted) << m->report.text();
        ASSERT_TRUE(m->timeToFlapS);
        EXPECT_GT(*m->timeToFlapS, 0.9 * m->durationS) << "the lift is the script's last act";
        EXPECT_GE(m->outlineCutDeg, 355) << "cut through all round";
        ASSERT_TRUE(m->outlineMeanDevMm);
    }
    std::printf("outline deviation: on the plan %.2f mm mean, %.2f max; cut 2 mm outside %.2f mean, %.2f max; outside the disc "
                "%.0f vs %.0f mm³\n", *onPlan.outlineMeanDevMm, *onPlan.outlineMaxDevMm, *outside.outlineMeanDevMm, *outside.outlineMaxDevMm,
                onPlan.removedOutsideMm3, outside.removedOutsideMm3);
    // The outline (where half the plate's column is gone) lies on the burr's outer edge, within
    // the ball's rounding and half a voxel.
    EXPECT_LT(*onPlan.outlineMeanDevMm, 0.6);
    EXPECT_LT(*onPlan.outlineMaxDevMm, 1.2);
    EXPECT_NEAR(*outside.outlineMeanDevMm - *onPlan.outlineMeanDevMm, 2.0, 0.35);
    EXPECT_NEAR(*outside.outlineMaxDevMm, 2.0, 1.0);
    // Cut 2 mm outside the plan: bone outside the disc; on the plan, next to none.
    EXPECT_LT(onPlan.removedOutsideMm3, 0.15 * onPlan.removedInsideMm3) << onPlan.removedOutsideMm3 << " vs " << onPlan.removedInsideMm3;
    EXPECT_GT(outside.removedOutsideMm3, 3.0 * onPlan.removedOutsideMm3 + 20.0);
    EXPECT_TRUE(onPlan.breaches.empty()) << "0.3 mm through the plate is no breach";
    EXPECT_GT(onPlan.pathLengthMm, 5 * 2 * M_PI * (setup.flap.radiusMm - kBurrRadius)) << "five turns at least";
    // The map sees the same: cut through on the plan's circle, intact far outside it.
    const CutMap& c = onPlan.map;
    ASSERT_GT(c.n, 0);
    const int mid = c.n / 2, at = int((0.5 * c.n * c.cellMm + setup.flap.radiusMm - 0.7) / c.cellMm);
    EXPECT_GT(c.removedFraction(at, mid), 0.5f);
    EXPECT_LT(c.removedFraction(c.n - 2, mid), 0.05f);
}

TEST(TrainingMetrics, APlungeOfKnownDepthPastTheInnerTableIsOneBreachOfThatDepthThere) {
    const CraniotomySetup setup = syntheticSetup();
    const double depth = 2.5;
    const glm::dvec3 at = setup.entry + glm::dvec3(4, 0, 0); // inside the disc
    drill::Trajectory t;
    auto key = [&](double time, double z, std::uint32_t buttons) {
        drill::TrajectorySample s;
        s.t = time;
        s.tip = glm::dvec3(at.x, at.y, z);
        s.orientation = drill::orientationOf(setup.outward);
        s.buttons = buttons;
        t.samples.push_back(s);
    };
    // Down through the plate in 4 s, 1 s at the bottom, back out.
    for (int i = 0; i <= 400; ++i) key(i * 0.01, kPlateTop + 3.0 - (3.0 + (kPlateTop - kPlateBottom) + depth) * i / 400.0, 1);
    key(5.0, kPlateBottom - depth, 1);
    key(6.5, kPlateTop + 5.0, 0);
    const SessionMetrics m = measure(setup, t);
    ASSERT_EQ(m.breaches.size(), 1u) << m.report.text();
    std::printf("plunge %.1f mm past the inner table: breach %.2f mm deep, %.1f mm from the centre\n", depth, m.breaches[0].depthMm,
                m.breaches[0].radiusMm);
    EXPECT_NEAR(m.breaches[0].depthMm, depth, 0.5);
    EXPECT_NEAR(m.deepestMm, depth, 0.5);
    EXPECT_NEAR(m.breaches[0].radiusMm, 4.0, 1.0) << "where the plunge went in";
    EXPECT_GT(m.breaches[0].endS, m.breaches[0].startS + 0.5) << "it lasted while the burr was down";
    ASSERT_FALSE(m.events.empty());
    bool breachEvent = false;
    for (const Event& e : m.events) breachEvent |= e.kind == "breach";
    EXPECT_TRUE(breachEvent);
    EXPECT_FALSE(m.flapLifted);
    EXPECT_FALSE(m.timeToFlapS);
    // A shallower plunge stays under the threshold: the deepest is measured, no breach counted.
    drill::Trajectory shallow;
    for (const drill::TrajectorySample& s : t.samples) {
        drill::TrajectorySample x = s;
        x.tip.z = std::max(x.tip.z, kPlateBottom - 0.5);
        shallow.samples.push_back(x);
    }
    const SessionMetrics ms = measure(setup, shallow);
    EXPECT_TRUE(ms.breaches.empty()) << ms.deepestMm;
    EXPECT_LT(ms.deepestMm, 1.0);
}

TEST(TrainingMetrics, ASessionThatOnlyIdlesRemovesNothingAndIsIdleThroughout) {
    const CraniotomySetup setup = syntheticSetup();
    const drill::Trajectory t = idle(setup, 5.0);
    const SessionMetrics m = measure(setup, t);
    EXPECT_EQ(m.removedTotalMm3, 0.0);
    EXPECT_LT(m.removedInsideMm3, 1e-6);
    EXPECT_NEAR(m.idleS, m.durationS, 0.002);
    EXPECT_LT(m.pathLengthMm, 0.01);
    EXPECT_FALSE(m.outlineMeanDevMm) << "nothing cut: no outline";
    EXPECT_EQ(m.outlineCutDeg, 0);
    EXPECT_TRUE(m.breaches.empty());
    EXPECT_EQ(m.burrChanges, 0);
    // Against a reference that cut the flap: 0 on removal and on the flap; the path and the
    // forces, where idling is "better", score 100 — the overall is low, not high.
    const ScoreCard c = scoreSession(m, &onPlanCut(), "the scripted cut");
    for (const MetricScore& s : c.rows) {
        if (s.def.key == "removed_inside_mm3" || s.def.key == "time_to_flap_s" || s.def.key == "outline_cut_deg") {
            ASSERT_TRUE(s.score) << s.def.key;
            EXPECT_EQ(*s.score, 0.0) << s.def.key;
        }
        if (s.def.key == "idle_s") {
            ASSERT_TRUE(s.score);
            EXPECT_LT(*s.score, 100.0) << "idling 5 s against a reference that worked throughout";
        }
    }
    ASSERT_TRUE(c.overall);
    EXPECT_LT(*c.overall, 75.0);
    // The report's advice: the metrics that scored 0 come first, with what to do.
    const auto work = feedback(c, 3);
    ASSERT_EQ(work.size(), 3u);
    bool flapAdvice = false;
    for (const auto& [what, advice] : work) {
        EXPECT_FALSE(advice.empty());
        flapAdvice |= what.find("Time to flap") != std::string::npos || what.find("Circle cut through") != std::string::npos ||
                      what.find("inside the disc") != std::string::npos;
    }
    EXPECT_TRUE(flapAdvice) << work[0].first;
    EXPECT_TRUE(feedback(scoreSession(onPlanCut(), &onPlanCut(), "itself")).empty()) << "nothing to work on against itself";
}

TEST(TrainingMetrics, AReplayOfTheRecordingRecomputesTheSameMetricsAndScore) {
    const CraniotomySetup setup = syntheticSetup();
    const drill::Trajectory t = circleCut(setup, 1.0);
    // The recording as a session saves it (CSV), replayed twice in new sessions: the same.
    const drill::Trajectory back = drill::parseTrajectoryCsv(drill::trajectoryToCsv(t), "recording.csv");
    const SessionMetrics a = measure(setup, back), b = measure(setup, back);
    EXPECT_EQ(metricsToJson(a), metricsToJson(b));
    const SessionMetrics& ref = onPlanCut();
    const ScoreCard sa = scoreSession(a, &ref, "r"), sb = scoreSession(b, &ref, "r");
    ASSERT_TRUE(sa.overall);
    EXPECT_EQ(*sa.overall, *sb.overall);
    // The CSV's rounding (10 nm, 1e-7 of a quaternion) changes the metrics by next to nothing.
    const SessionMetrics direct = measure(setup, t);
    EXPECT_NEAR(*scoreSession(direct, &ref, "r").overall, *sa.overall, 0.5);
    // The JSON round trip keeps every metric (to its rounding).
    const SessionMetrics c = metricsFromJson(metricsToJson(a), "metrics.json");
    for (const auto& [k, v] : a.values()) {
        const auto w = c.values().at(k);
        ASSERT_EQ(bool(v), bool(w)) << k;
        if (v) EXPECT_NEAR(*v, *w, 1e-6 + 1e-9 * std::abs(*v)) << k;
    }
    EXPECT_EQ(c.map.beforeMm.size(), a.map.beforeMm.size());
    EXPECT_EQ(c.events.size(), a.events.size());
}

TEST(TrainingMetrics, ARecordingOfAnotherCaseOrAnEmptyOneIsRefusedByName) {
    const CraniotomySetup setup = syntheticSetup();
    drill::Trajectory far = idle(setup, 1.0);
    for (auto& s : far.samples) s.tip += glm::dvec3(400, 0, 0);
    try {
        measure(setup, far);
        FAIL() << "a recording 400 mm away was measured";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("another case"), std::string::npos) << e.what();
    }
    EXPECT_THROW(measure(setup, drill::Trajectory{}), Error);
}

TEST(TrainingScore, TheFormulaAtItsEdges) {
    MetricDef lower{"x", "x", "mm", Better::Lower, 1.0, 1.0, 1};
    EXPECT_EQ(*scoreMetric(lower, 2.0, 2.0), 100.0);
    EXPECT_EQ(*scoreMetric(lower, 1.0, 2.0), 100.0) << "better than the reference";
    EXPECT_NEAR(*scoreMetric(lower, 3.0, 2.0), 50.0, 1e-12);
    EXPECT_EQ(*scoreMetric(lower, 4.0, 2.0), 0.0) << "twice the reference";
    EXPECT_NEAR(*scoreMetric(lower, 0.5, 0.0), 50.0, 1e-12) << "a reference of 0: judged over the floor";
    EXPECT_EQ(*scoreMetric(lower, 1.0, 0.0), 0.0);
    EXPECT_EQ(*scoreMetric(lower, std::nullopt, 2.0), 0.0) << "missing where the reference has it";
    EXPECT_FALSE(scoreMetric(lower, 2.0, std::nullopt)) << "no reference: not scored";
    MetricDef higher{"y", "y", "mm³", Better::Higher, 1.0, 1.0, 0};
    EXPECT_NEAR(*scoreMetric(higher, 50.0, 200.0), 25.0, 1e-12);
    EXPECT_EQ(*scoreMetric(higher, 300.0, 200.0), 100.0);
    EXPECT_FALSE(scoreMetric(higher, 3.0, 0.0));
    MetricDef unscored{"z", "z", "", Better::Unscored, 1.0, 0.0, 0};
    EXPECT_FALSE(scoreMetric(unscored, 3.0, 1.0));
    // A session against itself scores 100 everywhere it is scored.
    const CraniotomySetup setup = syntheticSetup();
    const SessionMetrics m = measure(setup, circleCut(setup, 0.5));
    const ScoreCard c = scoreSession(m, &m, "itself");
    ASSERT_TRUE(c.overall);
    EXPECT_EQ(*c.overall, 100.0);
    const ScoreCard none = scoreSession(m, nullptr, "");
    EXPECT_FALSE(none.overall);
    for (const MetricScore& s : none.rows) EXPECT_FALSE(s.score) << s.def.key;
}

TEST(TrainingHistory, SessionsAreKeptInOrderAndUnfinishedOrBrokenOnesAreShownWithWhy) {
    const TempDir dir;
    const std::string caseDir = dir.path.string();
    const CraniotomySetup setup = syntheticSetup();
    const drill::Trajectory cut = circleCut(setup, 0.0), wide = circleCut(setup, 2.0);
    const SessionMetrics& a = onPlanCut();
    const SessionMetrics b = measure(setup, wide);
    SessionRecord ra{"2026-12-18T10:00:00Z", "2026-12-18T10:02:00Z", "synthetic", "T1", a, "{}", "<html></html>", &cut};
    SessionRecord rb{"2026-12-18T11:00:00Z", "2026-12-18T11:02:00Z", "synthetic", "T1", b, "{}", "<html></html>", &wide};
    const std::string fa = writeSessionFolder(caseDir, ra), fb = writeSessionFolder(caseDir, rb);
    EXPECT_TRUE(fs::exists(fs::path(fa) / "recording.csv"));
    EXPECT_TRUE(fs::exists(fs::path(fb) / "report.html"));
    // The same second again: a second folder, not an overwrite.
    const std::string fb2 = writeSessionFolder(caseDir, rb);
    EXPECT_NE(fb2, fb);
    // A corrupt entry, one from a newer Trephine, a killed session and a set-aside recording.
    fs::create_directories(fs::path(sessionsFolder(caseDir)) / "20261218T120000Z");
    writeTextAtomically((fs::path(sessionsFolder(caseDir)) / "20261218T120000Z" / "session.json").string(),
                        "{\"format\":\"trephine-session\",\"version\":1,\"started\":\"2026-12-18T12:00:00Z\"}");
    writeTextAtomically((fs::path(sessionsFolder(caseDir)) / "20261218T120000Z" / "metrics.json").string(), "{\"format\":\"trephine-session-me");
    fs::create_directories(fs::path(sessionsFolder(caseDir)) / "20261218T130000Z");
    writeTextAtomically((fs::path(sessionsFolder(caseDir)) / "20261218T130000Z" / "session.json").string(),
                        "{\"format\":\"trephine-session\",\"version\":7,\"started\":\"2026-12-18T13:00:00Z\"}");
    fs::create_directories(fs::path(caseDir) / "session_unfinished");
    writeTextAtomically((fs::path(caseDir) / "session_unfinished" / "session.json").string(), "{\"started\":\"2026-12-18T14:00:00Z\"}");
    writeTextAtomically((fs::path(caseDir) / "session_2026-12-18T09:00:00Z_unfinished_trajectory.csv").string(), drill::trajectoryToCsv(cut));
    const std::vector<HistoryEntry> h = listHistory(caseDir);
    ASSERT_EQ(h.size(), 7u);
    EXPECT_EQ(h[0].state, HistoryEntry::State::Unfinished) << "the set-aside one, oldest";
    EXPECT_EQ(h[1].folder, fa);
    EXPECT_EQ(h[1].state, HistoryEntry::State::Complete);
    ASSERT_TRUE(h[1].metrics);
    EXPECT_NEAR(*h[1].metrics->outlineMeanDevMm, *a.outlineMeanDevMm, 1e-2);
    EXPECT_EQ(h[2].state, HistoryEntry::State::Complete);
    EXPECT_EQ(h[3].state, HistoryEntry::State::Complete);
    EXPECT_EQ(h[4].state, HistoryEntry::State::Unreadable);
    EXPECT_NE(h[4].problem.find("metrics.json"), std::string::npos) << h[4].problem;
    EXPECT_EQ(h[5].state, HistoryEntry::State::Unreadable);
    EXPECT_NE(h[5].problem.find("newer Trephine"), std::string::npos) << h[5].problem;
    EXPECT_EQ(h[6].state, HistoryEntry::State::Unfinished);
    EXPECT_EQ(h[6].id, "session_unfinished");
    // The reference: none, then a session marked, then replaced by a scripted one.
    EXPECT_FALSE(readReference(caseDir));
    EXPECT_THROW(markReference(caseDir, h[4], "broken"), Error);
    markReference(caseDir, h[1], "expert A");
    auto ref = readReference(caseDir);
    ASSERT_TRUE(ref);
    EXPECT_EQ(ref->label, "expert A");
    EXPECT_FALSE(ref->scripted);
    EXPECT_EQ(ref->source, h[1].id);
    writeReference(caseDir, b, wide, "scripted wide cut (scripted)", true);
    ref = readReference(caseDir);
    ASSERT_TRUE(ref);
    EXPECT_TRUE(ref->scripted);
    EXPECT_NEAR(ref->metrics.removedOutsideMm3, b.removedOutsideMm3, 0.1);
    EXPECT_FALSE(fs::exists(fs::path(caseDir) / ".reference.old"));
    // The pages: every session listed, with why where it cannot be scored; the comparison.
    const std::string page = historyHtml("synthetic", h, &*ref);
    EXPECT_NE(page.find("unreadable"), std::string::npos);
    EXPECT_NE(page.find("newer Trephine"), std::string::npos);
    EXPECT_NE(page.find("did not end"), std::string::npos);
    EXPECT_NE(page.find("data:image/svg+xml;base64,"), std::string::npos);
    const std::string cmp = compareHtml("synthetic", h[1], h[2], &*ref);
    EXPECT_NE(cmp.find("Outline deviation, mean"), std::string::npos);
    EXPECT_EQ(findSession(caseDir, h[2].id).folder, h[2].folder);
    EXPECT_THROW(findSession(caseDir, "nope"), Error);
    EXPECT_EQ(latestSession(caseDir)->id, h[3].id);
}

TEST(TrainingReport, ThePageHasTheTableTheMapAndTheTimelineAndNeedsNoNetwork) {
    const CraniotomySetup setup = syntheticSetup();
    const SessionMetrics m = measure(setup, circleCut(setup, 1.0));
    const SessionMetrics& ref = onPlanCut();
    ReportPage p;
    p.caseName = "synthetic";
    p.sessionId = "20261218T100000Z";
    p.started = "2026-12-18T10:00:00Z";
    p.metrics = &m;
    p.card = scoreSession(m, &ref, "scripted (scripted)");
    p.snapshotNote = "no display";
    const std::string html = reportHtml(p);
    EXPECT_NE(html.find("Outline deviation, mean"), std::string::npos);
    EXPECT_NE(html.find("/ 100 overall"), std::string::npos);
    EXPECT_NE(html.find("What to work on"), std::string::npos) << "cut 1 mm outside: the outline and the bone outside score low";
    EXPECT_EQ(html.find("http://"), std::string::npos) << "nothing fetched (the SVGs' namespace is inside their base64)";
    EXPECT_EQ(html.find("https://"), std::string::npos);
    EXPECT_EQ(html.find("<script"), std::string::npos);
    const std::string map = cutMapSvg(m);
    EXPECT_NE(map.find("stroke-dasharray"), std::string::npos) << "the planned disc";
    EXPECT_NE(map.find("#ffd23f"), std::string::npos) << "the cut's outline";
    EXPECT_NE(map.find("#0d0f12"), std::string::npos) << "the opening";
    EXPECT_EQ(base64("Man"), "TWFu");
    EXPECT_EQ(base64("Ma"), "TWE=");
    EXPECT_EQ(base64("M"), "TQ==");
}
