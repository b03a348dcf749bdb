// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The craniotomy session's report and its deterministic headless replay.
#include <functional>
#include <string>

#include "simulation/drill/drill_sim.h"
#include "simulation/drill/trajectory.h"

namespace trephine::drill {

struct SessionReport {
    double durationS = 0;
    double boneRemovedMm3 = 0;
    double removedOutsidePlanMm3 = 0, outsidePlanAreaMm2 = 0;
    bool hasPlan = false;
    double deepestCavityPenetrationMm = 0; ///< past the inner table (dura breach when > 0)
    int brainContacts = 0;
    double brainContactS = 0;
    double meanForceN = 0, p95ForceN = 0, maxForceN = 0;
    long long ticks = 0, contactTicks = 0, faults = 0;
    bool flapLifted = false;
    double flapMm3 = 0; ///< bone that came away with the flap
    // Touching the brain (once the flap is off and the brain's FEM runs).
    bool brainSimulated = false;
    double brainTouchS = 0, brainPeakForceN = 0, brainMaxDisplacementMm = 0;
    int brainTouches = 0, femDynamicElements = 0, femBrainElements = 0;
    long long femSteps = 0;
    std::string burr, warnings;
    /// How the brain's FEM was set up when the session measured it (region, speed, accuracy); empty otherwise.
    std::string femChoice;
    // Timing of a live session (zero for replays).
    double rateHz = 0, periodP50Us = 0, periodP99Us = 0, periodMaxUs = 0, costP50Us = 0, costP99Us = 0;
    std::string toJson() const;
    std::string text() const; ///< a few lines for people
};

/// The p-th percentile (0..100, nearest rank) of a sample; 0 when empty.
double percentile(std::vector<float> v, double p);

SessionReport makeReport(const DrillSimulator& sim, double durationS, double dt, bool hasPlan, const std::string& burr);

/// Replays `t` at `rateHz` ticks (the same trajectory always gives the same result); `onTick`
/// (optional) sees every tick. The device pose is the trajectory's, interpolated.
/// Presses of the LiftFlapButton (4) lift the flap; their results go to `flaps` when given, and
/// `onFlap` (optional) sees each at once (a caller attaches the brain's FEM when one lifted).
SessionReport replaySession(DrillSimulator& sim, const Trajectory& t, double rateHz, bool hasPlan, const std::string& burr,
                            const std::function<void(double time, const TickResult&)>& onTick = {},
                            std::vector<FlapResult>* flaps = nullptr,
                            const std::function<void(const FlapResult&)>& onFlap = {});

} // namespace trephine::drill
