// SPDX-License-Identifier: GPL-2.0-or-later
// The craniotomy core: bone removal against the burr's swept volume, the proxy never inside bone,
// contact normals, force continuity and clamp, trajectories, HID reports, replay determinism,
// device loss in the haptic loop.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <functional>
#include <atomic>
#include <mutex>
#include <thread>

#include "simulation/devices/hid_device.h"
#include "tests/support/fake_hid.h"
#include "tests/support/wait.h"
#include "simulation/devices/input_device.h"
#include "simulation/devices/spacemouse.h"
#include "simulation/drill/session.h"
#include "simulation/fem/tled.h"
#include "simulation/haptics/haptic_loop.h"
#include "simulation/mesh/tet_mesh.h"

using namespace trephine;
using namespace trephine::drill;
using trephine::fem::FemOptions;
using trephine::fem::FemState;
using trephine::fem::Tissue;
using trephine::fem::TledSolver;
using trephine::fem::buildTledModel;

namespace {

ImageGeometry grid(int n, double spacing) {
    ImageGeometry g;
    g.dims = glm::ivec3(n);
    g.spacing = glm::dvec3(spacing);
    g.origin = glm::dvec3(-0.5 * spacing * (n - 1));
    return g;
}

// Bone below the plane z = top (patient mm), a linear ramp one voxel wide around it.
BoneField slab(int n, double spacing, double top) {
    const ImageGeometry g = grid(n, spacing);
    std::vector<float> occ(g.voxelCount());
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                occ[g.linearIndex(i, j, k)] = float(std::clamp(0.5 + (top - g.indexToPatient({i, j, k}).z) / spacing, 0.0, 1.0));
    return BoneField(g, std::move(occ));
}

// A ball of bone of radius R about the origin, its edge blurred over three voxels (as a CT's is
// by the scanner; a one-voxel ramp clamped at the corners of cells is not a smooth field).
BoneField ball(int n, double spacing, double R) {
    const ImageGeometry g = grid(n, spacing);
    std::vector<float> occ(g.voxelCount());
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                occ[g.linearIndex(i, j, k)] =
                    float(std::clamp(0.5 + (R - glm::length(g.indexToPatient({i, j, k}))) / (3 * spacing), 0.0, 1.0));
    return BoneField(g, std::move(occ));
}

std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no error)";
}

bool has(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

ToolPose down(const glm::dvec3& tip) { return {tip, {0, 0, 1}}; } // pointing down, handle up

double angleDeg(const glm::dvec3& a, const glm::dvec3& b) {
    return glm::degrees(std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)));
}

} // namespace

TEST(DrillBurr, SignedDistancesHaveTheirTipAtTheOriginAndTheirRadius) {
    for (BurrKind k : {BurrKind::Round, BurrKind::Acorn, BurrKind::Cylinder}) {
        BurrGeometry b{k, 2.0};
        EXPECT_NEAR(b.sdf({0, 0, 0}), 0.0, 1e-9) << int(k) << ": the tip";
        EXPECT_LT(b.sdf(b.centre()), 0.0);
        double widest = 0;
        std::vector<glm::dvec3> pts, nrm;
        b.shell(0.2, pts, nrm);
        ASSERT_GT(pts.size(), 200u);
        for (std::size_t i = 0; i < pts.size(); ++i) {
            EXPECT_NEAR(b.sdf(pts[i]), 0.0, 1e-6);
            widest = std::max(widest, std::hypot(pts[i].x, pts[i].y));
            EXPECT_GT(glm::dot(nrm[i], pts[i] - b.centre()), 0.0) << "normals point outward";
        }
        EXPECT_NEAR(widest, 2.0, 0.02);
    }
}

TEST(Drill, RemovedVolumeIsTheBurrsSweptVolumeAndNothingOutside) {
    // Slab top at z = 0, 0.5 mm voxels; a 4 mm round burr presses 2 mm in, then runs 8 mm along x.
    const double h = 0.5;
    BoneField bone = slab(64, h, 0.0);
    const double before = bone.boneVolume();
    const BoneField original = bone;
    DrillSimulator sim(bone);
    sim.setBurr({BurrKind::Round, 2.0});
    sim.reset(down({-4, 0, 2}));
    std::vector<glm::dvec3> centres;
    const double dt = 1e-3;
    for (int k = 0; k < 12000; ++k) {
        const double t = k * dt;
        glm::dvec3 tip(-4, 0, 2.0 - std::min(1.0, t / 2.0) * 4.0); // device 2 mm below the surface
        if (t > 3.0) tip.x = -4 + std::min(1.0, (t - 3.0) / 8.0) * 8.0;
        const TickResult r = sim.step(down(tip), dt, true);
        ASSERT_FALSE(r.fault);
        centres.push_back(r.proxy.toWorld(sim.burr().centre()));
    }
    const double removed = before - bone.boneVolume();
    EXPECT_NEAR(sim.stats().removedMm3, removed, 1e-6 * before);
    // The swept volume of the proxy's burr inside the bone, on a 4× finer grid.
    const double fine = h / 4, r = 2.0;
    double swept = 0;
    for (double z = -4; z <= 1.0; z += fine)
        for (double y = -2.5; y <= 2.5; y += fine)
            for (double x = -6.5; x <= 6.5; x += fine) {
                const glm::dvec3 p(x, y, z);
                bool in = false;
                for (std::size_t i = 0; i < centres.size() && !in; i += 10) in = glm::length(p - centres[i]) <= r;
                if (in) swept += std::clamp(0.5 - z / h, 0.0, 1.0) * fine * fine * fine; // the bone there
            }
    std::printf("removed %.2f mm³, swept bone %.2f mm³, proxy reached depth %.2f mm\n", removed, swept,
                centres.back().z - r);
    ASSERT_GT(swept, 20.0);
    EXPECT_NEAR(removed, swept, 0.05 * swept);
    // No bone removed farther than a voxel from the swept region.
    int outside = 0;
    const glm::ivec3 d = bone.dims();
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                if (original.at(i, j, k) - bone.at(i, j, k) < 1e-4f) continue;
                const glm::dvec3 p = bone.toPatient({i, j, k});
                double best = 1e9;
                for (std::size_t c = 0; c < centres.size(); c += 5) best = std::min(best, glm::length(p - centres[c]));
                outside += best > r + h;
            }
    EXPECT_EQ(outside, 0);
}

TEST(Drill, ProxyNeverEndsInsideBoneEvenWhenTheDevicePlungesThroughThinBone) {
    // A plate 1.5 mm thick (z in [-1.5, 0]) and a device that jumps 8 mm down in one tick.
    const double h = 0.5;
    const ImageGeometry g = grid(48, h);
    std::vector<float> occ(g.voxelCount());
    for (int k = 0; k < 48; ++k)
        for (int j = 0; j < 48; ++j)
            for (int i = 0; i < 48; ++i) {
                const double z = g.indexToPatient({i, j, k}).z;
                occ[g.linearIndex(i, j, k)] = float(std::clamp(0.5 + (0.75 - std::abs(z + 0.75)) / h, 0.0, 1.0));
            }
    BoneField bone(g, std::move(occ));
    DrillSimulator sim(bone);
    sim.setBurr({BurrKind::Round, 1.5});
    sim.reset(down({0, 0, 3}));
    const TickResult jump = sim.step(down({0, 0, -5}), 1e-3, false);
    EXPECT_LE(sim.penetration(sim.proxy()), 1e-3);
    EXPECT_GT(jump.proxy.tip.z, -0.5) << "the proxy stays on top of the plate";
    EXPECT_TRUE(jump.contact);
    // Wander around pressing in, drill off: never inside.
    double worst = -1;
    for (int k = 0; k < 3000; ++k) {
        const double t = k * 1e-3;
        const glm::dvec3 tip(4 * std::sin(3 * t), 3 * std::cos(2 * t), -1.5 - std::sin(7 * t));
        sim.step({tip, glm::normalize(glm::dvec3(0.3 * std::sin(t), 0.2, 1))}, 1e-3, false);
        worst = std::max(worst, sim.penetration(sim.proxy()));
    }
    EXPECT_LE(worst, 1e-3) << "deepest shell point past the contact level (occupancy)";
}

TEST(Drill, ContactNormalsOnASphereAreRadialWithinTwoDegrees) {
    const double h = 0.5, R = 12;
    BoneField bone = ball(64, h, R);
    double worst = 0;
    for (int i = 0; i < 26; ++i) {
        const double th = std::acos(1 - 2 * (i + 0.5) / 26), ph = 2.4 * i;
        const glm::dvec3 u(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        DrillSimulator sim(bone);
        sim.setBurr({BurrKind::Round, 2.0});
        // Tool pointing at the centre (axis outward), starting 3 mm off the surface.
        sim.reset({u * (R + 3.0), u});
        TickResult r;
        for (int k = 0; k < 60; ++k) r = sim.step({u * (R + 3.0 - 0.1 * k), u}, 1e-3, false);
        ASSERT_TRUE(r.contact) << i;
        // Sphere on sphere: the true normal runs from the ball's centre through the burr's.
        const glm::dvec3 c = r.proxy.toWorld(sim.burr().centre());
        worst = std::max(worst, angleDeg(r.normal, c));
        EXPECT_LT(angleDeg(c, u), 10.0) << "the burr stays where it was pushed";
    }
    std::printf("worst contact normal error %.3f°\n", worst);
    EXPECT_LT(worst, 2.0);
}

TEST(Drill, ForceIsContinuousAcrossVoxelsAndClamped) {
    const double h = 0.5;
    BoneField bone = slab(64, h, 0.0);
    DrillParams p;
    p.maxForceN = 3.0;
    DrillSimulator sim(bone, p);
    sim.setBurr({BurrKind::Round, 2.0});
    sim.reset(down({-8, 0.13, 1}));
    // Press 1 mm below the surface, then slide 12 mm along x (24 voxel boundaries) at 10 mm/s.
    TickResult r;
    for (int k = 0; k < 400; ++k) r = sim.step(down({-8, 0.13, 1.0 - std::min(1.0, k / 200.0) * 2.0}), 1e-3, false);
    ASSERT_TRUE(r.contact);
    double prev = glm::length(r.force), worstJump = 0, minF = 1e9, maxF = 0;
    for (int k = 0; k < 1200; ++k) {
        r = sim.step(down({-8 + 0.01 * k, 0.13, -1.0}), 1e-3, false);
        const double f = glm::length(r.force);
        worstJump = std::max(worstJump, std::abs(f - prev));
        minF = std::min(minF, f), maxF = std::max(maxF, f);
        prev = f;
    }
    std::printf("sliding: |F| %.3f..%.3f N, largest tick-to-tick change %.4f N\n", minF, maxF, worstJump);
    EXPECT_GT(minF, 0.3);
    EXPECT_LT(worstJump, 0.05) << "no steps at voxel boundaries";
    EXPECT_LT(maxF - minF, 0.15);
    // Pressing 20 mm in: the clamp holds.
    for (int k = 0; k < 100; ++k) r = sim.step(down({4, 0.13, -20.0}), 1e-3, false);
    EXPECT_NEAR(glm::length(r.force), 3.0, 1e-9);
    // Faults: non-finite input gives zero force.
    const TickResult bad = sim.step(down({NAN, 0, 0}), 1e-3, true);
    EXPECT_TRUE(bad.fault);
    EXPECT_EQ(glm::length(bad.force), 0.0);
}

TEST(Drill, ReplayIsDeterministic) {
    auto run = [] {
        BoneField bone = slab(64, 0.5, 0.0);
        DrillSimulator sim(bone);
        sim.setBurr({BurrKind::Acorn, 3.0});
        sim.setCraniotomy(Craniotomy{{0, 0, 0}, {0, 0, 1}, 4.0});
        const Trajectory t = makeCraniotomyTrajectory({0, 0, 0}, {0, 0, 1}, 5.0, 1.5, 1.5, 1000.0, 1);
        return replaySession(sim, t, 1000.0, true, "Acorn 6 mm").toJson();
    };
    const std::string a = run(), b = run();
    EXPECT_EQ(a, b);
    EXPECT_NE(a.find("\"bone_removed_mm3\""), std::string::npos);
    // The outline of radius 5 lies outside a 4 mm craniotomy: some removal is flagged outside.
    EXPECT_EQ(a.find("\"removed_outside_craniotomy_mm3\": 0.000"), std::string::npos) << a;
}

TEST(Trajectory, CsvRoundTripsAndBadFilesNameTheLineAndProblem) {
    const Trajectory t = makeCraniotomyTrajectory({1, 2, 3}, {0, 0.6, 0.8}, 10, 2, 0.05, 1000);
    const Trajectory back = parseTrajectoryCsv(trajectoryToCsv(t), "t.csv");
    ASSERT_EQ(back.samples.size(), t.samples.size());
    EXPECT_NEAR(glm::length(back.samples[20].tip - t.samples[20].tip), 0.0, 1e-4);
    EXPECT_NEAR(angleDeg(back.samples[20].pose().axis, glm::dvec3(0, 0.6, 0.8)), 0.0, 1e-3);
    EXPECT_NEAR(glm::length(back.at(0.0105).tip - 0.5 * (t.samples[10].tip + t.samples[11].tip)), 0.0, 1e-4);
    const std::string head = "t,x,y,z,qw,qx,qy,qz,buttons\n";
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv("t,x,y,z,qw,qx,qy\n0,0,0,0,1,0,0\n", "a.csv"); });
        EXPECT_TRUE(has(e, "a.csv")) << e;
        EXPECT_TRUE(has(e, "qz, buttons")) << e;
    }
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv(head + "0,0,0,0,1,0,0,0,0\n0,1,0,0,1,0,0,0,1\n", "b.csv"); });
        EXPECT_TRUE(has(e, "line 3")) << e;
        EXPECT_TRUE(has(e, "does not increase")) << e;
    }
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv(head + "0,0,0,0,1,0,0,0,0\n1,nan,0,0,1,0,0,0,1\n", "c.csv"); });
        EXPECT_TRUE(has(e, "line 3")) << e;
    }
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv(head + "0,0,0,0,1,0,0,0,0\n1,0,0\n", "d.csv"); });
        EXPECT_TRUE(has(e, "line 3")) << e;
        EXPECT_TRUE(has(e, "no value")) << e;
    }
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv(head + "0,0,0,0,0,0,0,0,0\n1,0,0,0,1,0,0,0,0\n", "e.csv"); });
        EXPECT_TRUE(has(e, "quaternion is zero")) << e;
    }
    {
        const std::string e = errorOf([&] { parseTrajectoryCsv("", "f.csv"); });
        EXPECT_TRUE(has(e, "empty")) << e;
    }
    {
        // A 290-digit coordinate (fuzz_trajectory_csv): parsed, it could not be written back into
        // a line and corrupted the next one; now it is refused as out of range.
        const std::string e = errorOf([&] { parseTrajectoryCsv(head + "0,0,0,0,1,0,0,0,0\n1," + std::string(290, '2') + ",0,0,1,0,0,0,0\n", "g.csv"); });
        EXPECT_TRUE(has(e, "line 3")) << e;
        EXPECT_TRUE(has(e, "out of range")) << e;
        Trajectory far = t;
        far.samples[3].tip.x = 1e200;
        EXPECT_TRUE(has(errorOf([&] { trajectoryToCsv(far); }), "does not fit")) << "the writer refuses what it cannot print";
    }
    {
        const std::string e = errorOf([&] { readTrajectoryCsv("/nonexistent/x.csv"); });
        EXPECT_TRUE(has(e, "/nonexistent/x.csv")) << e;
    }
}

TEST(SpaceMouse, ParsesBothReportLayoutsAndButtons) {
    using namespace trephine::devices;
    SpaceMouseState s;
    // Older layout: translation (x 100, y −50, z 350), then rotation (−350, 0, 12).
    const std::uint8_t t1[7] = {1, 100, 0, 0xce, 0xff, 0x5e, 0x01};
    const std::uint8_t r2[7] = {2, 0xa2, 0xfe, 0, 0, 12, 0};
    ASSERT_TRUE(parseSpaceMouseReport(t1, sizeof t1, s));
    ASSERT_TRUE(parseSpaceMouseReport(r2, sizeof r2, s));
    EXPECT_EQ(s.translation, glm::ivec3(100, -50, 350));
    EXPECT_EQ(s.rotation, glm::ivec3(-350, 0, 12));
    // Newer layout: all six axes in report 1.
    const std::uint8_t n1[13] = {1, 1, 0, 2, 0, 3, 0, 0xfc, 0xff, 0xfb, 0xff, 0xfa, 0xff};
    ASSERT_TRUE(parseSpaceMouseReport(n1, sizeof n1, s));
    EXPECT_EQ(s.translation, glm::ivec3(1, 2, 3));
    EXPECT_EQ(s.rotation, glm::ivec3(-4, -5, -6));
    const std::uint8_t b3[3] = {3, 0x03, 0x00};
    ASSERT_TRUE(parseSpaceMouseReport(b3, sizeof b3, s));
    EXPECT_EQ(s.buttons, 3u);
    const std::uint8_t shortReport[3] = {1, 0, 0}, unknown[7] = {9, 0, 0, 0, 0, 0, 0};
    EXPECT_FALSE(parseSpaceMouseReport(shortReport, sizeof shortReport, s));
    EXPECT_FALSE(parseSpaceMouseReport(unknown, sizeof unknown, s));
    EXPECT_FALSE(parseSpaceMouseReport(nullptr, 0, s));
    EXPECT_EQ(s.reports, 4);
    EXPECT_TRUE(isSpaceMouse(0x046d, 0xc626));
    EXPECT_TRUE(isSpaceMouse(0x256f, 0xc635));
    EXPECT_FALSE(isSpaceMouse(0x046d, 0xc077)); // a Logitech mouse
    // Rate control: full push along +x for 0.5 s at 40 mm/s moves 20 mm; the dead zone holds still.
    SpaceMouseState push;
    push.translation = {350, 5, -8};
    const drill::ToolPose p = integrateRate({{0, 0, 0}, {0, 0, 1}}, push, 0.5);
    EXPECT_NEAR(p.tip.x, 20.0, 1e-9);
    EXPECT_EQ(p.tip.y, 0.0);
    EXPECT_EQ(p.tip.z, 0.0);
}

TEST(HapticLoop, ALostDeviceCutsTheForceInItsTickAndPausesUntilResumed) {
    BoneField bone = slab(48, 0.5, 0.0);
    DrillSimulator sim(bone);
    sim.setBurr({BurrKind::Round, 2.0});
    sim.reset(down({0, 0, 3}));
    // Press into the bone; the device disappears at 0.15 s.
    Trajectory t;
    for (int k = 0; k <= 400; ++k) {
        TrajectorySample s;
        s.t = k * 1e-3;
        s.tip = {0, 0, 3.0 - std::min(1.0, k / 100.0) * 4.0};
        t.samples.push_back(s);
    }
    devices::ScriptedDevice dev(t, 0.15);
    haptics::HapticLoop loop(sim, dev);
    loop.setDuration(0.3);
    loop.start();
    while (loop.running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    loop.stop();
    EXPECT_TRUE(loop.paused());
    EXPECT_EQ(glm::length(dev.lastForce()), 0.0) << "no force once the device is gone";
    EXPECT_GT(sim.stats().faults, 100);
    EXPECT_GT(sim.stats().contactTicks, 20) << "it was pressing before";
    haptics::HapticSnapshot last;
    ASSERT_TRUE(loop.latest(last));
    EXPECT_TRUE(last.paused);
    EXPECT_EQ(glm::length(last.tick.force), 0.0);
    EXPECT_GT(loop.timing().periodUs.size(), 200u);
}

TEST(TripleBuffer, TheReaderGetsTheNewestAndNothingTwice) {
    haptics::TripleBuffer<int> b;
    int v = -1;
    EXPECT_FALSE(b.read(v));
    b.write(1);
    b.write(2);
    ASSERT_TRUE(b.read(v));
    EXPECT_EQ(v, 2);
    EXPECT_FALSE(b.read(v));
    std::thread w([&] {
        for (int i = 3; i < 200000; ++i) b.write(i);
    });
    int last = 2;
    while (last < 199999) {
        if (b.read(v)) {
            ASSERT_GT(v, last) << "values arrive in order, never torn or repeated";
            last = v;
        }
    }
    w.join();
}

TEST(HapticLoop, ALiveSessionsRecordingReplaysToTheSameResult) {
    const Trajectory script = makeCraniotomyTrajectory({0, 0, 0}, {0, 0, 1}, 3.0, 2.0, 1.0, 1000.0, 1, 3.0);
    BoneField bone = slab(48, 0.5, 0.0);
    DrillSimulator sim(bone);
    sim.setBurr({BurrKind::Round, 2.0});
    sim.reset(script.samples.front().pose());
    devices::ScriptedDevice dev(script);
    haptics::HapticLoop loop(sim, dev);
    loop.setRecording(true);
    loop.setDuration(1.0);
    loop.start();
    while (loop.running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    loop.stop();
    ASSERT_GT(sim.stats().removedMm3, 0.1);
    const Trajectory rec = parseTrajectoryCsv(trajectoryToCsv(loop.recording()), "recording.csv");
    ASSERT_GT(rec.samples.size(), 500u);
    BoneField again = slab(48, 0.5, 0.0);
    DrillSimulator replay(again);
    replay.setBurr({BurrKind::Round, 2.0});
    replaySession(replay, rec, 1000.0, false, "Round 4 mm");
    EXPECT_NEAR(replay.stats().removedMm3, sim.stats().removedMm3, 0.01 * sim.stats().removedMm3);
}

namespace {
// A skull-like plate: bone for |z| ≤ 3 mm (ramps one voxel wide), on a 0.5 mm grid 40 mm wide.
BoneField plate() {
    const ImageGeometry g = grid(80, 0.5);
    std::vector<float> occ(g.voxelCount());
    for (int k = 0; k < 80; ++k)
        for (int j = 0; j < 80; ++j)
            for (int i = 0; i < 80; ++i)
                occ[g.linearIndex(i, j, k)] = float(std::clamp(0.5 + (3.0 - std::abs(g.indexToPatient({i, j, k}).z)) / 0.5, 0.0, 1.0));
    return BoneField(g, std::move(occ));
}
// Cuts the annulus r ∈ [r0, r1] through the plate, except the sector |angle − 90°| < bridgeDeg/2.
void cutRing(BoneField& b, double r0, double r1, double bridgeDeg) {
    const glm::ivec3 d = b.dims();
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const glm::dvec3 p = b.toPatient({i, j, k});
                const double r = std::hypot(p.x, p.y), a = glm::degrees(std::atan2(p.y, p.x));
                if (r >= r0 && r <= r1 && std::abs(a - 90.0) >= 0.5 * bridgeDeg) b.removeAt(i, j, k, 0.f, 1.f);
            }
}
} // namespace

TEST(Flap, AnIntactOrBridgedOutlineKeepsTheFlapAndSaysWhereItHolds) {
    const Craniotomy plan{{0, 0, 3}, {0, 0, 1}, 8.0};
    BoneField intact = plate();
    const double before = intact.boneVolume();
    FlapResult r = liftFlap(intact, plan);
    EXPECT_FALSE(r.lifted);
    EXPECT_TRUE(r.attached);
    EXPECT_GE(r.attachedDeg, 350.0) << r.message;
    EXPECT_DOUBLE_EQ(intact.boneVolume(), before) << "nothing may change while the flap holds";

    BoneField bridged = plate();
    cutRing(bridged, 7.0, 9.0, 20.0); // a 20° bridge left at 90°
    const double cut = bridged.boneVolume();
    r = liftFlap(bridged, plan);
    EXPECT_FALSE(r.lifted);
    EXPECT_TRUE(r.attached);
    EXPECT_GT(r.attachedDeg, 0.0);
    EXPECT_LE(r.attachedDeg, 120.0) << "only the bridge's side of the rim is reached: " << r.message;
    EXPECT_TRUE(has(r.message, "still attached")) << r.message;
    // Where: the bridge at +y, the patient's posterior; the plate's bone 6 mm below the entry.
    EXPECT_GT(glm::dot(r.heldToward, glm::dvec3(0, 1, 0)), 0.9);
    EXPECT_TRUE(has(r.message, "posterior side")) << r.message;
    EXPECT_NEAR(r.heldDepthMm, 6.0, 0.75) << r.message;
    EXPECT_DOUBLE_EQ(bridged.boneVolume(), cut);

    // A search cylinder wider than the scan: bone running out of the CT holds the flap too.
    BoneField edge = plate();
    FlapParams wide;
    wide.marginMm = 30.0; // radius 38 mm, the grid is 40 mm wide
    const FlapResult e = liftFlap(edge, plan, wide);
    EXPECT_TRUE(e.attached);
    EXPECT_FALSE(e.lifted);
}

TEST(Flap, ACompleteCutLiftsExactlyTheDiscInside) {
    BoneField b = plate();
    cutRing(b, 7.0, 9.0, 0.0);
    const double before = b.boneVolume();
    const Craniotomy plan{{0, 0, 3}, {0, 0, 1}, 8.0};
    const FlapResult r = liftFlap(b, plan);
    ASSERT_TRUE(r.lifted) << r.message;
    const double disc = M_PI * 7.0 * 7.0 * 6.0; // the plate's 6 mm inside r = 7 mm
    EXPECT_NEAR(r.volumeMm3, disc, 0.05 * disc);
    EXPECT_NEAR(before - b.boneVolume(), r.volumeMm3, 1e-6 * disc);
    const glm::ivec3 d = b.dims();
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const glm::dvec3 p = b.toPatient({i, j, k});
                const double rr = std::hypot(p.x, p.y);
                if (rr < 6.5) ASSERT_EQ(b.at(i, j, k), 0.f) << "bone left in the flap at " << p.x << "," << p.y << "," << p.z;
                if (rr > 9.5) {
                    const float want = float(std::clamp(0.5 + (3.0 - std::abs(p.z)) / 0.5, 0.0, 1.0));
                    ASSERT_EQ(b.at(i, j, k), want) << "the skull around the opening must not change";
                }
            }
    // Lifting again finds nothing.
    const FlapResult again = liftFlap(b, plan);
    EXPECT_FALSE(again.lifted);
    EXPECT_FALSE(again.attached);
}

TEST(Flap, DrillingTheOutlineThenPressingLiftInAReplayLiftsIt) {
    // The burr traces the outline five times, deeper each time down to 7.5 mm (the 6 mm plate, its
    // ramp and the proxy's lag behind the hand), cleans the groove's walls, lifts off and presses
    // "lift flap"; the report says the flap came away.
    BoneField b = plate();
    DrillParams fast;
    fast.material.cancellousRemovalPerNs = 30.0; // a sharp burr: the test's minute of drilling cuts through
    DrillSimulator sim(b, fast);
    sim.setBurr({BurrKind::Round, 1.5});
    const Craniotomy plan{{0, 0, 3}, {0, 0, 1}, 8.0};
    sim.setCraniotomy(plan);
    const Trajectory t = makeFlapTrajectory({0, 0, 3}, {0, 0, 1}, 8.0, 7.5, 10.0);
    const SessionReport rep = replaySession(sim, t, 1000.0, true, "round 3 mm");
    EXPECT_TRUE(rep.flapLifted) << rep.text();
    EXPECT_GT(rep.flapMm3, 0.6 * M_PI * 6.5 * 6.5 * 6.0) << rep.text();
    EXPECT_TRUE(has(rep.toJson(), "\"bone_flap\": {\"lifted\": true")) << rep.toJson();
}

using trephine::test::waitFor;

TEST(SpaceMouseDevice, MissingOrDeniedDevicesSayWhatToDo) {
    auto bus = std::make_shared<testing_support::FakeBus>();
    bus->devices = {{"/dev/hidraw1", 0x046d, 0xc52b, "a keyboard receiver"}}; // not a SpaceMouse
    devices::SpaceMouseConfig cfg;
    cfg.rescanMs = 20;
    {
        devices::SpaceMouseDevice dev(std::make_unique<testing_support::FakeBackend>(bus), down({0, 0, 10}), cfg);
        ASSERT_TRUE(waitFor([&] { return has(dev.status(), "no SpaceMouse found"); })) << dev.status();
        EXPECT_FALSE(dev.poll(0.0).connected);
    }
    bus->devices.push_back(testing_support::kSpaceMouse);
    bus->openError = "access to /dev/hidraw7 is denied: install the udev rule " + std::string(devices::kUdevRuleHelp);
    devices::SpaceMouseDevice dev(std::make_unique<testing_support::FakeBackend>(bus), down({0, 0, 10}), cfg);
    ASSERT_TRUE(waitFor([&] { return has(dev.status(), "denied"); })) << dev.status();
    EXPECT_TRUE(has(dev.status(), "udev")) << dev.status();
    EXPECT_FALSE(dev.poll(0.0).connected);
    // The rule installed, the device replugged: it is picked up without a restart.
    {
        std::lock_guard<std::mutex> l(bus->m);
        bus->openError.clear();
    }
    ASSERT_TRUE(waitFor([&] { return dev.connected(); })) << dev.status();
    EXPECT_TRUE(has(dev.status(), "SpaceMouse Compact")) << dev.status();
}

TEST(SpaceMouseDevice, ReportsMoveTheToolButtonsDrillAndTheMenuHoldsItStill) {
    auto bus = std::make_shared<testing_support::FakeBus>();
    bus->devices = {testing_support::kSpaceMouse};
    devices::SpaceMouseDevice dev(std::make_unique<testing_support::FakeBackend>(bus), down({0, 0, 10}), {});
    ASSERT_TRUE(waitFor([&] { return dev.connected(); })) << dev.status();
    double t = 0;
    devices::DeviceState s = dev.poll(t);
    ASSERT_TRUE(s.connected);
    // Full deflection to the right (+x) for 0.5 s at 1 kHz: 40 mm/s → about 20 mm.
    bus->push(testing_support::sixAxis(350, 0, 0, 0, 0, 0));
    ASSERT_TRUE(waitFor([&] { return dev.poll(t += 1e-3).pose.tip.x > 0; }));
    const double x0 = dev.poll(t).pose.tip.x;
    for (int i = 0; i < 500; ++i) s = dev.poll(t += 1e-3);
    EXPECT_NEAR(s.pose.tip.x - x0, 20.0, 0.5);
    EXPECT_NEAR(s.pose.tip.y, 0.0, 1e-9);
    EXPECT_NEAR(s.pose.tip.z, 10.0, 1e-9);
    EXPECT_EQ(s.buttons, 0u);
    // Within the dead zone nothing moves.
    bus->push(testing_support::sixAxis(8, -10, 5, 0, 0, 0));
    ASSERT_TRUE(waitFor([&] { const double a = dev.poll(t += 1e-3).pose.tip.x; return dev.poll(t += 1e-3).pose.tip.x == a; }));
    const glm::dvec3 still = dev.poll(t += 1e-3).pose.tip;
    for (int i = 0; i < 100; ++i) s = dev.poll(t += 1e-3);
    EXPECT_EQ(s.pose.tip, still);
    // Left button: the drill (dead-man); right button: the menu, the tool frozen, twist reported.
    bus->push({3, 1, 0});
    ASSERT_TRUE(waitFor([&] { return dev.poll(t += 1e-3).buttons == devices::DrillButton; }));
    bus->push(testing_support::sixAxis(350, 0, 0, 0, 0, -175));
    bus->push({3, 2, 0});
    ASSERT_TRUE(waitFor([&] { return (dev.poll(t += 1e-3).buttons & devices::MenuButton) != 0; }));
    const glm::dvec3 held = dev.poll(t += 1e-3).pose.tip;
    for (int i = 0; i < 100; ++i) s = dev.poll(t += 1e-3);
    EXPECT_EQ(s.pose.tip, held) << "the tool must not move while the menu is open";
    EXPECT_NEAR(s.twist, -0.5, 1e-9);
    EXPECT_EQ(s.buttons, devices::MenuButton);
}

TEST(SpaceMouseDevice, UnpluggedMidSessionPausesTheLoopAndComesBack) {
    auto bus = std::make_shared<testing_support::FakeBus>();
    bus->devices = {testing_support::kSpaceMouse};
    devices::SpaceMouseConfig cfg;
    cfg.rescanMs = 20;
    auto dev = std::make_unique<devices::SpaceMouseDevice>(std::make_unique<testing_support::FakeBackend>(bus), down({0, 0, 10}), cfg);
    ASSERT_TRUE(waitFor([&] { return dev->connected(); }));
    BoneField b = slab(32, 0.5, 0.0);
    DrillSimulator sim(b);
    sim.reset(down({0, 0, 10}));
    haptics::HapticLoop loop(sim, *dev);
    loop.start();
    haptics::HapticSnapshot snap;
    ASSERT_TRUE(waitFor([&] { return loop.latest(snap) && snap.index > 20; }));
    EXPECT_FALSE(snap.paused);
    {
        std::lock_guard<std::mutex> l(bus->m);
        bus->unplugged = true;
    }
    ASSERT_TRUE(waitFor([&] { return loop.paused(); })) << dev->status();
    loop.latest(snap);
    EXPECT_EQ(snap.tick.force, glm::dvec3(0.0));
    EXPECT_TRUE(has(dev->status(), "unplugged")) << dev->status();
    {
        std::lock_guard<std::mutex> l(bus->m);
        bus->unplugged = false;
    }
    ASSERT_TRUE(waitFor([&] { return dev->connected(); })) << dev->status();
    EXPECT_TRUE(has(dev->status(), "reconnected")) << dev->status();
    EXPECT_TRUE(loop.paused()) << "a replugged device waits for the trainee to resume";
    loop.resume();
    ASSERT_TRUE(waitFor([&] { return !loop.paused(); }));
    loop.stop();
}

TEST(HapticLoop, AFemThatDivergesMidSessionCutsTheForceInTheNextTickAndPauses) {
    // The drill presses on a slab (force on the hand) while a FEM thread steps a brain-like block
    // at three times its critical step: the solver refuses the blow-up, the FEM thread raises the
    // fault, the haptic loop's next tick has zero force and the session pauses with the reason;
    // resume() goes on once the FEM is sane again.
    BoneField b = slab(32, 0.5, 0.0);
    DrillSimulator sim(b);
    sim.reset(down({0, 0, 3}));
    drill::Trajectory press;
    for (int i = 0; i <= 4000; ++i) {
        TrajectorySample smp;
        smp.t = i * 1e-3;
        smp.tip = {0, 0, std::max(-2.0, 3.0 - 5.0 * smp.t)}; // down onto the slab and 2 mm in
        press.samples.push_back(smp);
    }
    devices::ScriptedDevice dev(press);
    haptics::HapticLoop loop(sim, dev);
    loop.start();
    haptics::HapticSnapshot snap;
    ASSERT_TRUE(waitFor([&] { return loop.latest(snap) && glm::length(snap.tick.force) > 0.5; }, 30.0)) << "the drill pushes on bone";

    const TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    FemOptions o;
    o.timeStep = 3.0f * buildTledModel(mesh, {Tissue{}}).criticalTimeStep;
    o.adaptiveStep = false; // no rescue by smaller steps: it diverges
    std::atomic<long long> raisedAt{-1};
    std::thread fem([&] {
        TledSolver s(mesh, {Tissue{}}, o);
        FemState st;
        s.backend().getState(st);
        for (std::size_t i = 0; i < st.u.size(); ++i) st.u[i] += glm::dvec3(1e-5 * std::sin(double(i)), 1e-5 * std::cos(3.0 * i), 0.0);
        st.aux = st.u;
        s.backend().setState(st);
        for (int i = 0; i < 400; ++i)
            if (!s.step(20)) {
                haptics::HapticSnapshot now;
                loop.latest(now);
                raisedAt.store(now.index);
                loop.raiseFault("the brain simulation diverged (" + s.status() + "): force is off");
                return;
            }
    });
    fem.join();
    ASSERT_GE(raisedAt.load(), 0) << "the FEM at 3x its critical step must be refused";
    ASSERT_TRUE(waitFor([&] { return loop.latest(snap) && snap.index >= raisedAt.load() + 3; }));
    EXPECT_TRUE(snap.paused);
    EXPECT_EQ(snap.tick.force, glm::dvec3(0.0));
    EXPECT_TRUE(has(loop.faultReason(), "diverged")) << loop.faultReason();
    loop.resume();
    ASSERT_TRUE(waitFor([&] { return loop.latest(snap) && !snap.paused && glm::length(snap.tick.force) > 0.5; }, 30.0));
    loop.stop();
}

TEST(ManualDevice, TheHandFollowsAJumpingPointerAtItsSpeedSlowerWhileDrilling) {
    // Pass: without a speed the tool is where the pointer aims at once; with one, a 10 mm jump of
    // the pointer is covered at 15 mm/s with the drill on (0.5 s at 1 kHz polls: 7.5 mm after
    // half a second, there after 0.67 s, never overshooting) and at 250 mm/s with it off;
    // buttons and the axis follow at once.
    using namespace trephine::devices;
    DeviceState a;
    a.pose.tip = glm::dvec3(0, 0, 0);
    DeviceState b = a;
    b.pose.tip = glm::dvec3(10, 0, 0);
    b.pose.axis = glm::normalize(glm::dvec3(0, 1, 1));
    {
        ManualDevice m;
        m.set(a);
        m.poll(0.0);
        m.set(b);
        EXPECT_EQ(m.poll(0.001).pose.tip, b.pose.tip);
    }
    for (bool drill : {true, false}) {
        ManualDevice m(ManualDevice::HandSpeed{15.0, 250.0});
        a.buttons = b.buttons = drill ? DrillButton : 0u;
        m.set(a);
        EXPECT_EQ(m.poll(1.0).pose.tip, a.pose.tip) << "the first poll takes the aim as it is";
        m.set(b);
        double last = 0;
        double reached = -1;
        for (int i = 1; i <= 1000; ++i) {
            const DeviceState s = m.poll(1.0 + i * 1e-3);
            EXPECT_EQ(s.buttons, b.buttons);
            EXPECT_EQ(s.pose.axis, b.pose.axis);
            EXPECT_GE(s.pose.tip.x, last - 1e-12);
            EXPECT_LE(s.pose.tip.x, 10.0 + 1e-12);
            EXPECT_NEAR(s.pose.tip.y, 0.0, 1e-12);
            last = s.pose.tip.x;
            if (i == 500 && drill) EXPECT_NEAR(s.pose.tip.x, 7.5, 1e-6);
            if (reached < 0 && s.pose.tip.x >= 10.0 - 1e-9) reached = i * 1e-3;
        }
        EXPECT_NEAR(reached, drill ? 10.0 / 15.0 : 10.0 / 250.0, 1.5e-3) << (drill ? "drilling" : "moving");
    }
}
