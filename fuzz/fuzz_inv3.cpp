// SPDX-License-Identifier: GPL-2.0-or-later
// InVesalius .inv3 projects: the archive layer (libarchive: gzip/tar) and what is inside it
// (main.plist, the matrix description, the raw volume).
#include "fuzz/fuzz_util.h"
#include "planning/case/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    trephine::fuzz::limitMemory();
    const std::string path = trephine::fuzz::writeScratch("project.inv3", data, size);
    trephine::fuzz::expectOnlyErrors([&] { (void)trephine::readInv3(path); });
    return 0;
}
