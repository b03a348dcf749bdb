// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Scores of a session against the case's reference performance (any recorded session marked as
/// the reference; the default case ships the scripted flap craniotomy, labelled as scripted).
///
/// Each scored metric x with the reference's value r gets 0–100:
///  - lower is better (time, bone outside the plan, deviation, breaches, forces, path, idle):
///      score = 100 · clamp(1 − max(0, x − r) / max(|r|, floor), 0, 1)
///    i.e. 100 at the reference or better, 0 at twice the reference, or at the reference plus the
///    metric's floor where the reference is smaller than the floor (a reference of 0 breaches:
///    one breach scores 0, with the floor of 1);
///  - higher is better (bone removed inside the disc, the circle cut through):
///      score = 100 · clamp(x / r, 0, 1)   (not scored when r ≤ 0).
/// A metric the trainee's session lacks where the reference has it (no flap: no time to flap)
/// scores 0; one whose reference is missing is shown and not scored. The overall score is the
/// weighted mean of the scored metrics (safety metrics weigh 2). Burr changes are shown, not scored
/// (a change can be right or wrong).
#include <optional>
#include <string>
#include <vector>

#include "app/training/metrics.h"

namespace trephine::training {

enum class Better { Lower, Higher, Unscored };

struct MetricDef {
    std::string key, label, unit;
    Better better = Better::Lower;
    double floor = 1.0;  ///< the smallest margin a worse value is judged over (Lower)
    double weight = 1.0;
    int decimals = 1;
};
/// The metrics shown in a report, in order.
const std::vector<MetricDef>& metricDefs();
const MetricDef* metricDef(const std::string& key);

struct MetricScore {
    MetricDef def;
    std::optional<double> value, reference, score;
};

struct ScoreCard {
    std::vector<MetricScore> rows;
    std::optional<double> overall;
    std::string referenceLabel; ///< "" when the case has no reference
};

/// The formula above, for one metric.
std::optional<double> scoreMetric(const MetricDef& d, const std::optional<double>& value, const std::optional<double>& reference);
/// Every metric of `m` against `reference` (nullptr: none; everything shown, nothing scored).
ScoreCard scoreSession(const SessionMetrics& m, const SessionMetrics* reference, const std::string& referenceLabel);

} // namespace trephine::training
