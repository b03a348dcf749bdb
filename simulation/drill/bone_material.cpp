// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/bone_material.h"

#include <algorithm>
#include <cmath>

namespace trephine::drill {

double BoneMaterial::hardness(double hu) const {
    if (!(corticalHu > cancellousHu)) return hu >= corticalHu ? 1.0 : 0.0;
    const double t = std::clamp((hu - cancellousHu) / (corticalHu - cancellousHu), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

double BoneMaterial::removalPerNs(double h) const {
    h = std::clamp(h, 0.0, 1.0);
    return cancellousRemovalPerNs * std::pow(corticalRemovalPerNs / cancellousRemovalPerNs, h);
}

double BoneMaterial::stiffnessNPerMm(double h) const {
    h = std::clamp(h, 0.0, 1.0);
    return cancellousStiffnessNPerMm + h * (corticalStiffnessNPerMm - cancellousStiffnessNPerMm);
}

double BoneMaterial::speedEfficiency(double s) const {
    s = std::clamp(s, 0.0, 1.0);
    return (1.0 + speedSaturation) * s / (s + speedSaturation);
}

} // namespace trephine::drill
