// SPDX-License-Identifier: GPL-2.0-or-later
// Drilling round 2: straight plunges with every standard burr on anisotropic grids (CT-like
// 0.5 × 0.5 × 1.5 mm voxels, axis-aligned and oblique), into a thick plate whose surface ramp is
// as wide as the grid across it (a CT's partial-volume edge). The burr must reach the commanded
// depth, and what it removed must be the bone inside the swept volume of the path it took.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include "simulation/drill/burrs.h"
#include "simulation/drill/drill_sim.h"

using namespace trephine;
using namespace trephine::drill;

namespace {

struct Grid {
    glm::dvec3 spacing;
    glm::dmat3 direction{1.0};
    const char* name;
};

/// Bone for z' ≤ 0 (z' along `normal` from `top`, patient mm), down to z' = −thickness; the ramp
/// across each face spans the grid's extent along the normal (|D·diag(s)|ᵀ n), as a scanner's
/// partial volume makes it.
BoneField plate(const Grid& gr, glm::ivec3 dims, const glm::dvec3& normal, double thickness) {
    ImageGeometry g;
    g.dims = dims;
    g.spacing = gr.spacing;
    g.direction = gr.direction;
    g.origin = -(gr.direction * (gr.spacing * glm::dvec3(dims - 1))) * 0.5;
    const glm::dvec3 local = glm::transpose(gr.direction) * normal;
    const double w = glm::length(gr.spacing * local);
    std::vector<float> occ(g.voxelCount());
    for (int k = 0; k < dims.z; ++k)
        for (int j = 0; j < dims.y; ++j)
            for (int i = 0; i < dims.x; ++i) {
                const double z = glm::dot(g.indexToPatient({i, j, k}), normal);
                const double inside = std::min(-z, z + thickness); // distance into the plate
                occ[g.linearIndex(i, j, k)] = float(std::clamp(0.5 + inside / w, 0.0, 1.0));
            }
    return BoneField(g, std::move(occ));
}

struct Plunge {
    double reachedMm = 0, timeS = 0, removedMm3 = 0, sweptMm3 = 0, outsideMm3 = 0, forceN = 0, peakForceN = 0;
};

/// Presses the burr along −axis from 3 mm above the plate at `speed` mm/s toward `depth` mm
/// (the device goes 3 mm further, held by the spring); stops when the proxy reaches the depth or
/// after `limitS`.
Plunge plunge(const Grid& gr, const BurrSpec& spec, const glm::dvec3& axis, double depth, double speed, double limitS) {
    BoneField bone = plate(gr, glm::ivec3(gr.spacing.z > 1.0 ? glm::ivec3(64, 64, 24) : glm::ivec3(64)), axis, 12.0);
    const BoneField original = bone;
    const double before = bone.boneVolume();
    DrillSimulator sim(bone);
    const BurrGeometry burr = spec.geometry();
    sim.setBurr(burr);
    const glm::dvec3 start = 3.0 * axis;
    sim.reset({start, axis});
    std::vector<ToolPose> path;
    Plunge out;
    const double dt = 1e-3;
    for (int k = 0; k * dt < limitS; ++k) {
        const double t = k * dt;
        const double travel = std::min(speed * t, 3.0 + depth + 3.0);
        const TickResult r = sim.step({start - travel * axis, axis}, dt, true, 1.0);
        if (r.fault) { ADD_FAILURE() << "fault at tick " << k; break; }
        if (k % 20 == 0) path.push_back(r.proxy);
        out.reachedMm = std::max(out.reachedMm, -glm::dot(r.proxy.tip, axis));
        out.forceN = glm::length(r.force);
        out.peakForceN = std::max(out.peakForceN, out.forceN);
        out.timeS = t;
        if (out.reachedMm >= depth) break;
    }
    // A burr hole ends with a short dwell at its depth (the device held there): what the burr
    // covers there is cut through.
    const ToolPose hold = sim.proxy();
    for (int k = 0; k < 300 && out.reachedMm >= depth; ++k) {
        const TickResult r = sim.step(hold, dt, true, 1.0);
        if (k % 20 == 0) path.push_back(r.proxy);
    }
    path.push_back(sim.proxy());
    out.removedMm3 = before - bone.boneVolume();
    // The bone inside the swept volume of the proxy's path, on a grid of half the finest spacing.
    const double R = burr.boundingRadius() + 0.5, fine = 0.5 * std::min({gr.spacing.x, gr.spacing.y, gr.spacing.z});
    const glm::dvec3 u = glm::normalize(glm::cross(axis, std::abs(axis.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0)));
    const glm::dvec3 v = glm::cross(axis, u);
    const double zc = glm::dot(burr.centre(), glm::dvec3(0, 0, 1));
    for (double a = -R; a <= R; a += fine)
        for (double b = -R; b <= R; b += fine)
            for (double c = -out.reachedMm - 0.5; c <= 0.5; c += fine) {
                const glm::dvec3 p = a * u + b * v + c * axis;
                const float o = original.sample(p);
                if (o <= 0.0f) continue;
                bool in = false;
                for (std::size_t i = 0; i < path.size() && !in; ++i) {
                    const ToolPose& q = path[i];
                    if (std::abs(glm::dot(p - q.tip, axis) - zc) > R + 1.0) continue;
                    in = burr.sdf(q.toLocal(p)) <= 0.0;
                }
                if (in) out.sweptMm3 += double(o) * fine * fine * fine;
            }
    // Bone removed farther than a voxel diagonal from every burr pose.
    const glm::ivec3 d = bone.dims();
    const double reach = glm::length(gr.spacing);
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const float dm = original.at(i, j, k) - bone.at(i, j, k);
                if (dm < 1e-4f) continue;
                const glm::dvec3 p = bone.toPatient({i, j, k});
                double best = 1e9;
                for (const ToolPose& q : path) best = std::min(best, burr.sdf(q.toLocal(p)));
                if (best > reach) out.outsideMm3 += dm * bone.voxelVolume();
            }
    return out;
}

} // namespace

TEST(DrillPlunge, EveryBurrReachesItsDepthOnAnisotropicGridsAndRemovesWhatItSweeps) {
    const glm::dmat3 oblique = glm::dmat3(glm::rotate(glm::dmat4(1.0), 0.45, glm::normalize(glm::dvec3(1.0, 0.6, 0.2))));
    const Grid grids[] = {{{0.5, 0.5, 1.5}, glm::dmat3(1.0), "0.5x0.5x1.5"},
                          {{0.957, 0.957, 1.5}, glm::dmat3(1.0), "0.957x0.957x1.5 (the default CT)"},
                          {{0.5, 0.5, 1.5}, oblique, "0.5x0.5x1.5 oblique"},
                          {{0.5, 0.5, 0.5}, glm::dmat3(1.0), "0.5 isotropic"}};
    const glm::dvec3 axes[] = {{0, 0, 1}, glm::normalize(glm::dvec3(0.35, -0.2, 1.0))};
    const double depth = 4.0, speed = 1.0, limit = 20.0;
    for (const Grid& g : grids)
        for (const glm::dvec3& axis : axes)
            for (const BurrSpec& b : standardBurrs()) {
                // Every burr on the default CT's grid; on the others the smallest and largest of
                // each shape (the suite stays in seconds).
                const bool ct = g.spacing.x > 0.9;
                if (!ct && b.name != "Round 2 mm" && b.name != "Round 8 mm" && b.name != "Acorn 8 mm" && b.name != "Cylinder 3 mm")
                    continue;
                const Plunge p = plunge(g, b, axis, depth, speed, limit);
                std::printf("%-34s axis (%.2f %.2f %.2f) %-13s reached %.2f mm in %.2f s at %.2f N (peak %.2f); removed %.1f mm3 of %.1f swept "
                            "(%.1f %%), %.2f mm3 outside\n",
                            g.name, axis.x, axis.y, axis.z, b.name.c_str(), p.reachedMm, p.timeS, p.forceN, p.peakForceN, p.removedMm3, p.sweptMm3,
                            100.0 * (p.removedMm3 - p.sweptMm3) / std::max(p.sweptMm3, 1e-9), p.outsideMm3);
                EXPECT_GE(p.reachedMm, depth) << g.name << " " << b.name << ": the burr stalled";
                // 3 mm of air at 1 mm/s, then 4 mm of bone: within 3 s of the device's own time.
                EXPECT_LT(p.timeS, 3.0 + depth / speed + 3.0) << g.name << " " << b.name;
                // ...asking no more of the hand than a desktop device renders continuously.
                EXPECT_LT(p.peakForceN, 2.0) << g.name << " " << b.name;
                // Within 5 %, plus the partial-volume ramp's share, which grows as (voxel extent /
                // burr diameter)²: a 2 mm burr on 1.5 mm slices cuts a hole two voxels wide whose
                // ramped wall is as wide as its radius (measured: +24 % here, +41 % on the default
                // CT; 4–8 mm burrs ≤ 5 %).
                const double hMax = std::max({g.spacing.x, g.spacing.y, g.spacing.z});
                const double tol = 0.05 + 0.5 * (hMax / b.diameterMm) * (hMax / b.diameterMm);
                EXPECT_NEAR(p.removedMm3, p.sweptMm3, tol * p.sweptMm3) << g.name << " " << b.name;
                EXPECT_LT(p.outsideMm3, 0.01 * p.sweptMm3) << g.name << " " << b.name;
            }
}
