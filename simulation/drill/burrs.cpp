// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/burrs.h"

#include "simulation/common/error.h"

namespace trephine::drill {

const std::vector<BurrSpec>& standardBurrs() {
    static const std::vector<BurrSpec> burrs = {
        {"Round 2 mm", BurrKind::Round, 2.0},      {"Round 3 mm", BurrKind::Round, 3.0},
        {"Round 4 mm", BurrKind::Round, 4.0},      {"Round 6 mm", BurrKind::Round, 6.0},
        {"Round 8 mm", BurrKind::Round, 8.0},      {"Acorn 6 mm", BurrKind::Acorn, 6.0},
        {"Acorn 8 mm", BurrKind::Acorn, 8.0},      {"Cylinder 3 mm", BurrKind::Cylinder, 3.0},
        {"Cylinder 5 mm", BurrKind::Cylinder, 5.0}};
    return burrs;
}

const BurrSpec& standardBurr(std::size_t index) {
    const auto& b = standardBurrs();
    if (index >= b.size())
        throw Error("burr " + std::to_string(index) + ": the catalogue has " + std::to_string(b.size()) + " burrs (0-" +
                    std::to_string(b.size() - 1) + ")");
    return b[index];
}

const char* toString(BurrKind s) {
    switch (s) {
    case BurrKind::Round: return "round";
    case BurrKind::Acorn: return "acorn";
    case BurrKind::Cylinder: return "cylinder";
    }
    return "?";
}

} // namespace trephine::drill
