// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/flap.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

namespace trephine::drill {

FlapResult liftFlap(BoneField& bone, const Craniotomy& plan, const FlapParams& p) {
    FlapResult res;
    const glm::dvec3 n = glm::normalize(plan.normal), c = plan.centre;
    const glm::dvec3 ref = std::abs(n.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(ref, n)), v = glm::cross(n, u);
    const double rOut = plan.radiusMm + p.marginMm, hMax = p.depthMm;
    const glm::ivec3 dims = bone.dims();
    const glm::dvec3 sp = glm::abs(bone.geometry().spacing);
    const double band = 1.5 * std::max({sp.x, sp.y, sp.z}); // one and a half voxels: the border shell
    // The search cylinder's index bounds (its 8 corners bound it in any grid orientation).
    glm::dvec3 lo(1e30), hi(-1e30);
    for (int a = -1; a <= 1; a += 2)
        for (int b = -1; b <= 1; b += 2)
            for (int h = -1; h <= 1; h += 2) {
                const glm::dvec3 q = bone.toIndex(c + u * (a * rOut) + v * (b * rOut) + n * (h * hMax));
                lo = glm::min(lo, q);
                hi = glm::max(hi, q);
            }
    const glm::ivec3 ilo = glm::max(glm::ivec3(glm::floor(lo)), glm::ivec3(0));
    const glm::ivec3 ihi = glm::min(glm::ivec3(glm::ceil(hi)), dims - 1);
    if (glm::any(glm::greaterThan(ilo, ihi))) {
        res.message = "The planned craniotomy lies outside the CT: there is no flap to lift.";
        return res;
    }
    const glm::ivec3 ext = ihi - ilo + 1;
    const std::size_t count = std::size_t(ext.x) * std::size_t(ext.y) * std::size_t(ext.z);
    auto local = [&](int i, int j, int k) { return (std::size_t(k - ilo.z) * std::size_t(ext.y) + std::size_t(j - ilo.y)) * std::size_t(ext.x) + std::size_t(i - ilo.x); };
    // 0 outside the cylinder, 1 inside, 2 border shell, | 4 once filled.
    std::vector<std::uint8_t> cls(count, 0);
    std::vector<float> angle(count, 0.f);
    std::vector<glm::ivec3> queue;
    for (int k = ilo.z; k <= ihi.z; ++k)
        for (int j = ilo.y; j <= ihi.y; ++j)
            for (int i = ilo.x; i <= ihi.x; ++i) {
                const glm::dvec3 d = bone.toPatient(glm::dvec3(i, j, k)) - c;
                const double h = glm::dot(d, n), x = glm::dot(d, u), y = glm::dot(d, v), r = std::hypot(x, y);
                if (r > rOut || std::abs(h) > hMax) continue;
                const std::size_t l = local(i, j, k);
                // The border: the cylinder's shell, and the CT's own faces (bone running out of
                // the scan is bone the flap may hang on).
                const bool face = i == 0 || j == 0 || k == 0 || i == dims.x - 1 || j == dims.y - 1 || k == dims.z - 1;
                cls[l] = (face || r > rOut - band || std::abs(h) > hMax - band) ? 2 : 1;
                angle[l] = float(std::atan2(y, x));
                // Seeds: bone in the middle half of the planned disc.
                if (r <= 0.5 * plan.radiusMm && bone.at(i, j, k) >= p.boneLevel) {
                    cls[l] |= 4;
                    queue.push_back({i, j, k});
                }
            }
    if (queue.empty()) {
        res.message = "There is no bone left inside the outline to lift.";
        return res;
    }
    static const glm::ivec3 nb[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (std::size_t q = 0; q < queue.size(); ++q) {
        const glm::ivec3 a = queue[q];
        if ((cls[local(a.x, a.y, a.z)] & 3) == 2) res.attached = true;
        for (const glm::ivec3& o : nb) {
            const glm::ivec3 b = a + o;
            if (glm::any(glm::lessThan(b, ilo)) || glm::any(glm::greaterThan(b, ihi))) continue;
            const std::size_t lb = local(b.x, b.y, b.z);
            if ((cls[lb] & 3) == 0 || (cls[lb] & 4) || bone.at(b.x, b.y, b.z) < p.boneLevel) continue;
            cls[lb] |= 4;
            queue.push_back(b);
        }
    }
    if (res.attached) {
        // Where it holds: the 10° sectors in which the filled bone runs without a gap from the
        // seeds' radius out to the border (each voxel smeared over its footprint, so only a cut
        // wider than a voxel counts as a gap). A flap held only below (through the cylinder's
        // floor or the scan's faces) reports 0°.
        const double half = 0.5 * glm::length(sp), r0 = 0.5 * plan.radiusMm;
        const int radial = std::max(1, int(std::ceil((rOut - r0) / half)));
        std::vector<std::uint8_t> hit(std::size_t(36 * radial), 0);
        std::vector<double> deepest(36, 0.0); // per sector: the lowest filled bone over the outline's band
        for (const glm::ivec3& a : queue) {
            const glm::dvec3 d = bone.toPatient(glm::dvec3(a)) - c;
            const double x = glm::dot(d, u), y = glm::dot(d, v), r = std::hypot(x, y);
            if (r + half < r0) continue;
            if (r >= r0 && r <= plan.radiusMm) {
                const int s0 = (int(std::floor((std::atan2(y, x) + M_PI) / (2 * M_PI) * 36.0)) % 36 + 36) % 36;
                deepest[std::size_t(s0)] = std::min(deepest[std::size_t(s0)], glm::dot(d, n));
            }
            const double th = std::atan2(y, x), dth = r > half ? std::asin(std::min(1.0, half / r)) : M_PI;
            const int b0 = int(std::floor((th - dth + M_PI) / (2 * M_PI) * 36.0)), b1 = int(std::floor((th + dth + M_PI) / (2 * M_PI) * 36.0));
            const int q0 = std::max(0, int(std::floor((r - half - r0) / half))), q1 = std::min(radial - 1, int(std::floor((r + half - r0) / half)));
            for (int bb = b0; bb <= b1; ++bb)
                for (int qq = q0; qq <= q1; ++qq) hit[std::size_t(((bb % 36) + 36) % 36 * radial + qq)] = 1;
        }
        int held = 0;
        glm::dvec3 toward(0.0);
        for (int bb = 0; bb < 36; ++bb) {
            bool all = true;
            for (int qq = 0; qq < radial && all; ++qq) all = hit[std::size_t(bb * radial + qq)] != 0;
            held += all;
            if (!all) continue;
            const double th = (bb + 0.5) / 36.0 * 2 * M_PI - M_PI;
            toward += u * std::cos(th) + v * std::sin(th);
            res.heldDepthMm = std::max(res.heldDepthMm, -deepest[std::size_t(bb)]);
        }
        res.attachedDeg = 10.0 * held;
        if (glm::length(toward) > 1e-9) res.heldToward = glm::normalize(toward);
    }
    if (res.attached) {
        // Where, in the patient's words (LPS: +x left, +y posterior, +z superior).
        std::string where;
        if (glm::length(res.heldToward) > 0) {
            const glm::dvec3 t = res.heldToward;
            const char* names[3][2] = {{"right", "left"}, {"anterior", "posterior"}, {"inferior", "superior"}};
            for (int k = 0; k < 3; ++k)
                if (std::abs(t[k]) >= 0.35) where += std::string(where.empty() ? "" : "-") + names[k][t[k] > 0 ? 1 : 0];
            if (!where.empty()) where = ", mostly on its " + where + " side";
        }
        char buf[400];
        std::snprintf(buf, sizeof buf,
                      "The flap is still attached: its bone reaches the skull beyond the outline over about %.0f° "
                      "of the rim%s (or below it; bone down to %.1f mm below the entry there). Cut the outline "
                      "through the inner table all the way round.",
                      res.attachedDeg, where.c_str(), res.heldDepthMm);
        res.message = buf;
        return res;
    }
    // Free: clear the flap and the partial voxels touching it (inside the cylinder).
    const double vv = bone.voxelVolume();
    auto clear = [&](int i, int j, int k) {
        const float before = bone.at(i, j, k);
        if (before <= 0.f) return;
        bone.removeAt(i, j, k, 0.f, 1.f);
        res.volumeMm3 += double(before) * vv;
        ++res.voxels;
    };
    for (const glm::ivec3& a : queue) {
        clear(a.x, a.y, a.z);
        for (const glm::ivec3& o : nb) {
            const glm::ivec3 b = a + o;
            if (glm::any(glm::lessThan(b, ilo)) || glm::any(glm::greaterThan(b, ihi))) continue;
            const std::size_t lb = local(b.x, b.y, b.z);
            if ((cls[lb] & 3) != 0 && !(cls[lb] & 4)) clear(b.x, b.y, b.z);
        }
    }
    res.lifted = true;
    char buf[160];
    std::snprintf(buf, sizeof buf, "Bone flap lifted: %.0f mm³ of bone (%lld voxels).", res.volumeMm3, res.voxels);
    res.message = buf;
    return res;
}

} // namespace trephine::drill
