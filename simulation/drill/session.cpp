// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/session.h"
#include "simulation/drill/burrs.h"

#include "simulation/drill/flap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace trephine::drill {

namespace {
std::string jsonString(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        if (c == '\n') {
            o += "\\n";
            continue;
        }
        o += c;
    }
    return o + "\"";
}
std::string fmt(double v, int digits) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}
} // namespace

double percentile(std::vector<float> v, double p) {
    if (v.empty()) return 0.0;
    const std::size_t k = std::min(v.size() - 1, std::size_t(std::floor(p / 100.0 * double(v.size() - 1) + 0.5)));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

SessionReport makeReport(const DrillSimulator& sim, double durationS, double dt, bool hasPlan, const std::string& burr) {
    const DrillStats& s = sim.stats();
    SessionReport r;
    r.durationS = durationS;
    r.boneRemovedMm3 = s.removedMm3;
    r.hasPlan = hasPlan;
    r.removedOutsidePlanMm3 = s.removedOutsidePlanMm3;
    r.outsidePlanAreaMm2 = s.outsideAreaMm2;
    r.deepestCavityPenetrationMm = s.maxCavityDepthMm;
    r.brainContacts = s.brainContactEvents;
    r.brainContactS = double(s.brainContactTicks) * dt;
    r.meanForceN = s.contactTicks ? s.sumForceN / double(s.contactTicks) : 0.0;
    r.p95ForceN = percentile(s.forceSamples, 95);
    r.maxForceN = s.maxForceN;
    r.ticks = s.ticks;
    r.contactTicks = s.contactTicks;
    r.faults = s.faults;
    r.flapLifted = s.flapLifted;
    r.flapMm3 = s.flapMm3;
    r.burr = burr;
    if (const BrainCoupling* b = sim.brain()) {
        const BrainTouchStats bs = b->stats();
        r.brainSimulated = true;
        r.brainTouchS = bs.contactS;
        r.brainPeakForceN = bs.peakForceN;
        r.brainMaxDisplacementMm = bs.maxDisplacementMm;
        r.brainTouches = bs.contacts;
        r.femSteps = bs.femSteps;
        r.femDynamicElements = bs.dynamicElements;
        r.femBrainElements = bs.brainElements;
        if (b->failed()) r.warnings += b->failure() + "; ";
    }
    if (!hasPlan) r.warnings += "no plan: drilling outside the craniotomy not assessed; ";
    if (r.deepestCavityPenetrationMm > 0) r.warnings += "the burr passed the inner table (dura breach); ";
    if (r.brainContacts > 0) r.warnings += "the burr touched the brain; ";
    if (r.faults > 0) r.warnings += "device faults: force was cut; ";
    return r;
}

std::string SessionReport::toJson() const {
    char b[4096];
    std::snprintf(b, sizeof b,
                  "{\n  \"schema\": \"trephine-session-report\",\n  \"version\": 1,\n  \"duration_s\": %.3f,\n"
                  "  \"burr\": %s,\n  \"bone_removed_mm3\": %.3f,\n  \"plan\": %s,\n"
                  "  \"removed_outside_craniotomy_mm3\": %.3f,\n  \"outside_craniotomy_area_mm2\": %.1f,\n"
                  "  \"deepest_penetration_past_inner_table_mm\": %.2f,\n  \"brain_contacts\": %d,\n"
                  "  \"brain_contact_s\": %.3f,\n  \"force_n\": {\"mean\": %.3f, \"p95\": %.3f, \"max\": %.3f},\n"
                  "  \"ticks\": %lld,\n  \"contact_ticks\": %lld,\n  \"faults\": %lld,\n"
                  "  \"bone_flap\": {\"lifted\": %s, \"volume_mm3\": %.3f},\n"
                  "  \"brain\": {\"simulated\": %s, \"touch_s\": %.3f, \"touches\": %d, \"peak_force_n\": %.4f, "
                  "\"max_displacement_mm\": %.3f, \"fem_steps\": %lld, \"dynamic_elements\": %d, \"brain_elements\": %d},\n"
                  "  \"haptics\": {\"rate_hz\": %.1f, \"period_us\": {\"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}, "
                  "\"tick_cost_us\": {\"p50\": %.1f, \"p99\": %.1f}},\n  \"fem_choice\": %s,\n  \"warnings\": %s\n}\n",
                  durationS, jsonString(burr).c_str(), boneRemovedMm3, hasPlan ? "true" : "false", removedOutsidePlanMm3,
                  outsidePlanAreaMm2, deepestCavityPenetrationMm, brainContacts, brainContactS, meanForceN, p95ForceN,
                  maxForceN, ticks, contactTicks, faults, flapLifted ? "true" : "false", flapMm3, brainSimulated ? "true" : "false",
                  brainTouchS, brainTouches, brainPeakForceN, brainMaxDisplacementMm, femSteps, femDynamicElements, femBrainElements, rateHz, periodP50Us, periodP99Us, periodMaxUs, costP50Us,
                  costP99Us, jsonString(femChoice).c_str(), jsonString(warnings).c_str());
    return b;
}

std::string SessionReport::text() const {
    char b[2400];
    std::snprintf(b, sizeof b,
                  "session %.1f s with %s: %.0f mm³ of bone removed%s; deepest past the inner table %.1f mm; "
                  "%d brain contact(s) (%.2f s); force mean %.2f N, p95 %.2f N, max %.2f N; %s%s%s%s%s\n",
                  durationS, burr.c_str(), boneRemovedMm3,
                  hasPlan ? (" (" + std::to_string(int(std::lround(removedOutsidePlanMm3))) + " mm³ outside the plan, " +
                             std::to_string(int(std::lround(outsidePlanAreaMm2))) + " mm²)").c_str()
                          : " (no plan)",
                  deepestCavityPenetrationMm, brainContacts, brainContactS, meanForceN, p95ForceN, maxForceN,
                  flapLifted ? ("bone flap lifted (" + std::to_string(int(std::lround(flapMm3))) + " mm³)").c_str()
                             : "bone flap not lifted",
                  brainSimulated ? ("\nbrain: touched " + std::to_string(brainTouches) + " time(s) for " + fmt(brainTouchS, 2) +
                                    " s, peak force " + fmt(brainPeakForceN, 3) + " N, tissue displaced up to " +
                                    fmt(brainMaxDisplacementMm, 1) + " mm (FEM: " + std::to_string(femDynamicElements) + " of " +
                                    std::to_string(femBrainElements) + " elements dynamic, " + std::to_string(femSteps) + " steps)")
                                       .c_str()
                                 : "",
                  femChoice.empty() ? "" : ("\n" + femChoice).c_str(), warnings.empty() ? "" : "\nwarnings: ", warnings.c_str());
    return b;
}

SessionReport replaySession(DrillSimulator& sim, const Trajectory& t, double rateHz, bool hasPlan, const std::string& burr,
                            const std::function<void(double, const TickResult&)>& onTick, std::vector<FlapResult>* flaps,
                            const std::function<void(const FlapResult&)>& onFlap) {
    const double dt = 1.0 / rateHz;
    const double t0 = t.samples.front().t, dur = t.duration();
    sim.reset(t.at(t0).pose());
    const long long n = (long long)std::floor(dur * rateHz + 1e-9);
    bool liftWasDown = false;
    std::uint32_t burrTag = 0;
    for (long long k = 1; k <= n; ++k) {
        const double time = double(k) * dt;
        const TrajectorySample s = t.at(t0 + time);
        // The burr the recording says was in use (a live session's burr menu).
        const std::uint32_t tag = (s.buttons & kBurrBits) >> kBurrShift;
        if (tag != 0 && tag != burrTag && tag <= standardBurrs().size()) sim.setBurr(standardBurr(tag - 1).geometry());
        if (tag != 0) burrTag = tag;
        const TickResult r = sim.step(s.pose(), dt, (s.buttons & 1u) != 0, 1.0);
        const bool liftDown = (s.buttons & 4u) != 0; // devices::LiftFlapButton, as the haptic loop
        if (liftDown && !liftWasDown) {
            FlapResult f = sim.liftFlap();
            if (onFlap) onFlap(f);
            if (flaps) flaps->push_back(std::move(f));
        }
        liftWasDown = liftDown;
        if (onTick) onTick(time, r);
    }
    return makeReport(sim, dur, dt, hasPlan, burr);
}

} // namespace trephine::drill
