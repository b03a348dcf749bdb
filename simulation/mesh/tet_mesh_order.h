// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// reorderForLocality (tet_mesh.h) with its valence window as a parameter, for the study of
/// orders in `bench_fem --scene` (the product uses 512).
#include <vector>

#include "simulation/mesh/tet_mesh.h"

namespace trephine {

/// As reorderForLocality; `valenceWindow` ≤ 1 keeps the vertices in Z-order alone.
TetMesh reorderForLocalityWindow(const TetMesh& m, std::vector<int>* oldOfNew, int valenceWindow);

} // namespace trephine
