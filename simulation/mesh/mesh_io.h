// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// TetGen's text formats for a TetMesh: `base.node` (positions, with the volume coordinates as
/// three point attributes), `base.ele` (tets, with the material label as a region attribute) and
/// `base.face` (boundary faces). Exact round trip (floats written with 9 significant digits).
/// VTU (VTK XML) lives in planning/brain/mesh_vtu.h, which needs VTK.
#include <string>

#include "simulation/mesh/tet_mesh.h"

namespace trephine {

/// Writes the three files atomically; throws Error naming the file.
void writeTetgenMesh(const TetMesh& m, const std::string& basePath);
/// Reads `base.node` + `base.ele` (and ignores `.face`, recomputing the topology). Throws Error
/// naming the file and line for malformed input, out-of-range indices or non-positive volumes.
TetMesh readTetgenMesh(const std::string& basePath);

} // namespace trephine
