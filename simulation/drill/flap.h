// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Lifting the bone flap at the end of a craniotomy: once the trainee has cut the outline
/// through both tables, the disc of bone inside it is free and comes away. Whether it is free is
/// decided on the bone field as the renderer shows it (occupancy ≥ 0.5, 6-connected): bone
/// reached from the flap's middle that never touches the border of a search cylinder around the
/// plan (radius + margin, ± depth along the normal) is the flap, and is removed with the partial
/// voxels around it. Otherwise nothing changes and the result says where the flap still holds
/// (the angles of the rim it reaches, on the outline's circle).
#include <string>

#include "simulation/drill/bone_field.h"
#include "simulation/drill/drill_sim.h"

namespace trephine::drill {

struct FlapParams {
    double marginMm = 10.0; ///< the search cylinder reaches this far past the planned radius
    double depthMm = 25.0;  ///< and this far above and below the plan's centre along its normal
    float boneLevel = 0.5f; ///< occupancy that counts as bone (the rendered surface)
};

struct FlapResult {
    bool lifted = false;
    bool attached = false;      ///< bone still connects the flap to the skull
    double attachedDeg = 0;     ///< how much of the rim (degrees) the flap's bone reaches
    glm::dvec3 heldToward{0.0}; ///< unit, patient frame: where on the rim it mostly holds (zero: only below)
    double heldDepthMm = 0;     ///< how far below the entry (along the plan's normal) the holding bone reaches
    double volumeMm3 = 0;       ///< bone removed with the flap
    long long voxels = 0;       ///< voxels cleared
    std::string message;        ///< for the trainee
};

/// Lifts the flap of `plan` from `bone` when it is free (changes are logged and recorded as
/// usual, so the renderer and the change ring see them).
FlapResult liftFlap(BoneField& bone, const Craniotomy& plan, const FlapParams& p = {});

} // namespace trephine::drill
