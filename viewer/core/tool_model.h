// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The surgical drill as polygons: a burr (round, acorn or cylindrical, of a given diameter) on a
/// shaft in a handpiece. Tool frame (mm): the burr's tip at the origin, the tool's axis along +z
/// (from the tip toward the handpiece).
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "simulation/drill/burrs.h"

class vtkPolyData;

namespace trephine::viewer {

// The burr catalogue lives with the drill that cuts with it; the viewer draws the same specs.
using BurrShape = drill::BurrKind;
using drill::BurrSpec;
using drill::standardBurrs;
using drill::toString;

/// The drill's surface (triangles with normals), in the tool frame.
vtkSmartPointer<vtkPolyData> drillPolyData(const BurrSpec& burr, int segments = 32);

} // namespace trephine::viewer
