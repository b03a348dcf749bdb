// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/session/craniotomy_setup.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "simulation/common/error.h"
#include "simulation/image/ray_march.h"

namespace trephine::session {

const char* toString(SliceReconstruction r) {
    switch (r) {
    case SliceReconstruction::AsScanned: return "as-scanned";
    case SliceReconstruction::BSpline: return "bspline";
    case SliceReconstruction::CatmullRom: return "catmull-rom";
    case SliceReconstruction::ShapeBased: return "shape-based";
    }
    return "?";
}

SliceReconstruction sliceReconstructionFromString(const std::string& s) {
    for (const auto r : {SliceReconstruction::AsScanned, SliceReconstruction::BSpline, SliceReconstruction::CatmullRom,
                         SliceReconstruction::ShapeBased})
        if (s == toString(r)) return r;
    throw Error("'" + s + "' is not a slice reconstruction (as-scanned, bspline, catmull-rom or shape-based)");
}

std::string CraniotomySetup::reconstructionNote() const {
    if (sliceFactor <= 1) return {};
    char b[160];
    std::snprintf(b, sizeof b, "%.2g mm slices refined %dx (%s) to %.2g mm", scanned.spacing.z, sliceFactor,
                  reconstruction == SliceReconstruction::CatmullRom   ? "Catmull-Rom"
                  : reconstruction == SliceReconstruction::ShapeBased ? "shape-based"
                                                                      : "B-spline",
                  ct.geometry().spacing.z);
    return b;
}

RefinedImages refineCaseImages(const Image& ct, std::optional<Image> brainMask, std::optional<Image> cavity, SliceReconstruction r) {
    RefinedImages out;
    out.factor = r == SliceReconstruction::AsScanned ? 1 : sliceRefinementFactor(ct.geometry());
    if (out.factor <= 1) {
        out.factor = 1;
        out.ct = ct;
        out.brainMask = std::move(brainMask);
        out.cavity = std::move(cavity);
        return out;
    }
    const SliceKernel k = r == SliceReconstruction::CatmullRom   ? SliceKernel::CatmullRom
                          : r == SliceReconstruction::ShapeBased ? SliceKernel::ShapeBased
                                                                 : SliceKernel::BSpline;
    out.ct = refineSlices(ct, out.factor, k, 400.0); // the bone's surface (CT-Bone, the drill's ramp centre)
    for (auto [in, o] : {std::pair{&brainMask, &out.brainMask}, std::pair{&cavity, &out.cavity}})
        if (*in) {
            Image m = std::move(**in);
            m.setModality(Modality::Mask); // nearest slice: a mask gains no new labels
            *o = refineSlices(m, out.factor);
        }
    return out;
}

CraniotomySetup makeCraniotomySetup(Image ct, std::optional<Image> brainMask, std::optional<Image> cavity,
                                    const std::optional<PlannedTrajectory>& plan, bool hadPlan, std::string caseDir) {
    CraniotomySetup s;
    s.scanned = ct.geometry();
    s.ct = std::move(ct);
    s.brainMask = std::move(brainMask);
    s.cavity = std::move(cavity);
    s.caseDir = std::move(caseDir);
    for (const auto* m : {&s.brainMask, &s.cavity})
        if (*m && (*m)->geometry().dims != s.ct.geometry().dims)
            throw Error(std::string(m == &s.brainMask ? "the brain mask" : "the cavity") +
                        " is not on the CT's grid (rebuild the case's brain model)");
    const double length = plan ? glm::length(plan->target - plan->entry) : 0.0;
    if (plan && length > 0) {
        s.outward = -(plan->target - plan->entry) / length;
        s.craniotomy = drill::Craniotomy{plan->entry, s.outward, plan->craniotomyRadiusMm};
        s.flap = *s.craniotomy;
        // The plan's entry is on the skin: drilling starts where the trajectory meets the bone.
        s.entry = plan->entry;
        MarchOptions m;
        m.tMin = -20.0;
        m.tMax = length;
        m.step = 0.25;
        if (const auto t = firstCrossing(plan->entry, -s.outward, m, BoneAt{s.ct})) s.entry = plan->entry - s.outward * *t;
    } else {
        s.entry = topOfHead(s.ct);
        s.outward = {0, 0, 1};
        s.note = hadPlan ? "the plan has no complete trajectory: starting at the top of the head"
                         : "no plan: starting at the top of the head (drilling outside a craniotomy is not assessed)";
        s.flap = drill::Craniotomy{s.entry, s.outward, 15.0};
    }
    return s;
}

double skullThicknessMm(const CraniotomySetup& s) {
    const auto span = firstSpan(s.entry, -s.outward, 0.0, 40.0, 0.1, 2.0, 3.0, BoneAt{s.ct});
    return span ? std::max(0.0, span->end) : 0.0;
}

std::optional<glm::dvec3> brainSurfaceUnderFlap(const CraniotomySetup& s) {
    if (!s.brainMask) return std::nullopt;
    MarchOptions m;
    m.tMin = -10.0;
    m.tMax = 80.0;
    m.step = 0.25;
    if (const auto t = firstCrossing(s.flap.centre, -s.flap.normal, m, InsideMask{*s.brainMask})) return s.flap.centre - s.flap.normal * *t;
    return std::nullopt;
}

drill::Trajectory flapTrajectory(const CraniotomySetup& s, const drill::BurrSpec& burr, double secondsPerTurn, bool touch,
                                 std::string* summary) {
    const double thick = skullThicknessMm(s);
    if (thick <= 0) throw Error("no bone under the entry to cut through");
    // The burr's outer edge runs on the outline. Around it the cut goes as deep as the skull's
    // inner surface under each point of the circle (the head curves away from the entry's plane,
    // and its thickness varies) and 0.3 mm more, just through it. (It took 1.5 mm more while the
    // burr stalled in the anisotropic CT's bone and the proxy lagged the hand.)
    const double radius = std::max(2.0, s.flap.radiusMm - 0.5 * burr.diameterMm);
    glm::dvec3 u, v;
    drill::circleFrame(s.outward, u, v);
    std::vector<double> depth(72);
    for (std::size_t i = 0; i < depth.size(); ++i) {
        const double th = 2.0 * M_PI * double(i) / double(depth.size());
        const glm::dvec3 p0 = s.entry + (u * std::cos(th) + v * std::sin(th)) * radius;
        // Where the bone ends below p0 (mm along −normal from the entry's plane).
        const auto span = firstSpan(p0, -s.outward, -15.0, 40.0, 0.1, 2.0, std::numeric_limits<double>::infinity(), BoneAt{s.ct});
        depth[i] = (span ? span->end : thick) + 0.3;
    }
    auto depthAt = [&depth](double th) {
        const double x = std::fmod(th / (2.0 * M_PI) + 1.0, 1.0) * double(depth.size());
        const std::size_t i = std::size_t(x) % depth.size(), j = (i + 1) % depth.size();
        const double f = x - std::floor(x);
        return depth[i] * (1 - f) + depth[j] * f;
    };
    drill::Trajectory t = drill::makeFlapTrajectory(s.entry, s.outward, radius, depthAt, secondsPerTurn);
    const auto [lo, hi] = std::minmax_element(depth.begin(), depth.end());
    char line[400];
    std::snprintf(line, sizeof line,
                  "skull %.1f mm thick under the entry: cutting a %.1f mm circle %.1f to %.1f mm deep (following the "
                  "skull) in 5 turns and 3 cleaning rounds, then lifting the flap\n",
                  thick, radius, *lo, *hi);
    std::string text = line;
    if (touch) {
        const auto surf = brainSurfaceUnderFlap(s);
        if (!surf) throw Error("the case has no brain mask under the flap (build its brain model)");
        // Through the opening to the brain, press 6 mm in over 2 s, hold, let go.
        const glm::dquat q = drill::orientationOf(s.outward);
        double tt = t.samples.back().t;
        auto key = [&](double dtS, const glm::dvec3& tip) {
            tt += dtS;
            drill::TrajectorySample k;
            k.t = tt;
            k.tip = tip;
            k.orientation = q;
            t.samples.push_back(k);
        };
        key(0.5, t.samples.back().tip);
        key(1.5, *surf + s.outward * 5.0);
        key(1.0, *surf + s.outward * 0.5);
        key(2.0, *surf - s.outward * 6.0);
        key(1.0, *surf - s.outward * 6.0);
        key(1.5, *surf + s.outward * 8.0);
        key(0.5, *surf + s.outward * 8.0);
        std::snprintf(line, sizeof line, "then pressing the brain (surface %.1f mm under the flap's centre) 6 mm deep and letting go\n",
                      glm::length(*surf - s.flap.centre));
        text += line;
    }
    if (summary) *summary = text;
    return t;
}

glm::dmat4 toolMatrix(const drill::ToolPose& p) {
    const glm::dvec3 z = glm::normalize(p.axis);
    const glm::dvec3 ref = std::abs(z.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
    const glm::dvec3 x = glm::normalize(glm::cross(ref, z)), y = glm::cross(z, x);
    glm::dmat4 m(1.0);
    m[0] = glm::dvec4(x, 0);
    m[1] = glm::dvec4(y, 0);
    m[2] = glm::dvec4(z, 0);
    m[3] = glm::dvec4(p.tip, 1);
    return m;
}

glm::dvec3 trainerUp(const glm::dvec3& out) {
    const glm::dvec3 ref = std::abs(out.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
    return glm::normalize(ref - out * glm::dot(ref, out));
}

void configureSimulator(drill::DrillSimulator& sim, const CraniotomySetup& s, const drill::BurrSpec& burr) {
    sim.setBurr(burr.geometry());
    sim.setWatch(s.brainMask ? &*s.brainMask : nullptr, s.cavity ? &*s.cavity : nullptr);
    sim.setCraniotomy(s.craniotomy);
    sim.setFlapOutline(s.flap);
}

} // namespace trephine::session
