// SPDX-License-Identifier: GPL-2.0-or-later
// case.json of a case folder.
#include "fuzz/fuzz_util.h"
#include "planning/case/patient_case.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    trephine::fuzz::expectOnlyErrors([&] { (void)trephine::PatientCase::fromJson(text, "/nonexistent/case", "case.json"); });
    return 0;
}
