// SPDX-License-Identifier: GPL-2.0-or-later
// Trajectory CSV (t,x,y,z,qw,qx,qy,qz,buttons): the session recordings and scripted devices.
#include "fuzz/fuzz_util.h"
#include "simulation/drill/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::drill::Trajectory t = trephine::drill::parseTrajectoryCsv(text, "fuzz.csv");
        // What parses must be usable: interpolation anywhere, and a round trip.
        if (!t.samples.empty()) {
            (void)t.at(t.samples.front().t - 1.0);
            (void)t.at(0.5 * (t.samples.front().t + t.samples.back().t));
            const trephine::drill::Trajectory u = trephine::drill::parseTrajectoryCsv(trephine::drill::trajectoryToCsv(t), "round trip");
            if (u.samples.size() != t.samples.size()) __builtin_trap();
        }
    });
    return 0;
}
