// SPDX-License-Identifier: GPL-2.0-or-later
// The session layer on its own (no display, no case files): a synthetic head (a skull plate with
// air above and brain below, a brain block to touch) drilled, opened and touched by the same
// SimulationSession the GUI, the replays and the benchmarks drive.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <thread>

#include "app/session/simulation_session.h"
#include "simulation/common/error.h"
#include "simulation/devices/input_device.h"
#include "simulation/drill/bone_field.h"
#include "simulation/image/cell_crossing.h"
#include "simulation/image/ray_march.h"
#include "simulation/mesh/tet_mesh.h"
#include "tests/session/synthetic_head.h"
#include "tests/support/wait.h"

using namespace trephine;
using namespace trephine::session;
using trephine::test::waitFor;

namespace {

using namespace trephine::test;

/// 0.7 s pressing into the plate at the entry with the drill on (from 3 mm outside to 1.5 mm in
/// over the first 0.4 s).
drill::Trajectory pressInto(const CraniotomySetup& setup) {
    drill::Trajectory press;
    for (int i = 0; i <= 700; ++i) {
        drill::TrajectorySample smp;
        smp.t = i * 1e-3;
        smp.tip = setup.entry + setup.outward * (3.0 - std::min(1.0, smp.t / 0.4) * 4.5);
        smp.buttons = 1;
        press.samples.push_back(smp);
    }
    return press;
}

} // namespace

TEST(RayMarch, FirstCrossingIsExactAtAnyStepAndNeedsToStartOutsideWhenAsked) {
    const auto plane = [](const glm::dvec3& p) { return p.z <= 1.2345; }; // "inside": below z = 1.2345
    for (double step : {0.05, 0.4, 1.7}) {
        MarchOptions m;
        m.tMax = 10.0;
        m.step = step;
        m.bisections = 30;
        const auto t = firstCrossing({0, 0, 5}, {0, 0, -1}, m, plane);
        ASSERT_TRUE(t) << step;
        EXPECT_NEAR(*t, 5.0 - 1.2345, 1e-6) << step;
        m.bisections = 0; // the first inside sample
        EXPECT_NEAR(*firstCrossing({0, 0, 5}, {0, 0, -1}, m, plane), std::ceil((5.0 - 1.2345) / step) * step, 1e-9);
    }
    MarchOptions m;
    m.tMax = 10.0;
    m.step = 0.25;
    // A ray that starts inside: a hit at its start, or none until it has left when asked.
    EXPECT_EQ(*firstCrossing({0, 0, 0}, {0, 0, -1}, m, plane), 0.0);
    m.needOutsideFirst = true;
    EXPECT_FALSE(firstCrossing({0, 0, 0}, {0, 0, -1}, m, plane));
    // The last sample is tMax itself; a zero step or an empty range finds nothing.
    m.needOutsideFirst = false;
    m.tMax = 5.0 - 1.2345;
    m.step = 1.0;
    EXPECT_NEAR(*firstCrossing({0, 0, 5}, {0, 0, -1}, m, plane), 5.0 - 1.2345, 1e-12);
    m.step = 0.0;
    EXPECT_FALSE(firstCrossing({0, 0, 5}, {0, 0, -1}, m, plane));
}

TEST(RayMarch, FirstSpanTakesBothTablesAsOneAndGivesUpWhereNothingBegins) {
    // Two "tables" 2 mm thick with 1 mm of diploë between them, then soft tissue.
    const auto skull = [](const glm::dvec3& p) { return (p.z <= 0 && p.z > -2) || (p.z <= -3 && p.z > -5); };
    const auto span = firstSpan({0, 0, 0}, {0, 0, -1}, 0.0, 40.0, 0.1, 2.0, 3.0, skull);
    ASSERT_TRUE(span);
    EXPECT_NEAR(span->start, 0.0, 1e-9);
    EXPECT_NEAR(span->end, 4.9, 1e-9);
    EXPECT_FALSE(firstSpan({0, 0, 10}, {0, 0, -1}, 0.0, 40.0, 0.1, 2.0, 3.0, skull)) << "no bone within 3 mm of the start";
    EXPECT_TRUE(firstSpan({0, 0, 10}, {0, 0, -1}, 0.0, 40.0, 0.1, 2.0, 20.0, skull));
}

TEST(SessionSetup, ThePlanStartsOnTheBoneAndTheQuestionsOfTheHeadAreAnswered) {
    const CraniotomySetup s = syntheticSetup();
    ASSERT_TRUE(s.craniotomy);
    EXPECT_NEAR(s.entry.z, kPlateTop, 0.3) << "where the trajectory meets the bone, not the plan's skin entry";
    EXPECT_NEAR(glm::length(s.outward - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
    EXPECT_NEAR(skullThicknessMm(s), kPlateTop - kPlateBottom, 0.4);
    const auto surf = brainSurfaceUnderFlap(s);
    ASSERT_TRUE(surf);
    EXPECT_NEAR(surf->z, kBrainTop, 0.3);
    const CraniotomySetup none = syntheticSetup(false);
    EXPECT_FALSE(none.craniotomy);
    EXPECT_NE(none.note.find("no plan"), std::string::npos) << none.note;
    // A mask off the CT's grid is refused with what to do.
    ImageGeometry g = headGrid();
    g.dims.x -= 1;
    const std::string e = [&] {
        try {
            makeCraniotomySetup(none.ct, Image(g, std::vector<std::int16_t>(g.voxelCount(), 0)), std::nullopt, std::nullopt, false);
        } catch (const Error& x) {
            return std::string(x.what());
        }
        return std::string();
    }();
    EXPECT_NE(e.find("not on the CT's grid"), std::string::npos) << e;
}

namespace {

// A skull cap scanned with thick slices: a shell between radii 60 and 67 mm about (0, 0, −40),
// 0.5 mm pixels, 1.5 mm slices, bone 1200 HU inside soft tissue (40 HU) below and air above,
// across edges 0.7 mm wide (the scanner's blur).
Image scannedCap(double slice) {
    ImageGeometry g;
    g.spacing = {0.5, 0.5, slice};
    g.dims = {80, 80, int(std::ceil(24.0 / slice)) + 1};
    g.origin = {-20, -20, 8};
    std::vector<std::int16_t> hu(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const double r = glm::length(g.indexToPatient({i, j, k}) - glm::dvec3(0, 0, -40));
                const double bone = 0.5 * (std::tanh((r - 60.0) / 0.7) - std::tanh((r - 67.0) / 0.7));
                const double below = 0.5 * (1 - std::tanh((r - 60.0) / 0.7)); // soft tissue inside the cap
                hu[g.linearIndex(i, j, k)] = std::int16_t(std::lround(-1000 + 2200 * bone + 1040 * below));
            }
    return Image(g, std::move(hu), Modality::CT);
}

// Where a ray from above first meets the drawn skull (400 HU, exactly on the trilinear field,
// as the renderer's exact crossings find it) and the drill's bone (occupancy 0.5), in mm along it.
std::pair<double, double> drawnAndDrilled(const Image& ct, const drill::BoneField& bone, glm::dvec3 from, glm::dvec3 dir) {
    const ImageGeometry& g = ct.geometry();
    const glm::dvec3 o = g.patientToIndex(from), d = g.patientToIndex(from + dir) - o;
    const auto px = ct.pixels<std::int16_t>();
    double t = -1;
    if (!cellx::firstGridCrossing(g.dims, o, d, 0.0, 100.0, 400.0, [&](int i, int j, int k) { return double(px[g.linearIndex(i, j, k)]); }, t))
        t = -1;
    double a = 0, b = -1;
    for (double s = 0; s < 100.0; s += 0.01)
        if (bone.sample(from + dir * s) >= 0.5f) {
            b = s, a = s - 0.01;
            break;
        }
    for (int it = 0; it < 30 && b > 0; ++it) {
        const double m = 0.5 * (a + b);
        (bone.sample(from + dir * m) >= 0.5f ? b : a) = m;
    }
    return {t, b};
}

} // namespace

TEST(SessionSetup, TheDrillTouchesTheBoneThatIsDrawnWithTheSlicesRefined) {
    // The session drills and draws one CT: refined across slices, both the drill's bone and the
    // rendered surface come from it. Along rays onto the cap, the drawn surface (400 HU) and the
    // drill's (occupancy 0.5) agree; had only the picture been refined (the drill on the scan),
    // they would not.
    const Image scan = scannedCap(1.5);
    const RefinedImages r = refineCaseImages(scan, std::nullopt, std::nullopt, SliceReconstruction::BSpline);
    ASSERT_EQ(r.factor, 3);
    const CraniotomySetup s = makeCraniotomySetup(r.ct, std::nullopt, std::nullopt, std::nullopt, false);
    SimulationSession ses(s, options(), {});
    EXPECT_EQ(ses.drilledCt().geometry().dims, r.ct.geometry().dims) << "the session draws the refined CT";
    const drill::BoneField drilled(s.ct), scannedBone(scan);
    double worst = 0, worstMixed = 0;
    int rays = 0;
    for (double x = -12; x <= 12; x += 0.9)
        for (double y = -12; y <= 12; y += 1.1) {
            const glm::dvec3 from(x, y, 31.0), dir = glm::normalize(glm::dvec3(0.3, 0.1, -1.0));
            const auto [drawn, drill] = drawnAndDrilled(s.ct, drilled, from, dir);
            const auto [drawn2, drillScan] = drawnAndDrilled(s.ct, scannedBone, from, dir);
            if (drawn < 0 || drill < 0 || drillScan < 0) continue;
            worst = std::max(worst, std::abs(drawn - drill));
            worstMixed = std::max(worstMixed, std::abs(drawn - drillScan));
            ++rays;
        }
    std::printf("drawn vs drilled skull surface along %d rays: worst %.3f mm (the drill on the unrefined scan: %.3f mm)\n", rays, worst,
                worstMixed);
    ASSERT_GT(rays, 400);
    // Measured 0.12 mm (the drill's ramp is applied per voxel, then interpolated) vs 0.79 mm.
    EXPECT_LT(worst, 0.15) << "under a third of a pixel";
    EXPECT_GT(worstMixed, 3.0 * worst);
    EXPECT_STREQ(s.reconstructionNote().c_str(), ""); // the session layer's own setup records nothing; the loader does
}

TEST(Session, DrillLiftTheFlapTouchTheBrainAndReportInAReplay) {
    const CraniotomySetup setup = syntheticSetup();
    std::string summary;
    const drill::Trajectory t = flapTrajectory(setup, drill::standardBurr(1), 6.0, true, &summary);
    int loads = 0;
    SimulationSession s(setup, options(), [&] {
        ++loads;
        return brainBlock();
    });
    std::vector<drill::FlapResult> flaps;
    double brainOpenedAt = -1;
    const drill::SessionReport r = s.replay(t, [&](double time, const drill::TickResult&) {
        if (brainOpenedAt < 0 && s.brainActive()) brainOpenedAt = time;
    }, &flaps);
    EXPECT_TRUE(r.flapLifted) << r.text() << summary;
    EXPECT_GT(r.flapMm3, 0.5 * M_PI * 6.0 * 6.0 * (kPlateTop - kPlateBottom)) << r.text();
    ASSERT_FALSE(flaps.empty());
    EXPECT_EQ(loads, 1) << "the brain is read once, when the flap comes away";
    // No FEM while only drilling: the brain opens with the flap, at the lift.
    ASSERT_GE(brainOpenedAt, 0.0);
    EXPECT_GT(brainOpenedAt, 0.9 * (t.duration() - 10.0)) << "the touch is the last 8 s of the script";
    EXPECT_TRUE(r.brainSimulated) << r.text();
    EXPECT_GT(r.brainPeakForceN, 0.01) << r.text();
    EXPECT_GT(r.brainMaxDisplacementMm, 2.0) << r.text();
    EXPECT_GT(r.brainTouchS, 0.5) << r.text();
    // What the renderer shows: the drilled CT has lost bone inside the outline, kept it outside.
    s.takeBoneChanges();
    const Image& ct = s.drilledCt();
    EXPECT_LT(ct.samplePatient({0, 0, 0}, 0), 400.0) << "the flap is gone";
    EXPECT_GT(ct.samplePatient({12, 0, 0}, 0), 400.0) << "the skull beyond the outline stays";
    const auto& pos = s.brainPositionsNow();
    ASSERT_EQ(pos.size(), s.brainModel()->mesh.vertexCount());
    // The same script, a new session: the same report (deterministic).
    SimulationSession again(setup, options(), [] { return brainBlock(); });
    EXPECT_EQ(again.replay(t).toJson(), r.toJson());
}

TEST(Session, WithoutABrainModelTheBrainStaysStillAndTheSessionSaysSo) {
    SimulationSession s(syntheticSetup(), options());
    const drill::SessionReport r = s.replay(flapTrajectory(s.setup(), s.burr(), 6.0, false));
    EXPECT_TRUE(r.flapLifted) << r.text();
    EXPECT_FALSE(r.brainSimulated);
    EXPECT_FALSE(s.brainActive());
    // A loader that fails names why; the drilling's report is not lost.
    SimulationSession bad(syntheticSetup(), options(), []() -> BrainModel { throw Error("brain.vtu: truncated"); });
    const drill::SessionReport rb = bad.replay(flapTrajectory(bad.setup(), bad.burr(), 6.0, false));
    EXPECT_TRUE(rb.flapLifted);
    EXPECT_NE(bad.brainMessage().find("brain.vtu: truncated"), std::string::npos) << bad.brainMessage();
}

TEST(Session, ALiveSessionsRecordingReplaysToTheSameReport) {
    const CraniotomySetup setup = syntheticSetup();
    // Half a second pressing into the plate at the entry with the drill on.
    const drill::Trajectory press = pressInto(setup);
    SessionOptions o = options();
    o.durationS = 0.6;
    SimulationSession live(setup, o);
    devices::ScriptedDevice dev(press);
    live.start(dev, std::nullopt, press.samples.front().pose());
    long long deltas = 0;
    drill::VoxelBox box;
    while (live.running()) {
        const SessionUpdate u = live.update();
        deltas += u.boneDeltas;
        if (!u.bone.empty()) box = u.bone;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    live.stop();
    deltas += live.update().boneDeltas;
    const drill::SessionReport r = live.report();
    ASSERT_GT(r.boneRemovedMm3, 1.0) << r.text();
    EXPECT_GT(r.rateHz, 0.0) << "a live report has the loop's timing";
    EXPECT_GT(r.periodP50Us, 0.0);
    EXPECT_GT(deltas, 10) << "the drawing side got the drilled voxels";
    EXPECT_LT(live.drilledCt().samplePatient(setup.entry - setup.outward * 0.5, 0), 400.0) << "and wrote them into its CT";
    const drill::Trajectory& rec = live.recording();
    ASSERT_GT(rec.samples.size(), 400u);
    SimulationSession replay(setup, o);
    const drill::SessionReport rr = replay.replay(drill::parseTrajectoryCsv(drill::trajectoryToCsv(rec), "recording.csv"));
    EXPECT_NEAR(rr.boneRemovedMm3, r.boneRemovedMm3, 0.02 * r.boneRemovedMm3);
}

TEST(Session, AScriptHandsOverToTheLiveDeviceWhereItEnded) {
    const CraniotomySetup setup = syntheticSetup();
    drill::Trajectory script;
    for (int i = 0; i <= 200; ++i) {
        drill::TrajectorySample smp;
        smp.t = i * 1e-3;
        smp.tip = setup.entry + glm::dvec3(0.02 * i, 0, 6.0);
        script.samples.push_back(smp);
    }
    devices::ManualDevice mouse;
    SimulationSession s(setup, options());
    s.start(mouse, script);
    EXPECT_TRUE(s.scriptRunning());
    std::optional<drill::ToolPose> endedAt;
    ASSERT_TRUE(waitFor([&] {
        const SessionUpdate u = s.update();
        if (u.scriptEnded) endedAt = u.scriptEnded;
        return endedAt.has_value();
    }, 30.0)) << "the script's end is announced";
    EXPECT_NEAR(glm::length(endedAt->tip - script.samples.back().tip), 0.0, 1e-9);
    // The mouse takes over where the script left the tool, then moves it.
    devices::DeviceState m;
    m.pose = *endedAt;
    mouse.set(m);
    s.handOver();
    EXPECT_FALSE(s.scriptRunning());
    m.pose.tip += glm::dvec3(0, 3.0, 0);
    mouse.set(m);
    ASSERT_TRUE(waitFor([&] {
        const SessionUpdate u = s.update();
        return u.tick && glm::length(u.tick->tick.proxy.tip - m.pose.tip) < 1e-6;
    }, 30.0)) << "the live device drives the tool";
    s.stop();
}

TEST(Session, AFaultOrALostDevicePausesWithZeroForceUntilResumed) {
    const CraniotomySetup setup = syntheticSetup();
    // Resting 1 mm into the bone at the entry: the hand feels the surface.
    devices::ManualDevice mouse;
    devices::DeviceState m;
    m.pose = {setup.entry - setup.outward * 1.0, setup.outward};
    mouse.set(m);
    SimulationSession s(setup, options());
    s.start(mouse, std::nullopt, drill::ToolPose{setup.entry + setup.outward * 2.0, setup.outward});
    auto tick = [&](const std::function<bool(const haptics::HapticSnapshot&)>& f) {
        return waitFor([&] {
            const SessionUpdate u = s.update();
            return u.tick && f(*u.tick);
        }, 30.0);
    };
    ASSERT_TRUE(tick([](const auto& t) { return glm::length(t.tick.force) > 0.2; })) << "the bone pushes back";
    s.raiseFault("the brain simulation diverged: force is off");
    ASSERT_TRUE(tick([](const auto& t) { return t.paused; }));
    ASSERT_TRUE(tick([](const auto& t) { return t.paused && t.tick.force == glm::dvec3(0.0); }));
    s.resume();
    ASSERT_TRUE(tick([](const auto& t) { return !t.paused && glm::length(t.tick.force) > 0.2; })) << "back after resume";
    s.stop();
    // A device that disappears pauses the session the same way.
    drill::Trajectory hold;
    for (int i = 0; i <= 2; ++i) {
        drill::TrajectorySample smp;
        smp.t = i * 1.0;
        smp.tip = m.pose.tip;
        hold.samples.push_back(smp);
    }
    devices::ScriptedDevice lost(hold, 0.1);
    SimulationSession s2(setup, options());
    s2.start(lost, std::nullopt, m.pose);
    ASSERT_TRUE(waitFor([&] {
        const SessionUpdate u = s2.update();
        return u.tick && u.tick->paused && u.tick->tick.force == glm::dvec3(0.0);
    }, 30.0));
    s2.stop();
    EXPECT_GT(s2.report().faults, 0);
}

TEST(Session, ABadBurrIndexIsRefusedWithTheCatalogueSize) {
    SessionOptions o = options();
    o.burr = 42;
    try {
        SimulationSession s(syntheticSetup(), o);
        FAIL() << "burr 42 was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("burr 42"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("9 burrs"), std::string::npos) << e.what();
    }
}

TEST(Session, ALiveSessionJournalsItsRecordingAndAResumedOneGoesOnFromItsPrelude) {
    // The same press as above, recorded to a journal file as it happens; then a session resumed
    // from that journal (replayed, then live again) whose journal starts with it.
    const CraniotomySetup setup = syntheticSetup();
    const drill::Trajectory press = pressInto(setup);
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("trephine-journal-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    SessionOptions o = options();
    o.durationS = 0.6;
    o.journalPath = (dir / "first.csv").string();
    SimulationSession live(setup, o);
    devices::ScriptedDevice dev(press);
    live.start(dev, std::nullopt, press.samples.front().pose());
    ASSERT_TRUE(live.journal());
    while (live.running()) {
        live.update();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    live.stop();
    const drill::SessionReport r = live.report();
    ASSERT_GT(r.boneRemovedMm3, 1.0) << r.text();
    EXPECT_EQ(live.journal()->dropped(), 0);
    EXPECT_EQ(live.journal()->error(), "");
    // The file is the recording: every tick, times from 0, synced at the end.
    drill::RecordingEnd end;
    const drill::Trajectory rec = drill::readRecordingCsv(o.journalPath, end);
    EXPECT_FALSE(end.truncated);
    ASSERT_GT(rec.samples.size(), 550u);
    EXPECT_EQ(std::int64_t(rec.samples.size()), live.journal()->written());
    EXPECT_DOUBLE_EQ(rec.samples.front().t, 0.0);
    EXPECT_DOUBLE_EQ(live.journal()->lastSyncedTime(), rec.samples.back().t);
    EXPECT_EQ(live.recording().samples.size(), rec.samples.size()) << "recording() reads the journal back";
    // Replayed, it drills what the live session drilled.
    SimulationSession again(setup, options());
    EXPECT_NEAR(again.replay(rec).boneRemovedMm3, r.boneRemovedMm3, 0.02 * r.boneRemovedMm3);

    // Resumed: the journal replayed as a prelude, then live on; the new journal starts with the
    // prelude and its times go on increasing from its end.
    SessionOptions o2 = o;
    o2.journalPath = (dir / "resumed.csv").string();
    o2.durationS = 0.3;
    SimulationSession resumed(setup, o2);
    resumed.replay(rec);
    devices::ManualDevice still;
    devices::DeviceState st;
    st.pose = rec.samples.back().pose();
    st.connected = true;
    still.set(st);
    resumed.start(still);
    EXPECT_NEAR(resumed.journal()->timeOffset(), rec.samples.back().t + 1e-3, 1e-12);
    while (resumed.running()) {
        resumed.update();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    resumed.stop();
    const drill::Trajectory both = drill::readRecordingCsv(o2.journalPath, end);
    ASSERT_GT(both.samples.size(), rec.samples.size() + 200);
    for (std::size_t i = 0; i < rec.samples.size(); ++i) ASSERT_NEAR(both.samples[i].t, rec.samples[i].t, 1e-6) << i;
    EXPECT_GT(both.samples[rec.samples.size()].t, rec.samples.back().t);
    std::filesystem::remove_all(dir);
}

TEST(Session, TheBurrChosenMidSessionIsRecordedAndTheReplayChangesBurrsThere) {
    // Pressing with the default burr, then with the smallest one from 0.3 s: the recording says
    // which burr each tick had, and its replay (which starts with the default) removes what the
    // live session removed.
    const CraniotomySetup setup = syntheticSetup();
    const drill::Trajectory press = pressInto(setup);
    SessionOptions o = options();
    o.durationS = 0.6;
    SimulationSession live(setup, o);
    devices::ScriptedDevice dev(press);
    live.start(dev, std::nullopt, press.samples.front().pose());
    bool changed = false;
    while (live.running()) {
        live.update();
        if (!changed && live.loop()->sessionTime() >= 0.3) {
            live.setBurr(0);
            changed = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    live.stop();
    ASSERT_TRUE(changed);
    const drill::SessionReport r = live.report();
    const drill::Trajectory& rec = live.recording();
    ASSERT_GT(rec.samples.size(), 500u);
    const std::uint32_t first = (rec.samples.front().buttons & drill::kBurrBits) >> drill::kBurrShift;
    const std::uint32_t last = (rec.samples.back().buttons & drill::kBurrBits) >> drill::kBurrShift;
    EXPECT_EQ(first, std::uint32_t(o.burr + 1)) << "the burr it started with";
    EXPECT_EQ(last, 1u) << "the burr chosen mid-session (index 0)";
    EXPECT_EQ(rec.samples.back().buttons & 1u, 1u) << "the drill button stays as it was";
    SimulationSession replay(setup, o);
    const drill::SessionReport rr = replay.replay(drill::parseTrajectoryCsv(drill::trajectoryToCsv(rec), "recording.csv"));
    EXPECT_NEAR(rr.boneRemovedMm3, r.boneRemovedMm3, 0.02 * r.boneRemovedMm3);
    EXPECT_EQ(replay.drill().burr().radius, drill::standardBurr(0).geometry().radius) << "the replay ends with the burr the session ended with";
}

TEST(Session, ALiveSessionMeasuresItsBrainRegionAndReportsTheChoiceAReplayDoesNot) {
    // Pass: a live session with the brain open from the start and the region to be chosen
    // measures the candidates (here one, forced: the whole brain) and says which it runs, with
    // its speed, in its brain message and its report; a replay of the same options keeps the
    // fixed region (no clock in a replay) and reports no choice.
    const CraniotomySetup setup = syntheticSetup();
    SessionOptions o = options();
    o.durationS = 0.3;
    o.openBrainAtStart = true;
    o.chooseBrainRegion = true;
    o.regionChoice.forcedRadiusMm = 0.0;
    o.regionChoice.batches = 3;
    o.regionChoice.warmupBatches = 1;
    const drill::Trajectory press = pressInto(setup);
    SimulationSession live(setup, o, [] { return brainBlock(); });
    devices::ScriptedDevice dev(press);
    live.start(dev, std::nullopt, press.samples.front().pose());
    while (live.running()) {
        live.update();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    live.stop();
    ASSERT_TRUE(live.regionChoice().has_value());
    const brainsim::RegionChoice& c = *live.regionChoice();
    EXPECT_TRUE(c.forced);
    EXPECT_EQ(c.radiusMm, 0.0);
    ASSERT_EQ(c.measured.size(), 1u);
    EXPECT_GT(c.measured[0].realTimeFactor, 0.0);
    EXPECT_EQ(c.elements, c.brainElements);
    EXPECT_NE(live.brainMessage().find("brain FEM: the whole brain"), std::string::npos) << live.brainMessage();
    const drill::SessionReport r = live.report();
    EXPECT_NE(r.femChoice.find("real time measured at start (forced)"), std::string::npos) << r.femChoice;
    EXPECT_NE(r.toJson().find("\"fem_choice\": \"brain FEM: the whole brain"), std::string::npos) << r.toJson();
    EXPECT_NE(r.text().find("brain FEM: the whole brain"), std::string::npos) << r.text();
    // The live brain may take the batch before's read-back (a GPU's: the host queues the next
    // batch meanwhile); a replay's forces stay batch-aligned on every backend.
    ASSERT_NE(live.brainSimulator(), nullptr);
    EXPECT_TRUE(live.brainSimulator()->params().forceOneBatchLate);
    SimulationSession replay(setup, o, [] { return brainBlock(); });
    const drill::SessionReport rr = replay.replay(press);
    EXPECT_FALSE(replay.regionChoice().has_value());
    EXPECT_TRUE(rr.femChoice.empty()) << rr.femChoice;
    ASSERT_NE(replay.brainSimulator(), nullptr);
    EXPECT_FALSE(replay.brainSimulator()->params().forceOneBatchLate);
}
