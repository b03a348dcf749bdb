// SPDX-License-Identifier: GPL-2.0-or-later
// The XML property lists inside InVesalius projects (main.plist, mask plists).
#include "fuzz/fuzz_util.h"
#include "planning/case/plist.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view xml(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] { (void)trephine::plist::parse(xml, "fuzz.plist"); });
    return 0;
}
