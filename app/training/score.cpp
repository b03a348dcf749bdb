// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/training/score.h"

#include <algorithm>
#include <cmath>

namespace trephine::training {

const std::vector<MetricDef>& metricDefs() {
    static const std::vector<MetricDef> defs = {
        {"time_to_flap_s", "Time to flap", "s", Better::Lower, 30.0, 1.0, 1},
        {"removed_inside_mm3", "Bone removed inside the disc", "mm³", Better::Higher, 1.0, 1.0, 0},
        {"removed_outside_mm3", "Bone removed outside the disc", "mm³", Better::Lower, 50.0, 2.0, 0},
        {"outline_mean_dev_mm", "Outline deviation, mean", "mm", Better::Lower, 1.0, 1.0, 2},
        {"outline_max_dev_mm", "Outline deviation, max", "mm", Better::Lower, 2.0, 1.0, 2},
        {"outline_cut_deg", "Circle cut through", "°", Better::Higher, 1.0, 1.0, 0},
        {"breaches", "Dura breaches", "", Better::Lower, 1.0, 2.0, 0},
        {"deepest_mm", "Deepest into the cavity", "mm", Better::Lower, 1.0, 2.0, 2},
        {"brain_contacts_drilling", "Brain contacts while drilling", "", Better::Lower, 1.0, 2.0, 0},
        {"mean_force_n", "Drilling force, mean", "N", Better::Lower, 0.5, 1.0, 2},
        {"p95_force_n", "Drilling force, 95th percentile", "N", Better::Lower, 0.5, 1.0, 2},
        {"time_above_force_s", "Time above the force threshold", "s", Better::Lower, 2.0, 1.0, 1},
        {"path_length_mm", "Tool path length", "mm", Better::Lower, 200.0, 1.0, 0},
        {"idle_s", "Idle time", "s", Better::Lower, 10.0, 1.0, 1},
        {"burr_changes", "Burr changes", "", Better::Unscored, 1.0, 0.0, 0},
        {"brain_peak_force_n", "Brain touch, peak force", "N", Better::Lower, 0.2, 1.0, 3},
        {"brain_max_displacement_mm", "Brain touch, largest displacement", "mm", Better::Lower, 2.0, 1.0, 1},
        {"duration_s", "Session length", "s", Better::Unscored, 1.0, 0.0, 1},
    };
    return defs;
}

const MetricDef* metricDef(const std::string& key) {
    for (const MetricDef& d : metricDefs())
        if (d.key == key) return &d;
    return nullptr;
}

std::optional<double> scoreMetric(const MetricDef& d, const std::optional<double>& value, const std::optional<double>& reference) {
    if (d.better == Better::Unscored || !reference || !std::isfinite(*reference)) return std::nullopt;
    if (!value || !std::isfinite(*value)) return 0.0;
    const double x = *value, r = *reference;
    if (d.better == Better::Higher) {
        if (r <= 0) return std::nullopt;
        return 100.0 * std::clamp(x / r, 0.0, 1.0);
    }
    return 100.0 * std::clamp(1.0 - std::max(0.0, x - r) / std::max(std::abs(r), d.floor), 0.0, 1.0);
}

ScoreCard scoreSession(const SessionMetrics& m, const SessionMetrics* ref, const std::string& label) {
    ScoreCard c;
    c.referenceLabel = ref ? label : std::string();
    const auto mine = m.values();
    const auto theirs = ref ? ref->values() : std::map<std::string, std::optional<double>>{};
    double sum = 0, weights = 0;
    for (const MetricDef& d : metricDefs()) {
        MetricScore s;
        s.def = d;
        if (auto it = mine.find(d.key); it != mine.end()) s.value = it->second;
        if (auto it = theirs.find(d.key); it != theirs.end()) s.reference = it->second;
        s.score = scoreMetric(d, s.value, s.reference);
        if (s.score) {
            sum += *s.score * d.weight;
            weights += d.weight;
        }
        c.rows.push_back(std::move(s));
    }
    if (weights > 0) c.overall = sum / weights;
    return c;
}

} // namespace trephine::training
