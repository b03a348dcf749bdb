// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
// The host contact the brain used before it ran on the FEM's backend (BrainSimulator::updateContact
// until 2026-12-21), kept as the reference the backend contact (fem/sphere_contact.h, CPU and
// CUDA) is checked against: one loop over the surface triangles in order, each node taking the
// largest push, four rounds, the hold with hysteresis and the speed limit. Computed in double
// throughout (the old code rounded the prescribed position to float: 4e-6 mm at brain coordinates).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "simulation/brain/brain_sim.h"

namespace trephine::test {

struct ReferenceContact {
    std::vector<char> held;               ///< per slot, after this batch
    std::vector<glm::dvec3> targetM;      ///< per slot: the prescribed displacement (m) where held
};

inline ReferenceContact referenceContact(const fem::ContactSurface& cs, const std::vector<glm::dvec3>& uM, const fem::ContactTool& tool,
                                         const std::vector<char>& heldBefore) {
    const std::size_t S = cs.node.size();
    ReferenceContact out;
    out.held.assign(S, 0);
    out.targetM.assign(S, glm::dvec3(0.0));
    std::vector<glm::dvec3> p(S);
    for (std::size_t i = 0; i < S; ++i) p[i] = cs.restMm[i] + uM[std::size_t(cs.node[i])] * 1e3;
    if (!(tool.present && tool.radius > 0)) return out;
    const glm::dvec3 c = tool.centre;
    const double r = tool.radius, keep = r + tool.releaseMm;
    std::vector<int> near;
    for (std::size_t t = 0; t < cs.tris.size(); ++t) {
        const glm::ivec3 f = cs.tris[t];
        const glm::dvec3 lo = glm::min(glm::min(p[std::size_t(f.x)], p[std::size_t(f.y)]), p[std::size_t(f.z)]);
        const glm::dvec3 hi = glm::max(glm::max(p[std::size_t(f.x)], p[std::size_t(f.y)]), p[std::size_t(f.z)]);
        const glm::dvec3 d = glm::max(glm::max(lo - c, c - hi), glm::dvec3(0.0));
        if (glm::length(d) <= keep + 1.0) near.push_back(int(t));
    }
    std::vector<char> pushed(S, 0), close(S, 0);
    const std::vector<glm::dvec3> from(p);
    for (int round = 0; round < 4; ++round) {
        std::vector<glm::dvec3> req(S, glm::dvec3(0.0));
        bool any = false;
        for (int t : near) {
            const glm::ivec3 f = cs.tris[std::size_t(t)];
            const glm::dvec3 a = p[std::size_t(f.x)], b = p[std::size_t(f.y)], cc = p[std::size_t(f.z)];
            const glm::dvec3 q = brainsim::closestPointOnTriangle(c, a, b, cc);
            const double d = glm::length(q - c);
            if (d < keep)
                for (int k = 0; k < 3; ++k) close[std::size_t(f[k])] = 1;
            if (d >= r - 1e-9) continue;
            glm::dvec3 nOut = glm::cross(b - a, cc - a);
            nOut = glm::length(nOut) > 0 ? glm::normalize(nOut) : glm::dvec3(0, 0, 1);
            const double h = glm::dot(c - q, nOut);
            // (Since 2026-12-21: "sunk" only where the triangle faces away from the centre, as
            // in fem/sphere_contact.h; the flank of a dent wrapped round the sphere is pushed out.)
            const bool sunk = h <= 1e-6 && (d < 1e-9 || glm::dot(q - c, nOut) > 0.5 * d);
            const glm::dvec3 push = !sunk ? (q - c) / d * (r - d) : -nOut * (r - h);
            for (int k = 0; k < 3; ++k) {
                const auto v = std::size_t(f[k]);
                if (cs.fixed[v]) continue;
                if (glm::dot(push, push) > glm::dot(req[v], req[v])) req[v] = push;
                any = true;
            }
        }
        if (!any) break;
        for (std::size_t v = 0; v < S; ++v)
            if (req[v] != glm::dvec3(0.0)) {
                p[v] += req[v];
                pushed[v] = 1;
            }
    }
    for (std::size_t v = 0; v < S; ++v) {
        if (cs.fixed[v]) continue;
        if (pushed[v] || (heldBefore[v] && close[v])) {
            glm::dvec3 move = p[v] - from[v];
            const double len = glm::length(move);
            if (len > tool.maxMoveMm) move *= tool.maxMoveMm / len;
            out.held[v] = 1;
            out.targetM[v] = uM[std::size_t(cs.node[v])] + move * 1e-3;
        }
    }
    return out;
}

/// What a run of the backend contact against the reference found.
struct ContactAgreement {
    int batches = 0, heldMismatches = 0, countMismatches = 0;
    int maxHeld = 0, releases = 0, keptByHysteresis = 0, speedLimited = 0;
    double maxTargetDiffMm = 0;
};

/// Runs `tools` (one per batch of `batchS`) through `sim` and, batch by batch, compares the
/// backend's prescribed nodes and targets with the reference contact from the same state.
inline ContactAgreement compareWithReference(brainsim::BrainSimulator& sim, const std::vector<brainsim::ToolSphere>& tools) {
    ContactAgreement a;
    const fem::ContactSurface& cs = sim.contactSurface();
    const std::size_t S = cs.node.size();
    std::vector<char> held(S, 0);
    fem::FemBackend& be = sim.solver().backend();
    for (const brainsim::ToolSphere& t : tools) {
        std::vector<glm::dvec3> u;
        be.getDisplacements(u);
        fem::ContactTool ct;
        ct.centre = t.centre;
        ct.radius = t.radius;
        ct.present = t.present;
        ct.releaseMm = sim.params().releaseMm;
        ct.maxMoveMm = sim.params().maxNodeSpeedMmPerS * sim.params().batchS;
        const ReferenceContact ref = referenceContact(cs, u, ct, held);
        sim.setTool(t);
        EXPECT_TRUE(sim.advance(sim.params().batchS)) << sim.failure();
        std::vector<unsigned> flags;
        std::vector<glm::dvec3> targets;
        be.getBoundary(flags, targets);
        int refCount = 0;
        for (std::size_t s = 0; s < S; ++s) {
            if (cs.fixed[s]) continue;
            const auto n = std::size_t(cs.node[s]);
            const bool mine = flags[n] == fem::kNodeConstrained;
            refCount += ref.held[s];
            if (mine != bool(ref.held[s])) ++a.heldMismatches;
            if (mine && ref.held[s]) a.maxTargetDiffMm = std::max(a.maxTargetDiffMm, 1e3 * glm::length(targets[n] - ref.targetM[s]));
            if (held[s] && !ref.held[s]) ++a.releases;
            if (ref.held[s] && held[s] && glm::length(ref.targetM[s] - u[n]) == 0.0) ++a.keptByHysteresis;
            if (ref.held[s] && glm::length(ref.targetM[s] - u[n]) * 1e3 > ct.maxMoveMm * (1 - 1e-9)) ++a.speedLimited;
        }
        if (refCount != sim.status().heldNodes) ++a.countMismatches;
        a.maxHeld = std::max(a.maxHeld, refCount);
        held = ref.held;
        ++a.batches;
    }
    return a;
}

/// The backend's contact agreed with the reference over a push that exercised the speed limit,
/// the release and the hysteresis.
inline void expectAgreement(const ContactAgreement& a, const char* what) {
    std::printf("%s: %d batches, up to %d nodes held, %d releases, %d kept by hysteresis, %d speed-limited; target difference %.3g mm\n",
                what, a.batches, a.maxHeld, a.releases, a.keptByHysteresis, a.speedLimited, a.maxTargetDiffMm);
    EXPECT_EQ(a.heldMismatches, 0) << what;
    EXPECT_EQ(a.countMismatches, 0) << what;
    EXPECT_LE(a.maxTargetDiffMm, 1e-9) << what;
    EXPECT_GE(a.maxHeld, 5) << what;
    EXPECT_GT(a.releases, 0) << what;
    EXPECT_GT(a.keptByHysteresis, 0) << what;
    EXPECT_GT(a.speedLimited, 0) << what;
}

/// A push a trainee makes: the tool comes down `approachMm` above the surface point `top`
/// (outward +z) to `depthMm` into it over `pushBatches`, jumps 1.5 mm deeper in one batch (the
/// speed limit), slides 2 mm sideways, eases back by less than the release distance (the
/// hysteresis), and leaves.
inline std::vector<brainsim::ToolSphere> scriptedPush(const glm::dvec3& top, double radius, double depthMm, int pushBatches) {
    std::vector<brainsim::ToolSphere> t;
    auto at = [&](double depth, double dx) { t.push_back({top + glm::dvec3(dx, 0, radius - depth), radius, true}); };
    for (int k = 0; k <= pushBatches; ++k) at(-1.0 + (depthMm + 1.0) * k / pushBatches, 0);
    for (int k = 0; k < 20; ++k) at(depthMm + 1.5, 0);
    for (int k = 0; k <= 40; ++k) at(depthMm + 1.5, 2.0 * k / 40);
    for (int k = 0; k < 20; ++k) at(depthMm + 1.5 - 0.05, 2.0);
    for (int k = 0; k < 20; ++k) at(-5.0, 2.0);
    return t;
}

} // namespace trephine::test

namespace trephine::test {

/// A NaN planted in the FEM's state between guards (where the backend keeps it): what the
/// batches after it report until the next guard rolls it back.
struct NanRecovery {
    bool allAdvanced = true, forcesFinite = true, stateFinite = false;
    long long rollbacks = 0;
    int batchesToRecover = -1;
};

inline NanRecovery plantNanAndRecover(brainsim::BrainSimulator& sim, const brainsim::ToolSphere& tool, int node) {
    NanRecovery r;
    sim.setTool(tool);
    for (int k = 0; k < 25; ++k) r.allAdvanced &= sim.advance(sim.params().batchS); // past the first guard: between guards now
    fem::FemBackend& be = sim.solver().backend();
    fem::FemState st;
    be.getState(st);
    st.u[std::size_t(node)].x = std::nan("");
    be.setState(st);
    const long long before = sim.solver().guardRollbacks();
    for (int k = 0; k < 30; ++k) {
        r.allAdvanced &= sim.advance(sim.params().batchS);
        r.forcesFinite &= std::isfinite(sim.status().force.x) && std::isfinite(sim.status().force.y) && std::isfinite(sim.status().force.z);
        if (r.batchesToRecover < 0 && sim.solver().guardRollbacks() > before) r.batchesToRecover = k + 1;
    }
    r.rollbacks = sim.solver().guardRollbacks() - before;
    std::vector<glm::dvec3> u;
    be.getDisplacements(u);
    r.stateFinite = std::all_of(u.begin(), u.end(), [](const glm::dvec3& v) { return fem::finiteDisplacement(v); });
    return r;
}

} // namespace trephine::test

namespace trephine::test {

/// The free node nearest (30, 30, 15) of a simulator on the test slab, for a planted NaN.
inline int slabInteriorNode(const brainsim::BrainSimulator& s) {
    for (std::size_t v = 0; v < s.region().mesh.positions.size(); ++v)
        if (glm::length(glm::dvec3(s.region().mesh.positions[v]) - glm::dvec3(30, 30, 15)) < 1e-3) return int(v);
    return -1;
}

/// The planted NaN was rolled back by the next guard and never reached the hand.
inline void expectRecovered(const NanRecovery& r, const brainsim::BrainSimulator& s) {
    EXPECT_TRUE(r.allAdvanced) << s.failure();
    EXPECT_TRUE(r.forcesFinite);
    EXPECT_EQ(r.rollbacks, 1);
    EXPECT_GE(r.batchesToRecover, 1);
    EXPECT_LE(r.batchesToRecover, 10);
    EXPECT_TRUE(r.stateFinite);
}

} // namespace trephine::test
