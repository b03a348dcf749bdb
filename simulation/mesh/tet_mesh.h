// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The tetrahedral mesh shared by the FEM and the tetrahedral ray caster, laid out as flat arrays
/// (the reference keeps vertices, tetrahedra and neighbours in three textures).
///
/// Frames and conventions, stated once:
///  - `positions`: patient frame, LPS millimetres.
///  - `volumeCoords`: continuous voxel-index space of the MRI volume (voxel centres at integers),
///    i.e. the index space of trephine::ImageGeometry; the ray caster samples the MRI there.
///  - Every tetrahedron (v0, v1, v2, v3) has **positive orientation**:
///    det[v1−v0, v2−v0, v3−v0] > 0.
///  - Face f of a tetrahedron is the face *opposite* vertex f, with its vertices ordered so that
///    the right-hand normal points out of the tetrahedron:
///        face 0 = (v1, v2, v3), face 1 = (v0, v3, v2), face 2 = (v0, v1, v3), face 3 = (v0, v2, v1).
///  - `neighbours[t][f]`: the tetrahedron across face f of t, or −1 on the boundary.
///  - `boundaryFaces`: (tet, face) pairs of every face with neighbour −1.
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/common/error.h"

namespace trephine {

/// Local vertex indices of face f (outward orientation for a positively oriented tet).
inline constexpr int kTetFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

struct BoundaryFace {
    std::int32_t tet;
    std::int32_t face;
};

struct TetMesh {
    std::vector<glm::vec3> positions;    ///< LPS mm
    std::vector<glm::vec3> volumeCoords; ///< MRI voxel-index space (may be empty until mapped)
    std::vector<glm::ivec4> tets;
    std::vector<glm::ivec4> neighbours;  ///< filled by buildTopology()
    std::vector<BoundaryFace> boundaryFaces;
    std::vector<std::uint8_t> labels;    ///< per-tet material label (0 = default tissue)

    std::size_t vertexCount() const { return positions.size(); }
    std::size_t tetCount() const { return tets.size(); }

    /// Signed volume (mm³) of tet t: det[v1−v0, v2−v0, v3−v0] / 6.
    double tetVolume(std::size_t t) const;
    double totalVolume() const;
    /// Computes neighbours and boundary faces from the tets. Throws Error for non-manifold input
    /// (a face shared by more than two tets) or out-of-range indices.
    void buildTopology();
    /// Throws Error naming `what` for out-of-range indices, repeated vertices, or tets whose
    /// volume is not > `minVolume` (zero, negative or inverted).
    void validate(const std::string& what, double minVolume = 0.0) const;
    /// Swaps two vertices of every negatively oriented tet; returns how many were flipped.
    std::size_t orientPositively();
};

/// A box of nx×ny×nz cubes, each split into 6 tets along its main diagonal (Kuhn subdivision,
/// conforming across cubes), from `origin` (mm) with cube edge `h` (mm). Positively oriented,
/// topology built.
TetMesh makeBoxMesh(int nx, int ny, int nz, const glm::vec3& size, const glm::vec3& origin = glm::vec3(0.0f));

/// The mesh renumbered for the GPU's FEM: vertices in Z-order (Morton code of their position in
/// the mesh's bounding box, 2^10 cells a side), then within each window of 512 of them by
/// valence, highest first; tets in the Z-order of their centroids, each tet's corners kept in
/// their order (orientation unchanged). A GPU's FEM gathers a tet's four nodes and a node's
/// incident tets, which a mesher's output order scatters through memory, and its sliced-ELL
/// layout pads every 32 consecutive nodes to the largest valence among them (2.0-2.4 slots per
/// element corner on the TetGen brains, 1.1 renumbered). The order depends only on the mesh
/// (ties by position and corners), so renumbering twice gives the same mesh. Volume
/// coordinates and labels follow; topology is rebuilt when `m` had it.
/// `oldOfNew` (optional) receives, per new vertex, its old index. `valenceWindow` ≤ 1 keeps the
/// vertices in Z-order alone (the study of orders in `bench_fem --scene`).
TetMesh reorderForLocality(const TetMesh& m, std::vector<int>* oldOfNew = nullptr, int valenceWindow = 512);
/// The mean, over the tets, of the largest difference between two of its vertex indices (a
/// locality measure: small when a tet's nodes sit together in memory).
double meanTetIndexSpan(const TetMesh& m);

/// Vertex valence (number of incident tets) per vertex.
std::vector<int> vertexValence(const TetMesh& m);

} // namespace trephine
