// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Closed triangle surface → quality tetrahedral mesh with TetGen 1.5 (libtet), sized to a
/// requested element count; and the quality report of any TetMesh.
#include <functional>
#include <string>
#include <vector>

#include "simulation/mesh/tet_mesh.h"

namespace trephine {

/// A closed, consistently oriented triangle surface (patient mm). Several closed components are
/// allowed (an outer surface and the surfaces of internal cavities).
struct SurfaceMesh {
    std::vector<glm::dvec3> points;
    std::vector<glm::ivec3> triangles;
};

struct TetgenOptions {
    int targetTets = 50000;      ///< the element count to aim for (met within ±15 %)
    double radiusEdgeRatio = 1.8; ///< TetGen's q bound
    double minDihedralDeg = 8;   ///< TetGen's q/… dihedral bound
    int maxPasses = 4;            ///< volume-constraint adjustments to meet targetTets
    double maxVolume = 0;         ///< mm³; > 0: this volume bound in one pass (the caller iterates)
};

/// Meshes the surface. `inside(p)` (optional) says whether a patient point is in the domain, so
/// tets TetGen puts in internal cavities are dropped. Throws Error naming the failing step
/// ("TetGen rejected the surface: self-intersections", …).
TetMesh tetrahedralizeSurface(const SurfaceMesh& surface, const TetgenOptions& opt,
                              const std::function<bool(const glm::dvec3&)>& inside = {},
                              const std::function<void(double, const std::string&)>& progress = {});

struct MeshQuality {
    std::size_t tets = 0, vertices = 0, boundaryFaces = 0;
    double minDihedralDeg = 0, maxDihedralDeg = 0, maxRadiusEdge = 0;
    double minVolume = 0, maxVolume = 0, totalVolume = 0; ///< mm³
    std::size_t slivers = 0; ///< tets with a dihedral angle under 5° or over 175°
    int eulerCharacteristic = 0; ///< of the boundary surface (2 per sphere-like component)
    bool boundaryManifold = false; ///< every boundary edge in exactly two boundary faces
    std::string text() const;
};
MeshQuality meshQuality(const TetMesh& m);

/// Drops vertices no tet uses (renumbering), keeping positions, volume coordinates and labels.
void removeUnusedVertices(TetMesh& m);

} // namespace trephine
