// SPDX-License-Identifier: GPL-2.0-or-later
// TetGen mesh files: the input is the .node text, a NUL byte, then the .ele text.
#include <cstring>

#include "fuzz/fuzz_util.h"
#include "simulation/mesh/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    trephine::fuzz::limitMemory();
    const auto* sep = static_cast<const std::uint8_t*>(std::memchr(data, 0, size));
    const std::size_t nodeSize = sep ? std::size_t(sep - data) : size;
    trephine::fuzz::writeScratch("mesh.node", data, nodeSize);
    trephine::fuzz::writeScratch("mesh.ele", sep ? sep + 1 : data + size, sep ? size - nodeSize - 1 : 0);
    trephine::fuzz::expectOnlyErrors([&] {
        const trephine::TetMesh m = trephine::readTetgenMesh((trephine::fuzz::scratch() / "mesh").string());
        if (m.tets.empty() || m.positions.empty()) __builtin_trap(); // accepted meshes are not empty
    });
    return 0;
}
