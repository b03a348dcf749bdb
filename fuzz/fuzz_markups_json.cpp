// SPDX-License-Identifier: GPL-2.0-or-later
// 3D Slicer markups JSON (.mrk.json) import, then export and re-import.
#include "fuzz/fuzz_util.h"
#include "planning/plan/plan.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::plan::Plan p = trephine::plan::fromMarkupsJson(text, "fuzz.mrk.json");
        (void)trephine::plan::fromMarkupsJson(trephine::plan::toMarkupsJson(p), "round trip");
    });
    return 0;
}
