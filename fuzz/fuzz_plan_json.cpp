// SPDX-License-Identifier: GPL-2.0-or-later
// Plan files (Trephine's JSON): parse, validate against a head-sized box, write back, re-read.
#include "fuzz/fuzz_util.h"
#include "planning/plan/plan.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::plan::Plan p = trephine::plan::fromJson(text, "fuzz plan.json");
        (void)trephine::plan::describe(p);
        const trephine::plan::Plan q = trephine::plan::fromJson(trephine::plan::toJson(p), "round trip");
        if (q.trajectories.size() != p.trajectories.size()) __builtin_trap();
        trephine::plan::Bounds b;
        b.lo = glm::dvec3(-150.0);
        b.hi = glm::dvec3(150.0);
        trephine::plan::validate(p, b, "fuzz plan.json");
    });
    return 0;
}
