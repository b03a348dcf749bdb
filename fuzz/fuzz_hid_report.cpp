// SPDX-License-Identifier: GPL-2.0-or-later
// SpaceMouse HID reports: a stream of reports (each: one length byte, then that many bytes),
// parsed into one state and integrated by rate control, as the device's reader and the haptic
// thread do.
#include <cmath>

#include "fuzz/fuzz_util.h"
#include "simulation/devices/spacemouse.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    trephine::devices::SpaceMouseState s;
    trephine::drill::ToolPose pose;
    std::size_t i = 0;
    while (i < size) {
        const std::size_t n = std::min<std::size_t>(data[i], size - i - 1);
        trephine::devices::parseSpaceMouseReport(data + i + 1, n, s);
        pose = trephine::devices::integrateRate(pose, s, 1e-3);
        if (!std::isfinite(pose.tip.x) || !std::isfinite(pose.axis.z) || std::abs(glm::length(pose.axis) - 1.0) > 1e-6) __builtin_trap();
        i += n + 1;
    }
    return 0;
}
