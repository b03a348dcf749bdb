// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// 3Dconnexion SpaceMouse / SpaceNavigator HID reports (pure parsing, no hidapi here):
/// - the older layout: report 1 = translation (3 × int16 LE), report 2 = rotation (3 × int16),
///   report 3 = buttons (bitmask bytes);
/// - the newer (SpaceMouse Wireless/Compact/Pro from 2013 on): report 1 = translation and
///   rotation together (6 × int16 LE), report 3 = buttons.
/// Axis values are about ±350 at full deflection. Rate control integrates them into a pose.
#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>

#include "simulation/drill/drill_sim.h"

namespace trephine::devices {

struct SpaceMouseState {
    glm::ivec3 translation{0}, rotation{0};
    std::uint32_t buttons = 0;
    int reports = 0; ///< reports parsed
};

/// Parses one input report (first byte: report ID). Returns false (state unchanged) for reports
/// it does not know or that are too short.
bool parseSpaceMouseReport(const std::uint8_t* data, std::size_t size, SpaceMouseState& state);

/// Known vendor/product IDs (3Dconnexion 0x046d Logitech-era and 0x256f).
bool isSpaceMouse(std::uint16_t vendor, std::uint16_t product);

/// Rate control: deflection moves the tool at up to `mmPerS` and turns it at up to `degPerS`
/// (dead zone `deadZone` counts); integrates over `dt` seconds.
drill::ToolPose integrateRate(const drill::ToolPose& pose, const SpaceMouseState& s, double dt, double mmPerS = 40.0,
                              double degPerS = 60.0, int deadZone = 12);

} // namespace trephine::devices
