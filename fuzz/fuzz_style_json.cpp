// SPDX-License-Identifier: GPL-2.0-or-later
// Style library JSON: parse, write back, re-read, and synthesise small sphere maps.
#include "fuzz/fuzz_util.h"
#include "stylefx/core/style.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::stylefx::StyleLibrary lib = trephine::stylefx::fromJson(text, "fuzz styles.json");
        (void)trephine::stylefx::fromJson(trephine::stylefx::toJson(lib), "round trip");
        if (lib.styles.size() <= 8) (void)trephine::stylefx::synthesizeAll(lib, 8);
    });
    return 0;
}
