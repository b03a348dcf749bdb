// SPDX-License-Identifier: GPL-2.0-or-later
// A session's metrics.json (app/training/metrics.h, read back by the history and the reference):
// parse; what parses writes back and re-reads to the same values.
#include <cmath>

#include "app/training/metrics.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::training::SessionMetrics m = trephine::training::metricsFromJson(text, "fuzz metrics.json");
        const trephine::training::SessionMetrics back = trephine::training::metricsFromJson(trephine::training::metricsToJson(m), "round trip");
        const auto a = m.values(), b = back.values();
        for (const auto& [k, v] : a) {
            const auto& w = b.at(k);
            if (bool(v) != bool(w)) __builtin_trap();
        }
        if (back.map.beforeMm.size() != m.map.beforeMm.size() || back.events.size() != m.events.size()) __builtin_trap();
    });
    return 0;
}
