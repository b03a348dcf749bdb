// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Bone as a burr meets it: the skull's cortical tables and the cancellous diploë between them,
/// told apart by the CT's Hounsfield units, each with its own removal rate and contact
/// stiffness; and a burr's cutting efficiency by its head and the drill's speed. Every parameter
/// of the drilling's material lives here (the proxy's spring, clamp and shell in DrillParams).
///
/// Where the numbers come from:
/// - HU thresholds: Misch's CT bone-density classes (Misch 1990, "Density of bone: effect on
///   treatment plans, surgical approach, healing, and progressive bone loading", Int J Oral
///   Implantol 6(2)), used for CT bone quality: D1 dense cortical above 1250 HU, D2 porous cortical
///   over coarse trabecular 850-1250 HU, D3/D4 fine trabecular below 850 HU. Hardness runs
///   smoothly from 0 (cancellous) at 850 HU to 1 (cortical) at 1250 HU. On the default CT along
///   the README's example plan: outer table 1300-1430 HU (hardness 1), diploë ~700 HU (0), inner
///   table ~1060 HU (0.55, a thin table blurred by the 1.5 mm slices).
/// - Removal: wear of a rotating cutter follows Archard's law, volume ∝ force · sliding distance /
///   hardness, so at a given force and speed the removal rate scales inversely with the bone's
///   indentation hardness. Cortical bone's apparent density is ~1.8-2.0 g/cm³ against ~0.2-0.9 for
///   skull diploë, and its strength and modulus scale with apparent density to the power ~2
///   (Carter & Hayes 1977, J Bone Joint Surg 59-A:954): a ratio of 10 in removal rate per newton is
///   at the low end of that range. The absolute rates are ours, tuned so that the scripted flap
///   (`sim demo-trajectory --flap`, a Round 6 mm burr, five turns of 20 s) lifts on the default CT
///   at a mean force of ~0.5 N, and a 1 mm/s burr-hole feed asks ~0.4-0.9 N in the tables and
///   ~0.05 N in the diploë: below the 1-4 N reported for hand burring, since the desktop device
///   renders at most ~3 N continuously and the feed is slow.
/// - Stiffness: the haptic spring between proxy and device is stiffer on cortical bone
///   (0.8 N/mm, about the largest a desktop device such as a Phantom Omni/Touch renders stably)
///   than on cancellous (0.45 N/mm): the diploë gives.
/// - Efficiency: round (fluted) burrs cut all round; an acorn's pointed end has fewer cutting
///   edges meeting the bone; a cylinder (fissure) burr cuts with its side and poorly with its flat
///   end. The cutting rate rises with surface speed and saturates (thinner chips per flute at high
///   speed): efficiency(speed) = (1 + a)·s / (s + a), a = 0.25, s the drill's speed 0..1. These are
///   modelling choices, stated as such.

namespace trephine::drill {

struct BoneMaterial {
    double cancellousHu = 850.0;            ///< at or below: cancellous (hardness 0)
    double corticalHu = 1250.0;             ///< at or above: cortical (hardness 1)
    double cancellousRemovalPerNs = 10.0;  ///< depth cut (mm) per second per newton, full speed, round burr
    double corticalRemovalPerNs = 1.0;
    double idleCutN = 0.25;                 ///< a spinning burr cuts what it overlaps as if pressed with this force
    double cancellousStiffnessNPerMm = 0.45;
    double corticalStiffnessNPerMm = 0.8;
    double speedSaturation = 0.25;          ///< `a` in the speed efficiency

    /// 0 cancellous .. 1 cortical (smoothstep between the thresholds).
    double hardness(double hu) const;
    /// Removal rate per newton at a hardness (geometric between the two bones: equal steps in
    /// hardness scale the rate by equal factors).
    double removalPerNs(double hardness) const;
    double stiffnessNPerMm(double hardness) const;
    /// The drill's speed (0..1) as a factor of the full-speed rate.
    double speedEfficiency(double speed) const;
};

} // namespace trephine::drill
