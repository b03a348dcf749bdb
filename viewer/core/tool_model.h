// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The surgical drill as polygons: a burr (round, acorn or cylindrical, of a given diameter) on a
/// shaft in a handpiece. Tool frame (mm): the burr's tip at the origin, the tool's axis along +z
/// (from the tip toward the handpiece).
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

class vtkPolyData;

namespace trephine::viewer {

enum class BurrShape { Round, Acorn, Cylinder };

struct BurrSpec {
    std::string name;
    BurrShape shape = BurrShape::Round;
    double diameterMm = 4.0;
};

/// The burrs a trainee chooses from (2-8 mm round, acorn and cylindrical), smallest first.
std::vector<BurrSpec> standardBurrs();
const char* toString(BurrShape s);

/// The drill's surface (triangles with normals), in the tool frame.
vtkSmartPointer<vtkPolyData> drillPolyData(const BurrSpec& burr, int segments = 32);

} // namespace trephine::viewer
