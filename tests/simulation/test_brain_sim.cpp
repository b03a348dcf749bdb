// SPDX-License-Identifier: GPL-2.0-or-later
// Touching the brain (simulation/brain): region extraction, sphere–triangle contact, the push
// on a brain-sized slab, the active region against the full FEM, the local contact model and
// the FEM thread.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "simulation/brain/brain_sim.h"
#include "simulation/brain/region_choice.h"
#include "simulation/drill/bone_field.h"
#include "simulation/drill/drill_sim.h"
#include "simulation/drill/session.h"
#include "tests/simulation/contact_reference.h"

using namespace trephine;
using namespace trephine::brainsim;

namespace {

// A slab of "brain" 60 × 60 × 30 mm with edges of 5 mm (the default brain mesh's size), its
// bottom at z = 0, top at z = 30.
TetMesh slab() { return makeBoxMesh(12, 12, 6, glm::vec3(60, 60, 30)); }

BrainParams cpuParams(double radius = 0.0) {
    BrainParams p;
    p.preferGpu = false;
    p.regionRadiusMm = radius;
    p.baseFraction = 0.02; // the bottom face only
    return p;
}

// Settles `s` with the tool at `tool` for `seconds`.
void hold(BrainSimulator& s, const ToolSphere& tool, double seconds) {
    s.setTool(tool);
    for (double t = 0; t < seconds; t += s.params().batchS) ASSERT_TRUE(s.advance(s.params().batchS)) << s.failure();
}

// The tool's sphere (radius 4) pressed `depth` mm into the slab's top at (30, 30).
ToolSphere pressed(double depth, double x = 30, double y = 30) { return {glm::dvec3(x, y, 30 + 4 - depth), 4.0, true}; }

} // namespace

TEST(BrainRegion, HoldsTheNodesSharedWithTheStillBrainAndKeepsOnlyTheOuterSurface) {
    const TetMesh m = slab();
    const std::vector<char> base = skullBaseVertices(m, 0.02);
    int baseCount = 0;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
        baseCount += base[v];
        if (base[v]) EXPECT_LT(m.positions[v].z, 0.01f);
    }
    EXPECT_EQ(baseCount, 13 * 13);
    const Region r = makeRegion(m, glm::dvec3(30, 30, 30), 15.0, base);
    EXPECT_GT(r.elements.size(), 50u);
    EXPECT_LT(r.elements.size(), m.tetCount() / 4);
    // Every held node either touches an element outside the region or lies on the base; every
    // free node has all its elements inside.
    std::vector<int> outside(m.vertexCount(), 0);
    std::vector<char> in(m.tetCount(), 0);
    for (int t : r.elements) in[std::size_t(t)] = 1;
    for (std::size_t t = 0; t < m.tetCount(); ++t)
        if (!in[t])
            for (int k = 0; k < 4; ++k) outside[std::size_t(m.tets[t][k])] = 1;
    std::vector<char> fixed(r.toFull.size(), 0);
    for (int v : r.fixed) fixed[std::size_t(v)] = 1;
    for (std::size_t v = 0; v < r.toFull.size(); ++v) {
        const auto f = std::size_t(r.toFull[v]);
        EXPECT_EQ(bool(fixed[v]), outside[f] || base[f]) << "region vertex " << v;
    }
    // The contact surface is the slab's outer surface: its triangles lie on the box's faces,
    // here on the top (the region reaches no other face).
    ASSERT_FALSE(r.surface.empty());
    for (const glm::ivec3& f : r.surface)
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.mesh.positions[std::size_t(f[k])].z, 30.0f, 1e-4f);
    // Radius 0: the whole brain, only the base held.
    const Region all = makeRegion(m, glm::dvec3(0), 0.0, base);
    EXPECT_EQ(all.elements.size(), m.tetCount());
    EXPECT_EQ(all.fixed.size(), std::size_t(baseCount));
    EXPECT_THROW(makeRegion(m, glm::dvec3(500, 500, 500), 10.0, base), Error);
}

TEST(BrainContact, ClosestPointOnTriangleMatchesADenseSearch) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-2, 2);
    const glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0.3, 1.2, 0.1);
    for (int i = 0; i < 300; ++i) {
        const glm::dvec3 p(u(rng), u(rng), u(rng));
        const glm::dvec3 q = closestPointOnTriangle(p, a, b, c);
        double best = 1e9;
        for (int s = 0; s <= 200; ++s)
            for (int t = 0; s + t <= 200; ++t) {
                const glm::dvec3 x = a + (b - a) * (s / 200.0) + (c - a) * (t / 200.0);
                best = std::min(best, glm::length(p - x));
            }
        EXPECT_LE(glm::length(p - q), best + 1e-9);
        EXPECT_GE(glm::length(p - q), best - 0.02);
    }
    // On a vertex, on an edge, inside: the point itself.
    for (const glm::dvec3& p : {a, b, c, 0.5 * (a + b), (a + b + c) / 3.0})
        EXPECT_LT(glm::length(closestPointOnTriangle(p, a, b, c) - p), 1e-12);
}

TEST(BrainTouch, APushDentsTheSurfaceTheForceGrowsWithDepthAndVanishesOnRelease) {
    const TetMesh m = slab();
    BrainSimulator s(m, glm::dvec3(30, 30, 30), cpuParams(25.0));
    const Region& r = s.region();
    hold(s, {glm::dvec3(30, 30, 40), 4.0, true}, 0.02); // above the surface: nothing
    EXPECT_EQ(s.status().heldNodes, 0);
    EXPECT_EQ(glm::length(s.status().force), 0.0);
    double last = 0;
    for (double depth : {1.0, 2.0, 4.0, 6.0}) {
        hold(s, pressed(depth), 0.12);
        const BrainStatus& st = s.status();
        EXPECT_GT(st.heldNodes, 0) << depth;
        // The tissue pushes the tool back up, harder the deeper it goes.
        EXPECT_GT(st.force.z, last) << "depth " << depth;
        EXPECT_LT(std::abs(st.force.x) + std::abs(st.force.y), 0.3 * st.force.z) << "depth " << depth;
        last = st.force.z;
        // The surface under the tool went down by about the depth; the held nodes did not move.
        std::vector<glm::vec3> pos;
        s.positions(pos);
        double under = 0;
        for (std::size_t v = 0; v < m.vertexCount(); ++v)
            if (glm::length(glm::dvec2(m.positions[v].x - 30, m.positions[v].y - 30)) < 0.1 && m.positions[v].z > 29.9f)
                under = double(m.positions[v].z - pos[v].z);
        EXPECT_GT(under, 0.7 * depth) << depth;
        EXPECT_LT(under, depth + 4.0 * (1 - std::cos(0.5))) << depth;
        for (int v : r.fixed) EXPECT_EQ(pos[std::size_t(r.toFull[std::size_t(v)])], m.positions[std::size_t(r.toFull[std::size_t(v)])]);
        const auto [minJ, inverted] = s.solver().inversionReport();
        EXPECT_EQ(inverted, 0) << depth;
        EXPECT_GT(minJ, 0.2f) << depth;
    }
    EXPECT_GT(last, 0.02); // newtons at 6 mm: a soft but noticeable push (E = 2 kPa)
    EXPECT_LT(last, 2.0);
    // Lift the tool: the force is zero at once and the dent recovers.
    hold(s, {glm::dvec3(30, 30, 45), 4.0, true}, 0.15);
    EXPECT_EQ(s.status().heldNodes, 0);
    EXPECT_EQ(glm::length(s.status().force), 0.0);
    EXPECT_LT(s.status().maxDisplacementMm, 0.3);
    // Gone altogether: the same.
    hold(s, {}, 0.01);
    EXPECT_EQ(s.status().heldNodes, 0);
}

TEST(BrainTouch, ToolOnAVertexOrAnEdgeOfTheSurfacePushesStraightDown) {
    const TetMesh m = slab();
    // The top's vertices sit every 5 mm: (30, 30) is a vertex, (32.5, 30) an edge's middle,
    // (31.7, 31.2) inside a triangle.
    for (const glm::dvec2 xy : {glm::dvec2(30, 30), glm::dvec2(32.5, 30), glm::dvec2(31.7, 31.2)}) {
        BrainSimulator s(m, glm::dvec3(30, 30, 30), cpuParams(25.0));
        hold(s, pressed(3.0, xy.x, xy.y), 0.12);
        const glm::dvec3 f = s.status().force;
        EXPECT_TRUE(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.z));
        EXPECT_GT(f.z, 0.0) << xy.x << "," << xy.y;
        EXPECT_LT(glm::length(glm::dvec2(f.x, f.y)), 0.35 * f.z) << xy.x << "," << xy.y;
    }
    // A tool centred exactly on the surface (zero distance to a triangle) is no special case.
    BrainSimulator s(m, glm::dvec3(30, 30, 30), cpuParams(25.0));
    hold(s, {glm::dvec3(30, 30, 30), 4.0, true}, 0.1);
    EXPECT_GT(s.status().force.z, 0.0);
    EXPECT_EQ(s.solver().inversionReport().second, 0);
}

TEST(BrainTouch, TheActiveRegionMatchesTheFullFemNearTheToolAndConvergesWithItsRadius) {
    // A larger slab (80 × 80 × 40 mm, 12 288 tets), the tool pressed 4 mm into its top's middle.
    const TetMesh m = makeBoxMesh(16, 16, 8, glm::vec3(80, 80, 40));
    const glm::dvec3 top(40, 40, 40);
    auto run = [&](double radius, std::vector<glm::vec3>& pos) {
        BrainSimulator s(m, top, cpuParams(radius));
        for (int k = 0; k < 200; ++k) {
            const double depth = std::min(4.0, 0.04 * k);
            s.setTool({top + glm::dvec3(0, 0, 4.0 - depth), 4.0, true});
            EXPECT_TRUE(s.advance(1e-3)) << s.failure();
        }
        s.positions(pos);
        return std::pair<double, int>(s.status().force.z, s.dynamicElements());
    };
    std::vector<glm::vec3> full;
    const auto [fullForce, fullElements] = run(0.0, full);
    double maxDisp = 0;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) maxDisp = std::max(maxDisp, double(glm::length(full[v] - m.positions[v])));
    EXPECT_GT(maxDisp, 3.5);
    double lastErr = 1e9;
    for (double radius : {15.0, 25.0, 40.0}) {
        std::vector<glm::vec3> part;
        const auto [force, elements] = run(radius, part);
        EXPECT_LT(elements, fullElements);
        double worst = 0;
        for (std::size_t v = 0; v < m.vertexCount(); ++v)
            if (glm::length(glm::dvec3(m.positions[v]) - top) < 10.0) worst = std::max(worst, double(glm::length(full[v] - part[v])));
        // Holding the region's border stiffens the brain by about (tool radius / region radius):
        // the error near the tool falls as the region grows.
        EXPECT_LT(worst, lastErr) << "radius " << radius;
        lastErr = worst;
        EXPECT_GT(force, fullForce) << "radius " << radius; // stiffer, never softer
        if (radius == 40.0) {
            // Stated tolerance at 40 mm: within 10 mm of the tool, 12 % of the dent; force 30 %.
            EXPECT_LT(worst, 0.12 * maxDisp) << "worst " << worst << " mm of a " << maxDisp << " mm dent";
            EXPECT_NEAR(force, fullForce, 0.30 * fullForce);
        }
    }
}

TEST(BrainTouch, LocalContactModelFollowsTheToolBetweenFemResultsAndNeverPulls) {
    LocalContactModel lm;
    EXPECT_EQ(glm::length(lm.force(pressed(1.0))), 0.0); // nothing known yet
    BrainStatus a;
    a.tool = pressed(2.0);
    a.force = glm::dvec3(0, 0, 0.04);
    a.heldNodes = 3;
    lm.update(a);
    BrainStatus b = a;
    b.tool = pressed(3.0);
    b.force = glm::dvec3(0, 0, 0.06); // 0.02 N/mm
    lm.update(b);
    EXPECT_NEAR(lm.stiffnessNPerMm(), 0.7 * 0.02 + 0.3 * 0.02, 1e-9);
    // At the FEM's own tool the FEM's force, exactly; deeper: more, continuously; lifted: less,
    // down to zero, never negative.
    EXPECT_NEAR(lm.force(b.tool).z, 0.06, 1e-12);
    double prev = 1e9;
    for (double d = 3.5; d >= -3.0; d -= 0.25) {
        const double fz = lm.force(pressed(d)).z;
        EXPECT_LE(fz, prev + 1e-12);
        EXPECT_GE(fz, 0.0);
        EXPECT_LE(std::abs(fz - (prev > 1e8 ? fz : prev)), 0.02 * 0.25 + 1e-9); // no step beyond k·Δd
        prev = fz;
    }
    EXPECT_EQ(lm.force(pressed(-2.0)).z, 0.0);
    EXPECT_EQ(glm::length(lm.force(ToolSphere{})), 0.0);
}

TEST(BrainTouch, FemThreadServesTheHapticRateWithoutWaiting) {
    const TetMesh m = slab();
    auto sim = std::make_unique<BrainSimulator>(m, glm::dvec3(30, 30, 30), cpuParams(20.0));
    BrainThread bt(std::move(sim));
    bt.start();
    // Haptic ticks at 1 kHz pushing 4 mm in over the first 0.3 s, then holding.
    using clock = std::chrono::steady_clock;
    auto next = clock::now();
    std::vector<float> callUs;
    glm::dvec3 f(0.0);
    // (Then held on, up to 10 s, until the FEM has caught up: on a loaded CI machine its thread may
    // get only a fraction of a core.)
    for (int k = 0; k < 600 || (k < 10000 && (bt.stats().maxDisplacementMm <= 1.0 || bt.steps() <= 50)); ++k) {
        next += std::chrono::milliseconds(1);
        std::this_thread::sleep_until(next);
        const double depth = std::min(4.0, 4.0 * k / 300.0);
        const ToolSphere t = pressed(depth);
        const auto c0 = clock::now();
        f = bt.toolForce(t.centre, t.radius, 1e-3);
        callUs.push_back(float(std::chrono::duration<double, std::micro>(clock::now() - c0).count()));
    }
    bt.stop();
    EXPECT_FALSE(bt.failed()) << bt.failure();
    EXPECT_GT(bt.steps(), 50);
    EXPECT_GT(f.z, 0.0);
    std::vector<glm::vec3> pos;
    EXPECT_TRUE(bt.latestPositions(pos));
    EXPECT_EQ(pos.size(), m.vertexCount());
    const drill::BrainTouchStats st = bt.stats();
    EXPECT_GT(st.contactS, 0.1);
    EXPECT_GT(st.peakForceN, 0.0);
    EXPECT_GT(st.maxDisplacementMm, 1.0);
    EXPECT_EQ(st.contacts, 1);
    // The call only swaps buffers: the typical call is far below a tick (it would be the FEM's
    // millisecond batch if it waited for it). The median, not the worst call: a loaded machine may
    // preempt any single call; the worst case is the haptics benchmark's (tick cost p99).
    EXPECT_LT(drill::percentile(callUs, 50), 500.0);
}

TEST(BrainTouch, DrillSimulatorAddsTheBrainsForceOnceAttached) {
    // Air everywhere (no bone): the burr goes where the device is; the brain slab below it.
    ImageGeometry g;
    g.dims = glm::ivec3(8);
    g.spacing = glm::dvec3(10.0);
    g.origin = glm::dvec3(-10.0);
    Image air(g, std::vector<std::int16_t>(512, -1000));
    drill::BoneField bone(air);
    drill::DrillSimulator d(bone);
    drill::BurrGeometry burr;
    burr.radius = 4.0;
    d.setBurr(burr);
    const drill::ToolPose pose{glm::dvec3(30, 30, 30 - 3.0), glm::dvec3(0, 0, 1)}; // the head's sphere 3 mm deep
    d.reset(pose);
    EXPECT_EQ(glm::length(d.step(pose, 1e-3, false).force), 0.0);
    BrainSync brain(std::make_unique<BrainSimulator>(slab(), glm::dvec3(30, 30, 30), cpuParams(20.0)));
    d.setBrain(&brain);
    drill::TickResult r;
    for (int k = 0; k < 150; ++k) r = d.step(pose, 1e-3, false);
    EXPECT_GT(r.brainForce.z, 0.0);
    EXPECT_EQ(r.force, r.brainForce);
    EXPECT_GT(brain.stats().contactS, 0.1);
    d.setBrain(nullptr);
    EXPECT_EQ(glm::length(d.step(pose, 1e-3, false).force), 0.0);
}

TEST(TledMassScaling, MeetsTheTargetStepAndLeavesTheQuasiStaticAnswer) {
    // The slab's elements have a stable step of ~1.3 ms; ask for 4 ms: every element is scaled.
    const TetMesh m = slab();
    fem::FemOptions plain;
    plain.dampingAlpha = 150.0f;
    fem::FemOptions scaled = plain;
    scaled.massScaledStep = 4e-3f;
    scaled.dynamicMassScaling = true;
    fem::TledSolver a(m, {fem::Tissue{2000.0f, 0.45f, 1040.0f}}, plain), b(m, {fem::Tissue{2000.0f, 0.45f, 1040.0f}}, scaled);
    EXPECT_LT(a.model().criticalTimeStep, 2e-3f);
    EXPECT_NEAR(b.model().criticalTimeStep, 4e-3f, 1e-9f);
    EXPECT_GT(b.model().addedMassFraction, 1.0);
    EXPECT_EQ(b.model().massScaledElements, int(m.tetCount()));
    EXPECT_GT(b.timeStep(), 2.5f * a.timeStep());
    // The same quasi-static problem: the bottom held, the top's middle pressed 5 mm down.
    std::vector<int> bottom, top;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
        if (m.positions[v].z < 1e-3f) bottom.push_back(int(v));
        if (m.positions[v].z > 29.99f && std::abs(m.positions[v].x - 30) < 6 && std::abs(m.positions[v].y - 30) < 6) top.push_back(int(v));
    }
    for (fem::TledSolver* s : {&a, &b}) {
        s->fixNodes(bottom);
        for (int v : top) s->prescribe(v, m.positions[std::size_t(v)] - glm::vec3(0, 0, 5));
        ASSERT_TRUE(s->advance(1.5)) << s->status(); // the heavier body settles slower (overdamped: time ~ alpha m / k)
    }
    const auto pa = a.displacementsMm(), pb = b.displacementsMm();
    double worst = 0, biggest = 0;
    for (std::size_t v = 0; v < pa.size(); ++v) {
        worst = std::max(worst, double(glm::length(pa[v] - pb[v])));
        biggest = std::max(biggest, double(glm::length(pa[v])));
    }
    EXPECT_NEAR(biggest, 5.0, 1e-3);
    EXPECT_LT(worst, 0.02 * biggest) << "mass scaling changed the settled shape by " << worst << " mm";
    // Compressed, the scaled solver kept its step (it made elements heavier instead).
    EXPECT_EQ(b.timeStep(), 0.5f * 4e-3f);
    EXPECT_EQ(glm::length(a.reactionForce(top) - b.reactionForce(top)) < 0.05f * glm::length(a.reactionForce(top)), true);
}

TEST(BrainRegionChoice, TheWholeBrainWhereItFitsElseTheLargestRegionThatDoesAndItSaysWhich) {
    // Pass: with a cost model of 1 µs per dynamic element per batch of 1 ms (a fixed machine, no
    // clock), the whole slab (5,184 elements: 0.19x real time) is measured first and refused;
    // of 25, 15 and 8 mm the largest that runs at twice real time is chosen, its simulator is the
    // one handed back, and the summary names the region, its speed, the whole brain's and the
    // accuracy it costs. A faster machine (10 ns) gets the whole brain; a forced radius is taken
    // even below the margin, said so; on a machine where nothing fits, the cheapest candidate.
    const TetMesh m = slab();
    auto costModel = [](double perElementS) {
        return [perElementS](BrainSimulator& s, int batches) { return batches * perElementS * s.dynamicElements(); };
    };
    RegionChoiceOptions o;
    o.radii = {8.0, 25.0, 15.0};
    o.warmupBatches = 0;
    o.batches = 2;
    std::unique_ptr<BrainSimulator> sim;
    RegionChoice c = chooseRegion(m, glm::dvec3(30, 30, 30), cpuParams(), o, sim, costModel(1e-6));
    for (const RegionMeasurement& r : c.measured) std::printf("measured %.0f mm: %d elements, %.3fx real time\n", r.radiusMm, r.elements, r.realTimeFactor);
    ASSERT_EQ(c.measured.size(), 3u) << "the whole slab, 25 mm (too slow), 15 mm";
    EXPECT_EQ(c.measured[0].radiusMm, 0.0);
    EXPECT_EQ(c.measured[0].elements, int(m.tetCount()));
    EXPECT_EQ(c.measured[1].radiusMm, 25.0);
    EXPECT_LT(c.measured[1].realTimeFactor, 2.0);
    EXPECT_EQ(c.radiusMm, 15.0);
    EXPECT_TRUE(c.fits);
    EXPECT_GE(c.realTimeFactor, 2.0);
    EXPECT_NEAR(c.realTimeFactor, 1e-3 / (1e-6 * c.elements), 1e-9);
    ASSERT_TRUE(sim);
    EXPECT_EQ(sim->dynamicElements(), c.elements);
    EXPECT_LT(c.elements, c.measured[1].elements);
    const std::string s = c.summary();
    EXPECT_NE(s.find("a 15 mm region"), std::string::npos) << s;
    EXPECT_NE(s.find("the whole brain ran 0.2x (needs 2.0x)"), std::string::npos) << s;
    EXPECT_NE(s.find("more than 3.1 mm off near the tool"), std::string::npos) << "15 mm is below every measured radius: " << s;
    // The held-still slab at rest after the measured batches (no tool touched it).
    double maxMm = 0;
    sim->solver().batchReaction({}, maxMm);
    EXPECT_LT(maxMm, 1e-6);

    c = chooseRegion(m, glm::dvec3(30, 30, 30), cpuParams(), o, sim, costModel(10e-9));
    EXPECT_EQ(c.radiusMm, 0.0);
    EXPECT_EQ(c.measured.size(), 1u);
    EXPECT_EQ(sim->dynamicElements(), int(m.tetCount()));
    EXPECT_NE(c.summary().find("the whole brain (5184 of 5184 elements, cpu)"), std::string::npos) << c.summary();

    o.forcedRadiusMm = 25.0;
    c = chooseRegion(m, glm::dvec3(30, 30, 30), cpuParams(), o, sim, costModel(1e-6));
    EXPECT_TRUE(c.forced);
    EXPECT_FALSE(c.fits);
    EXPECT_EQ(c.radiusMm, 25.0);
    EXPECT_NE(c.summary().find("(forced)"), std::string::npos);

    o.forcedRadiusMm = -1;
    c = chooseRegion(m, glm::dvec3(30, 30, 30), cpuParams(), o, sim, costModel(1.0));
    EXPECT_EQ(c.radiusMm, 8.0) << "nothing fits: the cheapest";
    EXPECT_FALSE(c.fits);
    EXPECT_NE(c.summary().find("below the margin"), std::string::npos);
    RegionAccuracy a;
    ASSERT_TRUE(regionAccuracy(40.0, a));
    EXPECT_EQ(a.radiusMm, 35.0) << "at least as far off as the nearest smaller radius measured";
    EXPECT_FALSE(regionAccuracy(10.0, a));
}

TEST(BrainRegion, TheWholeBrainKeepsItsNumberingSoARendererCanReadTheFemsBuffer) {
    // Pass: stepped whole, the region is the brain in its own vertex numbering and the simulator
    // hands out the FEM's displacement buffer (host memory on the CPU backend), which after a
    // push is the deformation positions() reports for every vertex; a region hands out none.
    const TetMesh m = slab();
    BrainSimulator whole(m, glm::dvec3(30, 30, 30), cpuParams(0.0));
    EXPECT_TRUE(whole.region().sharesBrainNumbering(m.vertexCount()));
    hold(whole, pressed(3.0), 0.05);
    const BrainSimulator::DisplacementView v = whole.displacementBuffer();
    ASSERT_NE(v.u, nullptr);
    EXPECT_FALSE(v.onDevice);
    std::vector<glm::vec3> pos;
    whole.positions(pos);
    double moved = 0;
    for (std::size_t i = 0; i < m.vertexCount(); ++i) {
        const glm::vec3 fromBuffer = m.positions[i] + glm::vec3(v.u[i] * 1e3);
        ASSERT_LT(glm::length(fromBuffer - pos[i]), 1e-4f) << "vertex " << i;
        moved = std::max(moved, double(glm::length(pos[i] - m.positions[i])));
    }
    EXPECT_GT(moved, 2.0);
    BrainSimulator region(m, glm::dvec3(30, 30, 30), cpuParams(15.0));
    EXPECT_FALSE(region.region().sharesBrainNumbering(m.vertexCount()));
    EXPECT_EQ(region.displacementBuffer().u, nullptr);
}

TEST(BrainContact, TheBackendsContactIsTheHostContactOverAScriptedPush) {
    // The contact runs on the FEM's backend in phases (fem/sphere_contact.h); here the CPU
    // backend's, batch by batch against the host contact it replaced, from the same state: the
    // same nodes prescribed, the same targets (1e-9 mm), the same held count, over a push with a
    // jump (the speed limit), a slide, an easing back inside the release distance (the
    // hysteresis) and a release. The tool comes down onto a vertex of the slab's top (30, 30).
    BrainSimulator s(slab(), glm::dvec3(30, 30, 30), cpuParams(0.0));
    test::expectAgreement(test::compareWithReference(s, test::scriptedPush(glm::dvec3(30, 30, 30), 4.0, 5.0, 80)), "slab, onto a vertex");
}

TEST(BrainContact, AReadBackOneBatchLateIsTheBatchBeforesOwn) {
    // fem::FemOptions::contactResultOneBatchLate (the GPU session's choice: the host queues the
    // next batch while one runs) on the CPU backend, the solver's logic alone: between guards a
    // batch hands back the batch before's read-back exactly, a guarded batch its own, and the
    // physics is the same as with each batch's own read-back.
    BrainSimulator s(slab(), glm::dvec3(30, 30, 30), cpuParams(0.0));
    const BrainParams bp = s.params();
    fem::FemOptions o;
    o.stress.model = fem::MaterialModel::NeoHookean;
    o.dampingAlpha = bp.dampingAlpha;
    o.massScaledStep = float(bp.massScaledStepS);
    o.dynamicMassScaling = true;
    o.guardIntervalS = bp.guardIntervalS;
    o.threads = 1;
    fem::FemOptions late = o;
    late.contactResultOneBatchLate = true;
    fem::TledSolver own(s.region().mesh, {bp.tissue}, o, fem::makeCpuBackend()), lagged(s.region().mesh, {bp.tissue}, late, fem::makeCpuBackend());
    for (fem::TledSolver* x : {&own, &lagged}) {
        x->fixNodes(s.region().fixed);
        x->setContactSurface(s.contactSurface());
    }
    fem::ContactResult previous;
    int batches = 0, asBefore = 0, asOwn = 0;
    double maxForce = 0;
    for (const ToolSphere& t : test::scriptedPush(glm::dvec3(30, 30, 30), 4.0, 5.0, 80)) {
        const fem::ContactTool tool = contactToolFor(t, bp);
        fem::ContactResult a, b;
        const bool between = lagged.betweenGuards(1e-3);
        ASSERT_TRUE(own.advanceWithContact(1e-3, tool, a)) << own.status();
        ASSERT_TRUE(lagged.advanceWithContact(1e-3, tool, b)) << lagged.status();
        if (between) {
            EXPECT_TRUE(b.force == previous.force && b.heldNodes == previous.heldNodes) << "batch " << batches << ": not the batch before's";
            ++asBefore;
        } else {
            EXPECT_TRUE(b.force == a.force && b.heldNodes == a.heldNodes) << "batch " << batches << ": a guarded batch, not its own";
            ++asOwn;
        }
        maxForce = std::max(maxForce, glm::length(a.force));
        previous = a;
        ++batches;
    }
    const auto da = own.displacementsMm(), db = lagged.displacementsMm();
    EXPECT_EQ(da, db) << "the read-back does not touch the physics";
    std::printf("late read-back: %d of %d batches one late, %d their own (guarded); force up to %.3f N\n", asBefore, batches, asOwn, maxForce);
    EXPECT_GT(maxForce, 0.05);
    EXPECT_GE(asBefore, batches / 3) << "many batches fall between guards";
    EXPECT_GE(asOwn, 1) << "some are guarded";
}

TEST(BrainContact, ANanPlantedBetweenGuardsIsRolledBackAndNeverReachesTheHand) {
    // Between guards a batch reads back only the force; a NaN in the state (planted where the
    // backend keeps it) is found by the next guard (10 ms) and rolled back, and meanwhile the
    // force handed on stays the last finite one.
    BrainSimulator s(slab(), glm::dvec3(30, 30, 30), cpuParams(0.0));
    const int node = test::slabInteriorNode(s);
    ASSERT_GE(node, 0);
    test::expectRecovered(test::plantNanAndRecover(s, pressed(2.0), node), s);
}

TEST(BrainContact, AFlankBehindWhosePlaneTheCentreLiesIsPushedOutNotThrough) {
    // The flank of a dent wrapped round the tool: a triangle facing +y (its plane y = 0.5) beside
    // the sphere (centre at the origin, radius 3), its closest point (2, 0.5, 0) on an edge. The
    // centre lies behind its plane, but the triangle faces sideways to the centre, not away from
    // it: the tool has not sunk past it. It is pushed radially out to the sphere. (Until
    // 2026-12-21 every triangle with the centre behind its plane was pushed "to the sphere's far
    // side", here 3.5 mm along -y through the tool: on the 1M brain's 1 mm surface that dragged
    // the flanks in, inverted elements and blew the FEM up at a 5.4 mm push.) A triangle that
    // does face away from the centre still goes to the far side.
    auto pushOf = [](const std::vector<glm::dvec3>& tri) {
        fem::HostContact hc;
        fem::ContactSurface cs;
        cs.tris = {{0, 1, 2}};
        cs.node = {0, 1, 2};
        cs.restMm = tri;
        cs.fixed = {0, 0, 0};
        hc.set(cs);
        std::vector<glm::dvec3> u(3, glm::dvec3(0.0)), targets(3, glm::dvec3(0.0));
        std::vector<unsigned> flags(3, fem::kNodeFree);
        fem::ContactTool tool;
        tool.centre = glm::dvec3(0.0);
        tool.radius = 3.0;
        tool.maxMoveMm = 100.0;
        tool.present = 1;
        fem::contactSequential(hc.view(), tool, u.data(), flags.data(), targets.data());
        std::vector<glm::dvec3> moved(3);
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(flags[std::size_t(k)], fem::kNodeConstrained) << "node " << k << " not pushed";
            moved[std::size_t(k)] = tri[std::size_t(k)] + targets[std::size_t(k)] * 1e3;
        }
        return moved;
    };
    // Wound so that its normal is +y.
    const std::vector<glm::dvec3> flank = {{2, 0.5, -0.5}, {2, 0.5, 0.5}, {3.5, 0.5, 0}};
    const std::vector<glm::dvec3> f = pushOf(flank);
    for (int k = 0; k < 3; ++k) {
        EXPECT_GE(glm::length(f[std::size_t(k)]), glm::length(flank[std::size_t(k)]) - 1e-9) << "node " << k << " moved towards the centre";
        EXPECT_NEAR(f[std::size_t(k)].y, 0.5 * (3.0 / std::sqrt(4.25)), 1e-9) << "node " << k << ": the push is radial from (2, 0.5, 0)";
    }
    EXPECT_NEAR(fem::closestPointOnTriangle(glm::dvec3(0.0), f[0], f[1], f[2]).x, 2.0 * 3.0 / std::sqrt(4.25), 1e-9) << "onto the sphere";
    // A triangle right above the centre facing away from it (the tool sunk 0.5 mm past it).
    const std::vector<glm::dvec3> over = {{-1, 0.5, -1}, {-1, 0.5, 1}, {1.5, 0.5, 0}};
    const std::vector<glm::dvec3> o = pushOf(over);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(o[std::size_t(k)].y, -3.0, 1e-9) << "node " << k << ": to the sphere's far side";
}
