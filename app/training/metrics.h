// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// What a craniotomy session did, measured for training: the metrics that separate novices from
/// experts in bone-surgery simulators (economy of motion, forces, bone removed outside the target,
/// time, violations), computed by the session core from the recording — a session's metrics are
/// those of a deterministic replay of its recording, so a replay recomputes them exactly.
///
/// The craniotomy is judged against the setup's flap disc (the plan's craniotomy; without a plan
/// the 15 mm disc at the top of the head): a top-down map of the bone around it (columns along the
/// disc's normal, before and after) gives the cut's outline and where bone went; the ticks give the
/// forces, breaches, contacts, path and idle time. No Qt, VTK or ITK.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "app/session/simulation_session.h"

namespace trephine::training {

/// Version of the metrics (and of a session folder's session.json): a folder written by a newer
/// Trephine is refused by name, not misread.
inline constexpr int kMetricsFormat = 1;

struct MetricsParams {
    /// A dura breach: the burr more than this far into the intracranial cavity (past the inner
    /// table). The dura is about 1 mm thick; the scripted craniotomy goes 0.3 mm through the inner
    /// table and reaches 0.8 mm into the cavity mask on the default case.
    double breachMm = 1.0;
    /// Drilling force above this (N) counts toward "time above the force threshold" (the scripted
    /// craniotomy's p95 is 1.2 N on the default case; the device clamps at 4 N).
    double forceThresholdN = 2.0;
    /// A 0.1 s window in which the tool tip moves slower than this (mm/s) and no bone comes away
    /// is idle.
    double idleSpeedMmS = 2.0;
    double windowS = 0.1;            ///< the series' and the idle test's window
    double insideToleranceMm = 0.5;  ///< removal within radius + this counts as inside the disc
    double mapMarginMm = 10.0;       ///< the map reaches this far past the disc's radius
    double mapCellMm = 0.5;
    double columnAboveMm = 15.0, columnBelowMm = 30.0, columnStepMm = 0.5; ///< along the normal from the disc's centre
    /// A column counts as cut through where at least this fraction of its bone is gone.
    double cutFraction = 0.5;
};

/// A dura breach: one stretch of ticks with the burr past breachMm.
struct Breach {
    double startS = 0, endS = 0, depthMm = 0;
    glm::dvec3 at{0.0};        ///< the burr's tip at the deepest tick (patient LPS mm)
    double angleDeg = 0, radiusMm = 0; ///< where on the map (about the disc's centre; 0° along u)
};

/// Something that happened, for the timeline: "flap", "breach", "brain_contact", "burr", "flap_failed".
struct Event {
    double t = 0;
    std::string kind, text;
};

/// The bone around the disc seen from outside: n × n cells of cellMm, centred on the disc,
/// row-major (row along v, column along u); each the bone's thickness (mm) in its column along
/// the normal, before the session and after it.
struct CutMap {
    glm::dvec3 centre{0.0}, normal{0, 0, 1}, u{1, 0, 0}, v{0, 1, 0};
    double radiusMm = 15.0, cellMm = 0.5;
    int n = 0;
    std::vector<float> beforeMm, afterMm;
    /// The cut's outline: the outer edge of bone cut through, per degree about the centre (0°
    /// along u, toward v); NaN where the bone is not cut through at that angle.
    std::vector<float> outlineMm;
    glm::dvec2 cellCentre(int col, int row) const; ///< in-plane mm (along u, v)
    /// The fraction of the column's bone removed (NaN: no bone there to begin with).
    float removedFraction(int col, int row) const;
};

struct SessionMetrics {
    int format = kMetricsFormat;
    std::string burr;             ///< the burr the session started with
    std::string caseName, caseFingerprint, burrSet; ///< what the recording belongs to
    double durationS = 0;
    bool flapLifted = false;
    std::optional<double> timeToFlapS;
    int flapAttempts = 0;
    double removedTotalMm3 = 0, removedInsideMm3 = 0, removedOutsideMm3 = 0, flapMm3 = 0;
    // The outline against the planned circle (signed: + outside the plan).
    std::optional<double> outlineMeanDevMm, outlineMaxDevMm;
    double outlineMaxDevDeg = 0;
    glm::dvec3 outlineMaxDevAt{0.0};
    double outlineCutDeg = 0;     ///< degrees of the circle cut through
    std::vector<Breach> breaches;
    double deepestMm = 0;         ///< deepest the burr went into the cavity (any depth)
    int brainContactsDrilling = 0;  ///< touches of the brain mask before the flap came away
    double meanForceN = 0, p95ForceN = 0, maxForceN = 0, timeAboveForceS = 0;
    double pathLengthMm = 0, idleS = 0;
    int burrChanges = 0;
    bool brainTouched = false;
    double brainPeakForceN = 0, brainMaxDisplacementMm = 0, brainTouchS = 0;
    /// Where the brain touch's numbers come from: "replay" (the FEM ran in the replay) or "live"
    /// (the session's own FEM: a live session's report is measured without re-running its FEM).
    std::string brainSource = "replay";
    // The timeline: a value per window.
    std::vector<float> seriesT, seriesForceN, seriesRemovedMm3;
    std::vector<Event> events;
    CutMap map;
    MetricsParams params;
    drill::SessionReport report;  ///< the replay's own report

    /// Every metric by key (the keys of score.h), nullopt where it does not apply.
    std::map<std::string, std::optional<double>> values() const;
};

/// A short fingerprint of a CT's grid (dims, spacing, origin, direction): a recording belongs to
/// the case whose CT has it.
std::string caseFingerprint(const ImageGeometry& g);
/// A fingerprint of the burr catalogue (names, shapes, sizes): a recording's burr bits mean these.
std::string burrSetFingerprint();

/// Replays `recording` on `session` (fresh: nothing drilled yet) and measures it. `progress`
/// (optional) sees the fraction replayed now and then; `onTick` (optional) every tick, after the
/// metrics took it (snapshots). Throws Error when the recording is empty or its tool path lies
/// nowhere near the case's CT (a recording from another case).
SessionMetrics computeMetrics(session::SimulationSession& session, const drill::Trajectory& recording,
                              const MetricsParams& params = {}, const std::function<void(double)>& progress = {},
                              const std::function<void(double, const drill::TickResult&)>& onTick = {});

/// JSON (the session folder's metrics.json); fromJson throws Error naming `what` and the problem
/// (a newer format, a missing field).
std::string metricsToJson(const SessionMetrics& m);
SessionMetrics metricsFromJson(const std::string& text, const std::string& what);

} // namespace trephine::training
