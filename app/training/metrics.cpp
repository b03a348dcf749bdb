// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/training/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>

#include "simulation/common/error.h"
#include "simulation/drill/burrs.h"

namespace trephine::training {
namespace {

using json = nlohmann::json;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string hex64(std::uint64_t h) {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", (unsigned long long)h);
    return b;
}
std::uint64_t fnv1a(const std::string& s) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

/// The bone's thickness (mm) in the column through in-plane point (a, b) of the map's frame.
float column(const drill::BoneField& f, const CutMap& m, const MetricsParams& p, double a, double b) {
    const glm::dvec3 base = m.centre + m.u * a + m.v * b;
    double sum = 0;
    for (double s = -p.columnBelowMm; s <= p.columnAboveMm + 1e-9; s += p.columnStepMm) sum += f.sample(base + m.normal * s);
    return float(sum * p.columnStepMm);
}

constexpr int kOutlineRadialPerMm = 4; // samples along each ray of the outline

/// Columns along the 360 rays of the outline, r from 0 to radius + margin.
std::vector<float> rayColumns(const drill::BoneField& f, const CutMap& m, const MetricsParams& p) {
    const int nr = int(std::ceil((m.radiusMm + p.mapMarginMm) * kOutlineRadialPerMm)) + 1;
    std::vector<float> out(std::size_t(360 * nr));
    for (int d = 0; d < 360; ++d) {
        const double th = double(d) * M_PI / 180.0;
        for (int k = 0; k < nr; ++k) {
            const double r = double(k) / kOutlineRadialPerMm;
            out[std::size_t(d * nr + k)] = column(f, m, p, r * std::cos(th), r * std::sin(th));
        }
    }
    return out;
}

std::vector<float> mapColumns(const drill::BoneField& f, const CutMap& m, const MetricsParams& p) {
    std::vector<float> out(std::size_t(m.n) * std::size_t(m.n));
    for (int row = 0; row < m.n; ++row)
        for (int col = 0; col < m.n; ++col) {
            const glm::dvec2 c = m.cellCentre(col, row);
            out[std::size_t(row * m.n + col)] = column(f, m, p, c.x, c.y);
        }
    return out;
}

double angleOf(const CutMap& m, const glm::dvec3& p, double* radius) {
    const glm::dvec3 d = p - m.centre;
    const double a = glm::dot(d, m.u), b = glm::dot(d, m.v);
    if (radius) *radius = std::hypot(a, b);
    double deg = std::atan2(b, a) * 180.0 / M_PI;
    return deg < 0 ? deg + 360.0 : deg;
}

} // namespace

glm::dvec2 CutMap::cellCentre(int col, int row) const {
    const double half = 0.5 * double(n) * cellMm;
    return {-half + (double(col) + 0.5) * cellMm, -half + (double(row) + 0.5) * cellMm};
}

float CutMap::removedFraction(int col, int row) const {
    const std::size_t i = std::size_t(row * n + col);
    if (i >= beforeMm.size() || i >= afterMm.size() || beforeMm[i] < 1.0f) return kNaN;
    return std::clamp(1.0f - afterMm[i] / beforeMm[i], 0.0f, 1.0f);
}

std::map<std::string, std::optional<double>> SessionMetrics::values() const {
    std::map<std::string, std::optional<double>> v;
    v["duration_s"] = durationS;
    v["time_to_flap_s"] = timeToFlapS;
    v["flap_lifted"] = flapLifted ? 1.0 : 0.0;
    v["removed_inside_mm3"] = removedInsideMm3;
    v["removed_outside_mm3"] = removedOutsideMm3;
    v["outline_mean_dev_mm"] = outlineMeanDevMm;
    v["outline_max_dev_mm"] = outlineMaxDevMm;
    v["outline_cut_deg"] = outlineCutDeg;
    v["breaches"] = double(breaches.size());
    v["deepest_mm"] = deepestMm;
    v["brain_contacts_drilling"] = double(brainContactsDrilling);
    v["mean_force_n"] = meanForceN;
    v["p95_force_n"] = p95ForceN;
    v["max_force_n"] = maxForceN;
    v["time_above_force_s"] = timeAboveForceS;
    v["path_length_mm"] = pathLengthMm;
    v["idle_s"] = idleS;
    v["burr_changes"] = double(burrChanges);
    v["brain_peak_force_n"] = brainTouched ? std::optional<double>(brainPeakForceN) : std::nullopt;
    v["brain_max_displacement_mm"] = brainTouched ? std::optional<double>(brainMaxDisplacementMm) : std::nullopt;
    return v;
}

std::string caseFingerprint(const ImageGeometry& g) {
    char b[512];
    std::snprintf(b, sizeof b, "%d %d %d|%.4f %.4f %.4f|%.3f %.3f %.3f|%.5f %.5f %.5f %.5f %.5f %.5f %.5f %.5f %.5f", g.dims.x, g.dims.y,
                  g.dims.z, g.spacing.x, g.spacing.y, g.spacing.z, g.origin.x, g.origin.y, g.origin.z, g.direction[0][0],
                  g.direction[0][1], g.direction[0][2], g.direction[1][0], g.direction[1][1], g.direction[1][2], g.direction[2][0],
                  g.direction[2][1], g.direction[2][2]);
    return hex64(fnv1a(b));
}

std::string burrSetFingerprint() {
    std::string s;
    for (const drill::BurrSpec& b : drill::standardBurrs()) {
        char line[160];
        std::snprintf(line, sizeof line, "%s|%d|%.3f;", b.name.c_str(), int(b.shape), b.diameterMm);
        s += line;
    }
    return hex64(fnv1a(s));
}

SessionMetrics computeMetrics(session::SimulationSession& ses, const drill::Trajectory& rec, const MetricsParams& p,
                              const std::function<void(double)>& progress,
                              const std::function<void(double, const drill::TickResult&)>& onTick) {
    if (rec.samples.size() < 2) throw Error("the recording is empty (fewer than two samples): nothing to measure");
    const session::CraniotomySetup& setup = ses.setup();
    {
        // A recording of another case: its tool path lies nowhere near this CT.
        const auto [lo, hi] = setup.ct.geometry().patientBounds();
        double far = 0;
        for (std::size_t i = 0; i < rec.samples.size(); i += std::max<std::size_t>(1, rec.samples.size() / 64)) {
            const glm::dvec3 q = glm::clamp(rec.samples[i].tip, lo, hi);
            far = std::max(far, glm::length(q - rec.samples[i].tip));
        }
        if (far > 100.0) {
            char b[200];
            std::snprintf(b, sizeof b, "the recording's tool path lies %.0f mm outside this case's CT: is it a recording of another case?", far);
            throw Error(b);
        }
    }
    SessionMetrics m;
    m.params = p;
    m.burr = ses.burr().name;
    m.caseFingerprint = caseFingerprint(setup.scanned); // the case as scanned, however it is reconstructed
    m.burrSet = burrSetFingerprint();
    m.durationS = rec.duration();

    CutMap& map = m.map;
    map.centre = setup.flap.centre;
    map.normal = glm::normalize(setup.flap.normal);
    drill::circleFrame(map.normal, map.u, map.v);
    map.radiusMm = setup.flap.radiusMm;
    map.cellMm = p.mapCellMm;
    map.n = int(std::ceil(2.0 * (map.radiusMm + p.mapMarginMm) / p.mapCellMm));
    drill::BoneField& bone = ses.drill().bone();
    map.beforeMm = mapColumns(bone, map, p);
    const std::vector<float> raysBefore = rayColumns(bone, map, p);

    // The ticks.
    const double t0 = rec.samples.front().t;
    std::vector<float> contactForces;
    bool inBreach = false, brainWasTouched = false, liftWasDown = false;
    Breach cur;
    glm::dvec3 lastTip = rec.samples.front().tip;
    bool haveLast = false;
    double windowEnd = p.windowS, windowPath = 0, windowRemoved = 0, windowForce = 0, lastProgress = -1;
    std::uint32_t burrTag = (rec.samples.front().buttons & drill::kBurrBits) >> drill::kBurrShift;
    double dtTick = 0.001, prevT = 0, lastBrainContact = -1e9;
    std::vector<drill::FlapResult> flaps;
    auto closeWindow = [&](double end, double len) {
        m.seriesT.push_back(float(end));
        m.seriesForceN.push_back(float(windowForce));
        const drill::DrillStats& st = ses.drill().stats();
        m.seriesRemovedMm3.push_back(float(st.removedMm3 + st.flapMm3));
        if (windowPath / len < p.idleSpeedMmS && windowRemoved <= 0) m.idleS += len;
        windowPath = windowRemoved = windowForce = 0;
    };
    auto tick = [&](double t, const drill::TickResult& r) {
        dtTick = t - prevT;
        prevT = t;
        const drill::TrajectorySample smp = rec.at(t0 + t);
        const bool drilling = !m.flapLifted;
        const double f = glm::length(r.force);
        if (r.contact && drilling) {
            contactForces.push_back(float(f));
            if (f > p.forceThresholdN) m.timeAboveForceS += dtTick;
        }
        // Path of the tool as shown (the proxy).
        if (haveLast) {
            const double step = glm::length(r.proxy.tip - lastTip);
            m.pathLengthMm += step;
            windowPath += step;
        }
        lastTip = r.proxy.tip;
        haveLast = true;
        windowRemoved += r.removedMm3;
        windowForce = std::max(windowForce, f);
        // Breaches: while the skull is closed (once the flap is off, the tool goes into the
        // cavity on purpose, to touch the brain).
        const double depth = drilling ? r.cavityDepthMm : 0.0;
        m.deepestMm = std::max(m.deepestMm, depth);
        if (depth > p.breachMm) {
            if (!inBreach) {
                cur = Breach{};
                cur.startS = t;
                inBreach = true;
            }
            cur.endS = t;
            if (depth > cur.depthMm) {
                cur.depthMm = depth;
                cur.at = r.proxy.tip;
            }
        } else if (inBreach) {
            inBreach = false;
            cur.angleDeg = angleOf(map, cur.at, &cur.radiusMm);
            m.breaches.push_back(cur);
            char b[160];
            std::snprintf(b, sizeof b, "dura breach %.1f mm deep at %.0f°, %.1f mm from the centre", cur.depthMm, cur.angleDeg, cur.radiusMm);
            m.events.push_back({cur.startS, "breach", b});
        }
        // The brain touched while drilling (the mask, before the flap came away); a touch ends
        // after 0.25 s without contact (the burr grazing the mask flickers in and out).
        if (drilling && r.brainContact) {
            if (!brainWasTouched && t - lastBrainContact > 0.25) {
                ++m.brainContactsDrilling;
                m.events.push_back({t, "brain_contact", "the burr touched the brain while drilling"});
            }
            lastBrainContact = t;
        }
        brainWasTouched = r.brainContact;
        // Burr changes (the recording's burr bits).
        const std::uint32_t tag = (smp.buttons & drill::kBurrBits) >> drill::kBurrShift;
        if (tag != 0 && burrTag != 0 && tag != burrTag) {
            ++m.burrChanges;
            const std::string name = tag <= drill::standardBurrs().size() ? drill::standardBurr(tag - 1).name : "burr " + std::to_string(tag);
            m.events.push_back({t, "burr", "changed to " + name});
        }
        if (tag != 0) burrTag = tag;
        // Lift attempts (the replay lifted before this call).
        const bool liftDown = (smp.buttons & 4u) != 0;
        if (liftDown && !liftWasDown) {
            ++m.flapAttempts;
            if (ses.drill().stats().flapLifted && !m.flapLifted) {
                m.flapLifted = true;
                m.timeToFlapS = t;
                m.events.push_back({t, "flap", "the bone flap came away"});
            } else if (!m.flapLifted) {
                m.events.push_back({t, "flap_failed", "tried to lift the flap: still attached"});
            }
        }
        liftWasDown = liftDown;
        while (t + 1e-9 >= windowEnd) {
            closeWindow(windowEnd, p.windowS);
            windowEnd += p.windowS;
        }
        if (progress && (lastProgress < 0 || t - lastProgress >= 1.0)) {
            lastProgress = t;
            progress(std::min(1.0, t / std::max(1e-9, m.durationS)));
        }
        if (onTick) onTick(t, r);
    };
    m.report = ses.replay(rec, tick, &flaps);
    if (inBreach) {
        cur.angleDeg = angleOf(map, cur.at, &cur.radiusMm);
        m.breaches.push_back(cur);
        m.events.push_back({cur.startS, "breach", "dura breach (still past the inner table at the end)"});
    }
    if (prevT + 1e-9 < windowEnd && prevT > windowEnd - p.windowS + 1e-9) closeWindow(prevT, prevT - (windowEnd - p.windowS));
    std::sort(m.events.begin(), m.events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
    if (progress) progress(1.0);

    // Forces.
    if (!contactForces.empty()) {
        double sum = 0;
        for (float f : contactForces) sum += f;
        m.meanForceN = sum / double(contactForces.size());
        m.maxForceN = *std::max_element(contactForces.begin(), contactForces.end());
        m.p95ForceN = drill::percentile(contactForces, 95);
    }
    // The brain.
    m.brainTouched = m.report.brainSimulated && m.report.brainTouches > 0;
    m.brainPeakForceN = m.report.brainPeakForceN;
    m.brainMaxDisplacementMm = m.report.brainMaxDisplacementMm;
    m.brainTouchS = m.report.brainTouchS;

    // The bone after: where it went, and the outline.
    map.afterMm = mapColumns(bone, map, p);
    const std::vector<float> raysAfter = rayColumns(bone, map, p);
    const drill::DrillStats& st = ses.drill().stats();
    m.flapMm3 = st.flapMm3;
    m.removedTotalMm3 = st.removedMm3 + st.flapMm3;
    double inside = 0, outside = 0;
    const double cellArea = map.cellMm * map.cellMm;
    for (int row = 0; row < map.n; ++row)
        for (int col = 0; col < map.n; ++col) {
            const std::size_t i = std::size_t(row * map.n + col);
            const double gone = std::max(0.0f, map.beforeMm[i] - map.afterMm[i]) * cellArea;
            const glm::dvec2 c = map.cellCentre(col, row);
            (glm::length(c) <= map.radiusMm + p.insideToleranceMm ? inside : outside) += gone;
        }
    m.removedInsideMm3 = std::min(inside, m.removedTotalMm3);
    m.removedOutsideMm3 = outside + std::max(0.0, m.removedTotalMm3 - inside - outside);
    const int nr = int(raysBefore.size() / 360);
    map.outlineMm.assign(360, kNaN);
    double devSum = 0, devMax = -1;
    int cut = 0;
    for (int d = 0; d < 360; ++d) {
        auto frac = [&](int k) -> double {
            const float b = raysBefore[std::size_t(d * nr + k)];
            if (b < 1.0f) return -1.0; // no bone here to begin with
            return std::clamp(1.0 - double(raysAfter[std::size_t(d * nr + k)]) / double(b), 0.0, 1.0);
        };
        // From outside inward: the first column cut through is the outer edge of the cut.
        for (int k = nr - 1; k >= 0; --k) {
            const double fk = frac(k);
            if (fk < p.cutFraction) continue;
            double r = double(k) / kOutlineRadialPerMm;
            if (k + 1 < nr) {
                const double fo = std::max(0.0, frac(k + 1));
                r += (fk - p.cutFraction) / std::max(1e-9, fk - fo) / kOutlineRadialPerMm;
            }
            map.outlineMm[std::size_t(d)] = float(r);
            const double dev = std::abs(r - map.radiusMm);
            devSum += dev;
            ++cut;
            if (dev > devMax) {
                devMax = dev;
                m.outlineMaxDevDeg = d;
                const double th = double(d) * M_PI / 180.0;
                m.outlineMaxDevAt = map.centre + (map.u * std::cos(th) + map.v * std::sin(th)) * r;
            }
            break;
        }
    }
    m.outlineCutDeg = cut;
    if (cut > 0) {
        m.outlineMeanDevMm = devSum / cut;
        m.outlineMaxDevMm = devMax;
    }
    return m;
}

// ---- JSON ------------------------------------------------------------------------------------
namespace {

json vec(const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); }
glm::dvec3 vec(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }
json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
std::optional<double> opt(const json& j) {
    if (j.is_null()) return std::nullopt;
    return j.get<double>();
}
json floats(const std::vector<float>& v, double scale = 100.0) {
    json a = json::array();
    for (float x : v) a.push_back(std::isfinite(x) ? json(std::round(double(x) * scale) / scale) : json(nullptr));
    return a;
}
std::vector<float> floats(const json& j) {
    if (!j.is_array()) throw Error("an array of numbers is not an array");
    std::vector<float> v;
    v.reserve(j.size());
    for (const json& x : j) {
        const double d = x.is_null() ? double(kNaN) : x.get<double>();
        v.push_back(std::isfinite(d) && std::abs(d) < 1e30 ? float(d) : kNaN); // no float overflow
    }
    return v;
}
/// A whole number within [lo, hi] (a count, a size): Error otherwise, never an overflowing cast.
int whole(const json& j, const char* what, int lo, int hi) {
    const double d = j.get<double>();
    if (!(d >= lo && d <= hi) || d != std::floor(d))
        throw Error(std::string(what) + " is " + j.dump() + ": not a whole number in " + std::to_string(lo) + ".." + std::to_string(hi));
    return int(d);
}

} // namespace

std::string metricsToJson(const SessionMetrics& m) {
    json j;
    j["format"] = "trephine-session-metrics";
    j["version"] = m.format;
    j["burr"] = m.burr;
    j["case"] = {{"name", m.caseName}, {"fingerprint", m.caseFingerprint}};
    j["burr_set"] = m.burrSet;
    json v = json::object();
    for (const auto& [k, x] : m.values()) v[k] = opt(x);
    j["values"] = v;
    j["flap"] = {{"lifted", m.flapLifted}, {"attempts", m.flapAttempts}, {"mm3", m.flapMm3}};
    j["removed_total_mm3"] = m.removedTotalMm3;
    j["outline"] = {{"max_dev_deg", m.outlineMaxDevDeg}, {"max_dev_at", vec(m.outlineMaxDevAt)}};
    json b = json::array();
    for (const Breach& x : m.breaches)
        b.push_back({{"start_s", x.startS}, {"end_s", x.endS}, {"depth_mm", x.depthMm}, {"at", vec(x.at)}, {"angle_deg", x.angleDeg},
                     {"radius_mm", x.radiusMm}});
    j["breaches"] = b;
    j["brain"] = {{"touched", m.brainTouched}, {"peak_force_n", m.brainPeakForceN}, {"max_displacement_mm", m.brainMaxDisplacementMm},
                  {"touch_s", m.brainTouchS}, {"source", m.brainSource}};
    json e = json::array();
    for (const Event& x : m.events) e.push_back({{"t", x.t}, {"kind", x.kind}, {"text", x.text}});
    j["events"] = e;
    j["series"] = {{"t", floats(m.seriesT, 1000)}, {"force_n", floats(m.seriesForceN, 1000)}, {"removed_mm3", floats(m.seriesRemovedMm3, 10)}};
    const CutMap& c = m.map;
    j["map"] = {{"centre", vec(c.centre)}, {"normal", vec(c.normal)}, {"u", vec(c.u)},          {"v", vec(c.v)},
                {"radius_mm", c.radiusMm}, {"cell_mm", c.cellMm}, {"n", c.n},                  {"before_mm", floats(c.beforeMm)},
                {"after_mm", floats(c.afterMm)}, {"outline_mm", floats(c.outlineMm)}};
    const MetricsParams& p = m.params;
    j["params"] = {{"breach_mm", p.breachMm}, {"force_threshold_n", p.forceThresholdN}, {"idle_speed_mm_s", p.idleSpeedMmS},
                   {"window_s", p.windowS}, {"inside_tolerance_mm", p.insideToleranceMm}, {"cut_fraction", p.cutFraction}};
    j["report"] = json::parse(m.report.toJson());
    return j.dump(1);
}

SessionMetrics metricsFromJson(const std::string& text, const std::string& what) {
    json j;
    try {
        j = json::parse(text);
    } catch (const std::exception& e) {
        throw Error(what + ": not valid JSON (" + e.what() + ")");
    }
    if (!j.is_object() || !j.contains("format") || !j.at("format").is_string() || j.at("format").get<std::string>() != "trephine-session-metrics")
        throw Error(what + ": not a Trephine session metrics file (no \"format\": \"trephine-session-metrics\")");
    const int version = j.contains("version") && j.at("version").is_number() ? whole(j.at("version"), "version", 0, 1 << 30) : 0;
    if (version > kMetricsFormat)
        throw Error(what + ": written by a newer Trephine (metrics version " + std::to_string(version) + "; this one reads up to " +
                    std::to_string(kMetricsFormat) + ")");
    try {
        SessionMetrics m;
        m.format = version;
        m.burr = j.value("burr", std::string());
        m.caseName = j.at("case").value("name", std::string());
        m.caseFingerprint = j.at("case").value("fingerprint", std::string());
        m.burrSet = j.value("burr_set", std::string());
        const json& v = j.at("values");
        m.durationS = v.at("duration_s").get<double>();
        m.timeToFlapS = opt(v.at("time_to_flap_s"));
        m.removedInsideMm3 = v.at("removed_inside_mm3").get<double>();
        m.removedOutsideMm3 = v.at("removed_outside_mm3").get<double>();
        m.outlineMeanDevMm = opt(v.at("outline_mean_dev_mm"));
        m.outlineMaxDevMm = opt(v.at("outline_max_dev_mm"));
        m.outlineCutDeg = v.at("outline_cut_deg").get<double>();
        m.deepestMm = v.at("deepest_mm").get<double>();
        m.brainContactsDrilling = whole(v.at("brain_contacts_drilling"), "brain_contacts_drilling", 0, 1 << 30);
        m.meanForceN = v.at("mean_force_n").get<double>();
        m.p95ForceN = v.at("p95_force_n").get<double>();
        m.maxForceN = v.at("max_force_n").get<double>();
        m.timeAboveForceS = v.at("time_above_force_s").get<double>();
        m.pathLengthMm = v.at("path_length_mm").get<double>();
        m.idleS = v.at("idle_s").get<double>();
        m.burrChanges = whole(v.at("burr_changes"), "burr_changes", 0, 1 << 30);
        m.flapLifted = j.at("flap").at("lifted").get<bool>();
        m.flapAttempts = whole(j.at("flap").at("attempts"), "flap attempts", 0, 1 << 30);
        m.flapMm3 = j.at("flap").at("mm3").get<double>();
        m.removedTotalMm3 = j.at("removed_total_mm3").get<double>();
        m.outlineMaxDevDeg = j.at("outline").at("max_dev_deg").get<double>();
        m.outlineMaxDevAt = vec(j.at("outline").at("max_dev_at"));
        for (const json& b : j.at("breaches")) {
            Breach x;
            x.startS = b.at("start_s").get<double>();
            x.endS = b.at("end_s").get<double>();
            x.depthMm = b.at("depth_mm").get<double>();
            x.at = vec(b.at("at"));
            x.angleDeg = b.at("angle_deg").get<double>();
            x.radiusMm = b.at("radius_mm").get<double>();
            m.breaches.push_back(x);
        }
        const json& br = j.at("brain");
        m.brainTouched = br.at("touched").get<bool>();
        m.brainPeakForceN = br.at("peak_force_n").get<double>();
        m.brainMaxDisplacementMm = br.at("max_displacement_mm").get<double>();
        m.brainTouchS = br.at("touch_s").get<double>();
        m.brainSource = br.value("source", std::string("replay"));
        for (const json& e : j.at("events")) m.events.push_back({e.at("t").get<double>(), e.at("kind").get<std::string>(), e.at("text").get<std::string>()});
        m.seriesT = floats(j.at("series").at("t"));
        m.seriesForceN = floats(j.at("series").at("force_n"));
        m.seriesRemovedMm3 = floats(j.at("series").at("removed_mm3"));
        const json& c = j.at("map");
        m.map.centre = vec(c.at("centre"));
        m.map.normal = vec(c.at("normal"));
        m.map.u = vec(c.at("u"));
        m.map.v = vec(c.at("v"));
        m.map.radiusMm = c.at("radius_mm").get<double>();
        m.map.cellMm = c.at("cell_mm").get<double>();
        m.map.n = whole(c.at("n"), "the map's size", 0, 4096);
        m.map.beforeMm = floats(c.at("before_mm"));
        m.map.afterMm = floats(c.at("after_mm"));
        m.map.outlineMm = floats(c.at("outline_mm"));
        const std::size_t cells = std::size_t(std::max(0, m.map.n)) * std::size_t(std::max(0, m.map.n));
        if (m.map.beforeMm.size() != cells || m.map.afterMm.size() != cells)
            throw Error("its map has " + std::to_string(m.map.beforeMm.size()) + " cells, not " + std::to_string(cells));
        if (m.seriesT.size() != m.seriesForceN.size() || m.seriesT.size() != m.seriesRemovedMm3.size())
            throw Error("its series differ in length");
        const json& p = j.at("params");
        m.params.breachMm = p.at("breach_mm").get<double>();
        m.params.forceThresholdN = p.at("force_threshold_n").get<double>();
        m.params.idleSpeedMmS = p.at("idle_speed_mm_s").get<double>();
        m.params.windowS = p.at("window_s").get<double>();
        m.params.insideToleranceMm = p.at("inside_tolerance_mm").get<double>();
        m.params.cutFraction = p.at("cut_fraction").get<double>();
        const json& r = j.at("report");
        m.report.durationS = r.value("duration_s", m.durationS);
        m.report.boneRemovedMm3 = r.value("bone_removed_mm3", 0.0);
        return m;
    } catch (const Error& e) {
        throw Error(what + ": " + e.what());
    } catch (const std::exception& e) {
        throw Error(what + ": a field is missing or of the wrong kind (" + e.what() + ")");
    }
}

} // namespace trephine::training
