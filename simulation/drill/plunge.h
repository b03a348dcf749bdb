// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A burr hole, scripted: the burr pressed straight along a line into the bone field at a steady
/// hand speed, the drill running, until it breaks through the skull's inner table (or a time
/// limit). Records force and depth per tick: the plunge tests, `trephine bench burr-hole` and its
/// force-over-depth plot.
#include <string>
#include <vector>

#include "simulation/drill/drill_sim.h"

namespace trephine::drill {

struct PlungeOptions {
    glm::dvec3 entry{0.0}, target{0.0}; ///< the line (patient mm); the burr goes from entry toward target
    double speedMmS = 0.5;              ///< the hand's speed along the line
    double limitS = 120.0;              ///< give up after this long
    double dwellS = 0.3;                ///< held at the end (what the burr covers there is cut through)
    double pastInnerMm = 1.0;           ///< "through": the burr's tip this far past the inner table
};

struct PlungeSample {
    float t, handMm, tipMm, forceN; ///< time; hand and burr tip depth along the line from the outer table
    float hardness;                 ///< the bone the burr rests on (0 cancellous .. 1 cortical; 0 free)
};

/// A run of one bone along the line (from the CT's material before drilling) and the force the
/// hand felt while the burr's tip was in it.
struct PlungeLayer {
    bool cortical = true;
    double fromMm = 0, toMm = 0;   ///< below the outer table's surface
    double meanForceN = 0, peakForceN = 0;
    const char* name() const { return cortical ? "cortical" : "cancellous"; }
};

struct PlungeResult {
    double outerMm = 0, innerMm = 0;   ///< the skull along the line (from the entry: first and last bone)
    bool through = false;
    double throughS = 0;               ///< when the tip passed innerMm + pastInnerMm (from touching bone)
    double touchS = 0;                 ///< first contact
    double removedMm3 = 0, maxForceN = 0;
    std::vector<PlungeSample> samples; ///< every 10 ticks
    /// Outer table, diploë, inner table (as the material along the line has them; a skull without
    /// diploë there is one cortical layer).
    std::vector<PlungeLayer> layers;
    double diploeS = -1;               ///< when the tip broke into the diploë (from touching bone; −1: never)
    std::string summary() const;
};

/// Throws Error when the line meets no bone within 40 mm of the entry.
PlungeResult plungeBurr(BoneField& bone, const BurrGeometry& burr, const PlungeOptions& o, const DrillParams& params = {});

/// Force (and the hand's lag) over depth as an SVG, with the tables marked.
std::string plungeSvg(const PlungeResult& r, const std::string& title);

} // namespace trephine::drill
