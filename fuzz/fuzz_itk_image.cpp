// SPDX-License-Identifier: GPL-2.0-or-later
// NRRD, MetaImage and NIfTI through ITK and our checks of what ITK reports (dimensions, pixel
// type, geometry, sizes). The first byte picks the format (file extension); the rest is the file.
#include "fuzz/fuzz_util.h"
#include "planning/case/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    trephine::fuzz::limitMemory();
    static const char* const ext[] = {".nrrd", ".mha", ".nii"};
    const std::string path = trephine::fuzz::writeScratch(std::string("image") + ext[data[0] % 3], data + 1, size - 1);
    trephine::fuzz::expectOnlyErrors([&] { (void)trephine::readImage(path); });
    return 0;
}
