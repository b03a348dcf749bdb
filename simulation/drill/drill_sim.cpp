// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/drill_sim.h"

#include "simulation/drill/flap.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace trephine::drill {

namespace {

double sdRoundCone(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, double r1, double r2) {
    // Exact distance to the convex hull of two spheres (centres a, b; radii r1, r2).
    const glm::dvec3 ba = b - a;
    const double l2 = glm::dot(ba, ba);
    const double rr = r1 - r2;
    const double a2 = l2 - rr * rr;
    const double il2 = 1.0 / l2;
    const glm::dvec3 pa = p - a;
    const double y = glm::dot(pa, ba);
    const double z = y - l2;
    const glm::dvec3 w = pa * l2 - ba * y;
    const double x2 = glm::dot(w, w);
    const double y2 = y * y * l2;
    const double z2 = z * z * l2;
    const double k = (rr > 0 ? 1.0 : rr < 0 ? -1.0 : 0.0) * rr * rr * x2;
    if ((z > 0 ? 1.0 : -1.0) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - r2;
    if ((y > 0 ? 1.0 : -1.0) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - r1;
    return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

} // namespace

double BurrGeometry::cuttingEfficiency(double c) const {
    c = std::clamp(std::abs(c), 0.0, 1.0);
    switch (kind) {
    case BurrKind::Round: return 1.0;
    case BurrKind::Acorn: return 1.0 - 0.35 * c * c;             // its point: fewer edges meet the bone
    case BurrKind::Cylinder: return 1.0 - 0.65 * c * c * c * c;  // its end barely cuts
    }
    return 1.0;
}

double BurrGeometry::sdf(const glm::dvec3& p) const {
    const double r = radius;
    switch (kind) {
    case BurrKind::Round: return glm::length(p - glm::dvec3(0, 0, r)) - r;
    case BurrKind::Cylinder: return sdRoundCone(p, {0, 0, r}, {0, 0, 1.5 * r}, r, r);
    case BurrKind::Acorn: return sdRoundCone(p, {0, 0, 0.45 * r}, {0, 0, 1.15 * r}, 0.45 * r, r);
    }
    return 1e9;
}

glm::dvec3 BurrGeometry::centre() const {
    switch (kind) {
    case BurrKind::Round: return {0, 0, radius};
    case BurrKind::Cylinder: return {0, 0, 1.25 * radius};
    case BurrKind::Acorn: return {0, 0, 0.9 * radius};
    }
    return {0, 0, radius};
}

double BurrGeometry::boundingRadius() const {
    switch (kind) {
    case BurrKind::Round: return radius;
    case BurrKind::Cylinder: return 1.25 * radius;
    case BurrKind::Acorn: return 1.3 * radius;
    }
    return radius;
}

void BurrGeometry::shell(double spacing, std::vector<glm::dvec3>& points, std::vector<glm::dvec3>& normals) const {
    points.clear();
    normals.clear();
    const double R = boundingRadius();
    const int n = std::max(64, int(std::ceil(1.6 * 4.0 * M_PI * R * R / (spacing * spacing))));
    const glm::dvec3 c = centre();
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        // Fibonacci directions; the head is star-shaped about its centre: bisect along each.
        const double y = 1.0 - 2.0 * (i + 0.5) / n, rr = std::sqrt(std::max(0.0, 1.0 - y * y)), th = golden * i;
        const glm::dvec3 d(rr * std::cos(th), rr * std::sin(th), y);
        double lo = 0.0, hi = 2.0 * R + 1e-6;
        for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi);
            (sdf(c + d * mid) < 0 ? lo : hi) = mid;
        }
        const glm::dvec3 p = c + d * (0.5 * (lo + hi));
        const double h = 1e-4 * R;
        glm::dvec3 g(sdf(p + glm::dvec3(h, 0, 0)) - sdf(p - glm::dvec3(h, 0, 0)),
                     sdf(p + glm::dvec3(0, h, 0)) - sdf(p - glm::dvec3(0, h, 0)),
                     sdf(p + glm::dvec3(0, 0, h)) - sdf(p - glm::dvec3(0, 0, h)));
        points.push_back(p);
        normals.push_back(glm::length(g) > 0 ? glm::normalize(g) : d);
    }
}

namespace {
glm::dmat3 frameOf(const glm::dvec3& axis) {
    const glm::dvec3 z = glm::normalize(axis);
    const glm::dvec3 ref = std::abs(z.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
    const glm::dvec3 x = glm::normalize(glm::cross(ref, z));
    return glm::dmat3(x, glm::cross(z, x), z);
}
bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
} // namespace

glm::dvec3 ToolPose::toWorld(const glm::dvec3& local) const { return tip + frameOf(axis) * local; }
glm::dvec3 ToolPose::vectorToWorld(const glm::dvec3& local) const { return frameOf(axis) * local; }
glm::dvec3 ToolPose::toLocal(const glm::dvec3& world) const { return glm::transpose(frameOf(axis)) * (world - tip); }

DrillSimulator::DrillSimulator(BoneField& bone, const DrillParams& params) : m_bone(bone), m_p(params) {
    const glm::dvec3 s = glm::abs(bone.geometry().spacing);
    m_voxel = std::min({s.x, s.y, s.z});
    setBurr(m_burr);
}

void DrillSimulator::setBurr(const BurrGeometry& burr) {
    m_burr = burr;
    m_burr.shell(m_p.shellSpacingVoxels * m_voxel, m_shell, m_shellNormals);
}

void DrillSimulator::setWatch(const Image* brainMask, const Image* cavity) {
    m_brain = brainMask;
    m_cavity = cavity;
    // Patient → index once here, not per lookup in the haptic tick.
    if (m_brain) m_brainToIndex = glm::inverse(m_brain->geometry().indexToPatientMatrix());
    if (m_cavity) m_cavityToIndex = glm::inverse(m_cavity->geometry().indexToPatientMatrix());
}

double DrillSimulator::penetration(const ToolPose& pose) const {
    double worst = -1.0;
    const glm::dmat3 f = frameOf(pose.axis);
    for (const glm::dvec3& s : m_shell) worst = std::max(worst, double(m_bone.sample(pose.tip + f * s)) - m_p.contactLevel);
    return worst;
}

bool DrillSimulator::resolve(ToolPose& pose, glm::dvec3* normal, int iterations) const {
    const glm::dmat3 f = frameOf(pose.axis);
    // Pass over every shell point once: the active set (near or past the contact level) is all
    // the pushes and the bisection need to look at; a push moves the burr away from the bone.
    std::vector<int>& active = m_active;
    active.clear();
    for (std::size_t i = 0; i < m_shell.size(); ++i)
        if (double(m_bone.sample(pose.tip + f * m_shell[i])) > m_p.contactLevel - 0.35) active.push_back(int(i));
    auto activeInside = [&](const glm::dvec3& tip) {
        for (int i : active)
            if (double(m_bone.sample(tip + f * m_shell[std::size_t(i)])) > m_p.contactLevel) return true;
        return false;
    };
    bool first = true;
    for (int it = 0; it < iterations; ++it) {
        glm::dvec3 push(0.0);
        double deepest = 0.0;
        int inside = 0;
        for (int i : active) {
            const glm::dvec3 p = pose.tip + f * m_shell[std::size_t(i)];
            const double phi = double(m_bone.sample(p)) - m_p.contactLevel;
            if (phi <= 0.0) continue;
            const glm::dvec3 g = m_bone.gradient(p);
            const double gl = glm::length(g);
            ++inside;
            if (!(gl > 1e-9)) continue; // deep in flat bone: no direction here; the others decide
            // mm along −∇φ to the contact level (first order); the surface ramp is at least a
            // voxel wide, so a weak gradient (saturated bone) must not claim a long way out.
            const double depth = std::min(phi / std::max(gl, 0.5 / m_voxel), m_voxel);
            push += (-g / gl) * depth;
            deepest = std::max(deepest, depth);
        }
        if (inside == 0) break;
        const double pl = glm::length(push);
        if (!(pl > 0.0)) return false;
        const glm::dvec3 n = push / pl;
        if (first && normal) *normal = n;
        first = false;
        const glm::dvec3 before = pose.tip;
        pose.tip += n * (deepest + 0.01 * m_voxel);
        if (!activeInside(pose.tip)) {
            // First-order depths overshoot where the surface ramp bends: bisect back to the
            // contact along the push (the proxy rests on the surface, so the force is smooth).
            glm::dvec3 in = before, out = pose.tip;
            for (int b = 0; b < 5; ++b) {
                const glm::dvec3 mid = 0.5 * (in + out);
                (activeInside(mid) ? in : out) = mid;
            }
            pose.tip = out;
            break;
        }
    }
    return !anyInside(pose); // every point, once: the proxy never ends inside bone
}

bool DrillSimulator::anyInside(const ToolPose& pose) const {
    const glm::dmat3 f = frameOf(pose.axis);
    for (const glm::dvec3& s : m_shell)
        if (double(m_bone.sample(pose.tip + f * s)) > m_p.contactLevel) return true;
    return false;
}

void DrillSimulator::reset(const ToolPose& pose) {
    m_proxy = pose;
    m_proxy.axis = glm::normalize(pose.axis);
    if (anyInside(m_proxy)) resolve(m_proxy, nullptr, m_p.maxResolveIterations);
    m_held = false;
    m_lastDevice.reset();
}

TickResult DrillSimulator::fault() {
    TickResult r;
    r.proxy = m_proxy;
    r.fault = true;
    ++m_stats.faults;
    m_lastDevice.reset();
    return r;
}

TickResult DrillSimulator::step(const ToolPose& deviceIn, double dt, bool drillOn, double speed) {
    if (!finite(deviceIn.tip) || !finite(deviceIn.axis) || !(glm::length(deviceIn.axis) > 1e-9) || !(dt > 0) ||
        !std::isfinite(dt) || !std::isfinite(speed))
        return fault();
    ToolPose device = deviceIn;
    device.axis = glm::normalize(device.axis);
    m_time += dt;
    ++m_stats.ticks;
    TickResult r;

    // Follow the device in sub-steps of at most a quarter voxel (tip and burr centre).
    const glm::dvec3 c0 = m_proxy.toWorld(m_burr.centre()), c1 = device.toWorld(m_burr.centre());
    const double dist = std::max(glm::length(device.tip - m_proxy.tip), glm::length(c1 - c0));
    const int n = std::clamp(int(std::ceil(dist / (0.25 * m_voxel))), 1, 256);
    bool resolved = false;
    std::optional<ToolPose> blocked; // the next sub-step's pose when bone held the proxy short of it
    glm::dvec3 normal(0.0);
    // Far from any bone: jump (nothing to collide with along the way).
    const double reach = m_burr.boundingRadius() + dist + m_voxel;
    if (double(m_bone.maxInSphere(0.5 * (c0 + c1), reach)) <= m_p.contactLevel) {
        m_proxy = device;
    } else {
        for (int i = 1; i <= n; ++i) {
            // Aim at the device from wherever the proxy is now (it may have slid along bone).
            const double share = 1.0 / double(n - i + 1);
            ToolPose cand;
            cand.tip = m_proxy.tip + (device.tip - m_proxy.tip) * share;
            cand.axis = glm::normalize(glm::mix(m_proxy.axis, device.axis, share));
            if (anyInside(cand)) {
                glm::dvec3 nrm(0.0);
                // Held last tick too (a burr pressed into bone it is still cutting): a few
                // iterations find a slide if there is one; the full count failed a tick ago.
                if (!resolve(cand, &nrm, m_held ? 3 : m_p.maxResolveIterations)) { // stay at the last free pose, held by this one's bone
                    blocked = cand;
                    break;
                }
                resolved = true;
                normal = nrm;
                m_proxy = cand;
                break; // held by bone: the rest of the way is blocked too (slides ≤ a sub-step a tick)
            }
            m_proxy = cand;
        }
    }
    r.proxy = m_proxy;
    m_held = blocked.has_value();

    // Contact: the device is held back by bone, and the proxy rests on it. The contact normal:
    // the field's gradient over the shell points near the contact level.
    const glm::dvec3 sep = m_proxy.tip - device.tip;
    const double sepLen = glm::length(sep);
    // The contact patch: on the proxy's shell, or where it is held short of its next sub-step
    // (the bone there holds it, a steep edge of the field within a sub-step), on that pose's.
    const ToolPose& patch = blocked ? *blocked : m_proxy;
    const glm::dmat3 fr = frameOf(patch.axis);
    glm::dvec3 gsum(0.0), psum(0.0);
    double nearest = -1.0, wsum = 0.0, hsum = 0.0, hw = 0.0;
    if (resolved || blocked || sepLen > 1e-3 * m_voxel) {
        const double band = 0.25;
        const glm::dvec3 pushDir = sepLen > 1e-9 ? -sep / sepLen : glm::dvec3(0.0);
        for (std::size_t si = 0; si < m_shell.size(); ++si) {
            const glm::dvec3 p = patch.tip + fr * m_shell[si];
            const double phi = double(m_bone.sample(p));
            nearest = std::max(nearest, phi - m_p.contactLevel);
            const double w = phi - (m_p.contactLevel - band);
            if (w <= 0) continue;
            psum += w * p, wsum += w;
            // The bone the hand presses on: the patch's material weighted toward the leading face
            // (a burr in its hole touches the walls too, which may be another bone).
            const double lead = w * std::max(0.05, glm::dot(fr * m_shellNormals[si], pushDir));
            hsum += lead * double(m_bone.hardness(p)), hw += lead;
        }
        // The field's gradient at the weighted centre of the contact patch: sampling-independent
        // (an average of per-point gradients leans toward wherever the shell has more points).
        if (wsum > 0) gsum = m_bone.gradient(psum / wsum);
    }
    r.contact = blocked || ((resolved || sepLen > 1e-3 * m_voxel) && nearest > -0.05);
    if (r.contact) {
        if (glm::length(gsum) > 1e-12) normal = -glm::normalize(gsum);
        else if (!resolved) normal = sepLen > 0 ? sep / sepLen : glm::dvec3(0.0);
        r.normal = normal;
        r.penetrationMm = std::max(0.0, glm::dot(sep, normal));
        // The spring is as stiff as the bone it rests on (the diploë gives, the tables do not).
        r.hardness = hw > 0 ? hsum / hw : 0.0;
        glm::dvec3 f = m_p.material.stiffnessNPerMm(r.hardness) * sep;
        if (m_lastDevice) {
            const glm::dvec3 v = (device.tip - *m_lastDevice) / dt;
            f -= m_p.dampingNsPerMm * glm::dot(v, normal) * normal;
        }
        if (drillOn && m_p.vibrationN > 0) f += m_p.vibrationN * std::sin(2.0 * M_PI * m_p.vibrationHz * m_time) * normal;
        const double fl = glm::length(f);
        if (fl > m_p.maxForceN) f *= m_p.maxForceN / fl;
        if (!finite(f)) return fault();
        r.force = f;
        ++m_stats.contactTicks;
        const double mag = glm::length(f);
        m_stats.maxForceN = std::max(m_stats.maxForceN, mag);
        m_stats.sumForceN += mag;
        m_stats.forceSamples.push_back(float(mag));
        if (drillOn && speed > 0) r.removedMm3 = removeBone(mag, dt, std::clamp(speed, 0.0, 1.0), sepLen > 0.25 * m_voxel ? -sep / sepLen : glm::dvec3(0.0), patch);
    }
    m_lastDevice = device.tip;
    // Once the brain is open to touch, only a running drill's contacts count as craniotomy faults.
    watch(r, drillOn || !brain());
    if (BrainCoupling* b = brain()) { // the open skull: the brain pushes back on the tool's head
        // The head as a sphere of the burr's radius touching its tip (exact for round burrs).
        glm::dvec3 fb = b->toolForce(m_proxy.toWorld(glm::dvec3(0, 0, m_burr.radius)), m_burr.radius, dt);
        if (!finite(fb) || b->failed()) fb = glm::dvec3(0.0);
        r.brainForce = fb;
        glm::dvec3 f = r.force + fb;
        const double fl = glm::length(f);
        if (fl > m_p.maxForceN) f *= m_p.maxForceN / fl;
        r.force = f;
    }
    return r;
}

double DrillSimulator::removeBone(double forceN, double dt, double speed, const glm::dvec3& push, const ToolPose& held) {
    // Per voxel: its bone's rate per newton (cortical cuts slower), times the head's efficiency
    // where it meets the voxel, times this: the force (at least the idle cut) at this speed.
    const BoneMaterial& mat = m_p.material;
    const double drive = std::max(forceN, mat.idleCutN) * mat.speedEfficiency(speed) * dt;
    if (!(drive > 0)) return 0.0;
    // The rate is a depth per second (mm): a voxel `w` mm deep along the cut loses w⁻¹ of that in
    // occupancy, so the burr advances as fast on 1.5 mm slices as on 0.5 mm voxels.
    auto rateAt = [&](int i, int j, int k, double w) { return drive * mat.removalPerNs(double(m_bone.hardnessAt(i, j, k))) / w; };
    const glm::dvec3 c = m_proxy.toWorld(m_burr.centre());
    const glm::dvec3 spacing = glm::abs(m_bone.geometry().spacing);
    const double wMax = spacing.x + spacing.y + spacing.z; // the widest ramp (a box's diagonal extent)
    const double R = m_burr.boundingRadius() + wMax;
    const glm::dvec3 q = m_bone.toIndex(c);
    const glm::dvec3 rad = glm::dvec3(R) / spacing + 1.0;
    // patient direction → index axes, for the grid's extent along the burr's surface normal
    const glm::dmat3 toAxes = glm::transpose(m_bone.geometry().direction);
    const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(q - rad)), glm::ivec3(0));
    const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(q + rad)), m_bone.dims() - 1);
    double removed = 0, outside = 0;
    const double vv = m_bone.voxelVolume();
    const glm::dmat3 toLocal = glm::transpose(frameOf(m_proxy.axis));
    // The share of a voxel the burr covers, and the head's cutting efficiency there (from the
    // head's normal; deep inside the head, where the normal is not needed, the axis's).
    double eff = 1.0, depth = m_voxel; // the head's efficiency, the voxel's extent along its normal
    auto coverOf = [&](const glm::dvec3& local) {
        const double sd = m_burr.sdf(local);
        if (sd >= 0.5 * wMax) return 0.0;
        if (sd <= -0.5 * wMax) {
            eff = m_burr.cuttingEfficiency(1.0);
            depth = m_voxel;
            return 1.0;
        }
        const double e = 0.05 * m_voxel;
        const double xp = m_burr.sdf(local + glm::dvec3(e, 0, 0)), xm = m_burr.sdf(local - glm::dvec3(e, 0, 0));
        const double yp = m_burr.sdf(local + glm::dvec3(0, e, 0)), ym = m_burr.sdf(local - glm::dvec3(0, e, 0));
        const double zp = m_burr.sdf(local + glm::dvec3(0, 0, e)), zm = m_burr.sdf(local - glm::dvec3(0, 0, e));
        const glm::dvec3 g(xp - xm, yp - ym, zp - zm);
        const double gl = glm::length(g);
        eff = m_burr.cuttingEfficiency(gl > 1e-12 ? g.z / gl : 1.0);
        const glm::dvec3 n = gl > 1e-12 ? glm::transpose(toLocal) * (g / gl) : glm::dvec3(0, 0, 1);
        const double w = std::clamp(glm::dot(spacing, glm::abs(toAxes * n)), m_voxel, wMax);
        depth = w;
        const double kappa = 0.5 * (xp + xm + yp + ym + zp + zm - 6.0 * sd) / (e * e);
        const double c = std::clamp(kappa * w * w / 24.0, -0.25 * w, 0.25 * w);
        return std::clamp(0.5 - (sd + c) / w, 0.0, 1.0);
    };
    auto take = [&](int i, int j, int k, float target, float step) {
        const double dm = m_bone.removeAt(i, j, k, target, step);
        if (dm <= 0) return;
        removed += dm * vv;
        if (m_craniotomy) {
            const Craniotomy& cr = *m_craniotomy;
            const glm::dvec3 d = m_bone.toPatient(glm::dvec3(i, j, k)) - cr.centre;
            const glm::dvec3 inPlane = d - glm::dot(d, cr.normal) * cr.normal;
            if (glm::length(inPlane) > cr.radiusMm) {
                outside += dm * vv;
                const glm::dmat3 f = frameOf(cr.normal);
                m_outsideCells.insert({int(std::floor(glm::dot(inPlane, f[0]))), int(std::floor(glm::dot(inPlane, f[1])))});
            }
        }
    };
    for (int k = lo.z; k <= hi.z; ++k)
        for (int j = lo.y; j <= hi.y; ++j)
            for (int i = lo.x; i <= hi.x; ++i) {
                if (m_bone.at(i, j, k) <= 0.0f) continue;
                const glm::dvec3 p = m_bone.toPatient(glm::dvec3(i, j, k));
                // Share of the voxel the burr covers: linear in its signed distance over the
                // voxel box's extent along the burr's surface normal there, w = Σ sᵢ|nᵢ| (index
                // axes). A voxel weighs in the trilinear field (which holds the proxy) out to one
                // spacing along each axis, so its reach for cutting must be measured in the same
                // per-axis units: with the smallest spacing instead, a voxel 0.55 mm below the burr
                // on a 1.5 mm slice axis was never cut yet held the shell at the contact level
                // (the stall on anisotropic CTs). A linear ramp across a curved surface adds
                // volume (w²/12 per unit length of a cylinder of any radius); the surface is moved
                // in by c = κ·w²/24 (κ = half the sdf's Laplacian: 1/r on a round burr), which
                // cancels it for the swept wall a moving burr leaves and halves it on its cap.
                const double cover = coverOf(toLocal * (p - m_proxy.tip));
                if (cover <= 0.0) continue;
                take(i, j, k, float(1.0 - cover), float(rateAt(i, j, k, depth) * eff * cover));
            }
    // Grinding where the burr is held (the hand a quarter voxel or more ahead of it): a shell
    // point at the contact level on the burr's leading face (its normal within 70° of the push)
    // (on the pose it is held short of, when bone stopped it within a sub-step) is held up by the
    // 8 voxels of its trilinear cell, some of which may lie beyond the cover's reach (a small burr
    // on a coarse grid: its bottom is narrower than a voxel, so the cell's corners sit beside it,
    // within a spacing; or a steep edge of the field just ahead of a slowly cutting burr). Those voxels
    // are lowered, each by its least-norm share of the excess over a level a little below the
    // contact level, at the same force-set rate: every voxel that holds the burr against the hand
    // is one it is cutting. The sides are left to the cover (grinding every shell point widened a
    // 2 mm burr's hole by a fifth of a voxel all round).
    if (glm::length(push) > 0.5) {
        const double grindLevel = m_p.contactLevel - 0.05, holding = m_p.contactLevel - 0.02;
        m_grind.clear();
        const glm::dmat3 f = frameOf(held.axis);
        const glm::ivec3 d = m_bone.dims();
        const double pushDepth = std::clamp(glm::dot(spacing, glm::abs(toAxes * push)), m_voxel, wMax); // a voxel's extent along the push
        for (std::size_t si = 0; si < m_shell.size(); ++si) {
            if (glm::dot(f * m_shellNormals[si], push) < 0.34) continue;
            const glm::dvec3 pw = held.tip + f * m_shell[si];
            const double reading = double(m_bone.sample(pw));
            if (reading <= holding) continue; // not what holds the burr back
            const float headEff = float(m_burr.cuttingEfficiency(m_shellNormals[si].z));
            const double excess = reading - grindLevel;
            double w[8], w2 = 0.0;
            const glm::ivec3 base = m_bone.cell(pw, w);
            for (double x : w) w2 += x * x;
            if (!(w2 > 0.0)) continue;
            for (int c = 0; c < 8; ++c) {
                const glm::ivec3 v = base + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
                if (glm::any(glm::lessThan(v, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(v, d))) continue;
                const float share = float(excess * w[c] / w2);
                if (share <= 0.0f) continue;
                m_grind.push_back({(std::int64_t(v.z) * d.y + v.y) * d.x + v.x, share, headEff});
            }
        }
        // A voxel shared by several cells is lowered once, by the largest share asked of it.
        std::sort(m_grind.begin(), m_grind.end(), [](const Grind& a, const Grind& b) { return a.voxel < b.voxel || (a.voxel == b.voxel && a.share > b.share); });
        for (std::size_t g = 0; g < m_grind.size(); ++g) {
            if (g > 0 && m_grind[g].voxel == m_grind[g - 1].voxel) continue;
            const std::int64_t key = m_grind[g].voxel;
            const int i = int(key % d.x), j = int((key / d.x) % d.y), k = int(key / (std::int64_t(d.x) * d.y));
            take(i, j, k, m_bone.at(i, j, k) - m_grind[g].share, float(rateAt(i, j, k, pushDepth) * m_grind[g].eff));
        }
    }
    m_stats.removedMm3 += removed;
    m_stats.removedOutsidePlanMm3 += outside;
    m_stats.outsideAreaMm2 = double(m_outsideCells.size());
    return removed;
}

void DrillSimulator::watch(TickResult& r, bool count) {
    if (!m_brain && !m_cavity) return;
    const glm::dmat3 f = frameOf(m_proxy.axis);
    auto inside = [](const Image* m, const glm::dmat4& toIndex, const glm::dvec3& p) {
        const glm::ivec3 ijk(glm::round(glm::dvec3(toIndex * glm::dvec4(p, 1.0))));
        return m->geometry().containsIndex(ijk) && m->at(ijk.x, ijk.y, ijk.z) > 0.0;
    };
    bool brain = false;
    double depth = 0;
    for (std::size_t s = 0; s < m_shell.size(); s += 3) {
        const glm::dvec3 p = m_proxy.tip + f * m_shell[s];
        if (m_brain && !brain && inside(m_brain, m_brainToIndex, p)) brain = true;
        if (m_cavity && inside(m_cavity, m_cavityToIndex, p)) {
            // How deep: back along the tool axis until out of the cavity.
            double t = 0;
            while (t < 30.0 && inside(m_cavity, m_cavityToIndex, p + m_proxy.axis * t)) t += 0.25;
            depth = std::max(depth, t);
        }
    }
    r.brainContact = brain;
    r.cavityDepthMm = depth;
    if (!count) return; // touching the brain on purpose (the skull is open, the drill stopped)
    if (brain) ++m_stats.brainContactTicks;
    if (brain && !m_wasBrainContact) ++m_stats.brainContactEvents;
    m_wasBrainContact = brain;
    m_stats.maxCavityDepthMm = std::max(m_stats.maxCavityDepthMm, depth);
}

FlapResult DrillSimulator::liftFlap() { return liftFlap(FlapParams{}); }

FlapResult DrillSimulator::liftFlap(const FlapParams& p) {
    const std::optional<Craniotomy>& outline = m_flapOutline ? m_flapOutline : m_craniotomy;
    if (!outline) {
        FlapResult r;
        r.message = "No craniotomy is planned: there is no flap to lift (plan one in Planning).";
        return r;
    }
    FlapResult r = drill::liftFlap(m_bone, *outline, p);
    if (r.lifted) {
        m_stats.flapLifted = true;
        m_stats.flapMm3 += r.volumeMm3;
    }
    return r;
}

} // namespace trephine::drill
