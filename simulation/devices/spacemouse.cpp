// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/devices/spacemouse.h"

#include <algorithm>
#include <cmath>

namespace trephine::devices {

namespace {
int le16(const std::uint8_t* p) { return int(std::int16_t(std::uint16_t(p[0]) | std::uint16_t(p[1]) << 8)); }
} // namespace

bool parseSpaceMouseReport(const std::uint8_t* data, std::size_t size, SpaceMouseState& state) {
    if (!data || size < 1) return false;
    switch (data[0]) {
    case 1:
        if (size >= 13) { // newer layout: translation and rotation in one report
            state.translation = {le16(data + 1), le16(data + 3), le16(data + 5)};
            state.rotation = {le16(data + 7), le16(data + 9), le16(data + 11)};
        } else if (size >= 7) {
            state.translation = {le16(data + 1), le16(data + 3), le16(data + 5)};
        } else {
            return false;
        }
        break;
    case 2:
        if (size < 7) return false;
        state.rotation = {le16(data + 1), le16(data + 3), le16(data + 5)};
        break;
    case 3: {
        if (size < 2) return false;
        std::uint32_t b = 0;
        for (std::size_t i = 1; i < std::min<std::size_t>(size, 5); ++i) b |= std::uint32_t(data[i]) << (8 * (i - 1));
        state.buttons = b;
        break;
    }
    default: return false;
    }
    ++state.reports;
    return true;
}

bool isSpaceMouse(std::uint16_t vendor, std::uint16_t product) {
    if (vendor == 0x256f) return true; // 3Dconnexion
    if (vendor != 0x046d) return false; // Logitech-era 3Dconnexion devices
    switch (product) {
    case 0xc603: case 0xc605: case 0xc606: case 0xc621: case 0xc623: case 0xc625: case 0xc626: case 0xc627:
    case 0xc628: case 0xc629: case 0xc62b: return true;
    default: return false;
    }
}

drill::ToolPose integrateRate(const drill::ToolPose& pose, const SpaceMouseState& s, double dt, double mmPerS,
                              double degPerS, int deadZone) {
    auto axis = [&](int v) {
        if (std::abs(v) <= deadZone) return 0.0;
        return std::clamp((v - (v > 0 ? deadZone : -deadZone)) / (350.0 - deadZone), -1.0, 1.0);
    };
    // Device axes: x right, y forward (away from the user), z down (pushing the cap): mapped to
    // the patient frame the view looks from; here the device frame is the patient frame.
    drill::ToolPose p = pose;
    p.tip += glm::dvec3(axis(s.translation.x), axis(s.translation.y), -axis(s.translation.z)) * (mmPerS * dt);
    const glm::dvec3 w = glm::dvec3(axis(s.rotation.x), axis(s.rotation.y), -axis(s.rotation.z)) * (degPerS * dt * M_PI / 180.0);
    const double a = glm::length(w);
    if (a > 0) {
        const glm::dvec3 k = w / a;
        const glm::dvec3 v = p.axis;
        p.axis = glm::normalize(v * std::cos(a) + glm::cross(k, v) * std::sin(a) + k * glm::dot(k, v) * (1 - std::cos(a)));
    }
    return p;
}

} // namespace trephine::devices
