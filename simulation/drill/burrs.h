// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The burr catalogue a trainee chooses from: the drill's cutting heads (round, acorn and
/// cylindrical, 2-8 mm). The drill simulator cuts with a burr's geometry(); the viewer draws the
/// same spec (viewer/core/tool_model.h).
#include <string>
#include <vector>

#include "simulation/drill/drill_sim.h"

namespace trephine::drill {

struct BurrSpec {
    std::string name;
    BurrKind shape = BurrKind::Round;
    double diameterMm = 4.0;
    /// The head as the collision and removal model sees it.
    BurrGeometry geometry() const { return BurrGeometry{shape, 0.5 * diameterMm}; }
};

/// The standard burrs, smallest round first; index 3 (Round 6 mm) is the craniotomy's default.
const std::vector<BurrSpec>& standardBurrs();
/// The catalogue's burr `index`; throws Error naming the index and the catalogue's size.
const BurrSpec& standardBurr(std::size_t index);
constexpr std::size_t kDefaultBurr = 3;
const char* toString(BurrKind s);

} // namespace trephine::drill
