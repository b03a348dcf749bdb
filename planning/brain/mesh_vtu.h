// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Tetrahedral meshes as VTK XML unstructured grids (.vtu): point data "volume_coords" (MRI voxel
/// index) and cell data "label". Written atomically; reading checks cell types, indices, array
/// sizes and orientation, and names the file in every Error. Only VTK's core and XML I/O.
#include <string>

#include "simulation/mesh/tet_mesh.h"

namespace trephine::brain {

void writeVtu(const TetMesh& m, const std::string& path);
TetMesh readVtu(const std::string& path);

} // namespace trephine::brain
