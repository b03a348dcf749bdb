// SPDX-License-Identifier: GPL-2.0-or-later
// .vtu tetrahedral meshes (VTK's XML reader, then our checks).
#include "fuzz/fuzz_util.h"
#include "planning/brain/mesh_vtu.h"

#include <vtkObject.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const bool quiet = [] {
        vtkObject::GlobalWarningDisplayOff(); // VTK's reader reports malformed XML on stderr
        return true;
    }();
    (void)quiet;
    trephine::fuzz::limitMemory();
    const std::string path = trephine::fuzz::writeScratch("mesh.vtu", data, size);
    trephine::fuzz::expectOnlyErrors([&] { (void)trephine::brain::readVtu(path); });
    return 0;
}
