// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The bone the trainee drills, as a field of partial occupancy on the CT's grid: each voxel
/// holds the fraction of bone left in it (1 intact bone, 0 none), from the CT's Hounsfield units
/// by a smooth ramp. Trilinear sampling makes it a continuous field whose 0.5 level is the bone
/// surface; drilling lowers occupancies, so surfaces stay smooth. The session's CT copy follows
/// (value mixed toward air by the fraction removed) for the renderer, with the changed box.
/// Frames: patient LPS mm (the CT's geometry maps to voxel indices).
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/drill/bone_material.h"
#include "simulation/image/image.h"

namespace trephine::drill {

/// A box of voxel indices, inclusive; empty when lo > hi on any axis.
struct VoxelBox {
    glm::ivec3 lo{1}, hi{0};
    bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
    void include(const glm::ivec3& p);
    void include(const VoxelBox& b);
};

struct BoneRamp {
    double airHu = 250.0;  ///< at or below: no bone (occupancy 0)
    double boneHu = 550.0; ///< at or above: full bone (occupancy 1); 400 HU (the rendered surface) is 0.5
};

class BoneField {
  public:
    /// From a CT (any pixel type); the ramp maps HU to occupancy smoothly (smoothstep).
    /// Each voxel's hardness (0 cancellous .. 1 cortical) comes from its HU by the material's
    /// thresholds (bone_material.h); a voxel on a bone surface (whose HU the partial volume
    /// lowers) takes the hardest of itself and its six neighbours.
    explicit BoneField(const Image& ct, const BoneRamp& ramp = {}, const BoneMaterial& material = {});
    /// A field given directly (tests, analytic volumes): occupancies in [0, 1]; hardness in [0, 1]
    /// per voxel (empty: all cancellous, 0).
    BoneField(const ImageGeometry& g, std::vector<float> occupancy, std::vector<float> hardness = {});

    const ImageGeometry& geometry() const { return m_geometry; }
    glm::ivec3 dims() const { return m_geometry.dims; }
    /// Occupancy at a patient point (trilinear; 0 outside the grid).
    float sample(const glm::dvec3& p) const;
    /// The trilinear cell sample(p) reads: its lowest corner (index; it may lie outside the grid)
    /// and the weights of its 8 corners, corner c at that + (c & 1, (c >> 1) & 1, (c >> 2) & 1).
    glm::ivec3 cell(const glm::dvec3& p, double (&weights)[8]) const;
    /// Gradient of the occupancy at a patient point (per mm, central differences of the
    /// trilinear field half a voxel apart); points into the bone.
    glm::dvec3 gradient(const glm::dvec3& p) const;
    float at(int i, int j, int k) const { return m_occ[index(i, j, k)]; }
    /// The bone's hardness (0 cancellous .. 1 cortical) at a patient point (trilinear, weighted by
    /// the bone left in each corner so that drilled-out voxels do not dilute it; 0 in no bone).
    float hardness(const glm::dvec3& p) const;
    float hardnessAt(int i, int j, int k) const { return m_hard[index(i, j, k)]; }
    /// Lowers a voxel's occupancy to at most `target` by at most `maxStep`; returns the amount
    /// removed and records the voxel as changed.
    float removeAt(int i, int j, int k, float target, float maxStep);
    double voxelVolume() const; ///< mm³
    /// Bone volume (mm³) = Σ occupancy · voxel volume.
    double boneVolume() const;
    /// The largest occupancy in the voxels overlapping a sphere (conservative, fast test).
    float maxInSphere(const glm::dvec3& centre, double radius) const;

    /// One voxel's new occupancy, for handing drilling results to another thread.
    struct Delta {
        std::uint32_t index;
        float occupancy;
    };
    /// While set, every change is also appended to `log` (the haptic loop drains it each tick).
    void setChangeLog(std::vector<Delta>* log) { m_log = log; }
    /// The CT value of a voxel whose original value is `originalHu` and whose occupancy is now
    /// `occupancy` (see writeInto); reads only the ramp, so any thread may call it.
    double ctValue(double originalHu, float occupancy, double airHu = -1000.0) const;
    /// Applies one handed-over change to a CT copy (as writeInto does) and grows `box` by its
    /// voxel; reads only the ramp and the grid, so the render thread may call it.
    void writeDelta(Image& ctCopy, const Image& original, const Delta& d, VoxelBox& box) const;
    /// The voxels changed since the last call (and clears it).
    VoxelBox takeChanged();
    /// Writes the occupancy into a CT copy (same grid): voxels of `box` get
    /// air + (original − air) · (occupancy / original occupancy), so drilled bone turns to air
    /// smoothly and untouched voxels keep their value.
    void writeInto(Image& ctCopy, const Image& original, const VoxelBox& box, double airHu = -1000.0) const;

    glm::dvec3 toIndex(const glm::dvec3& p) const {
        if (m_axisAligned) return (p - m_geometry.origin) * m_invSpacing;
        return m_toIndex * glm::dvec4(p, 1.0);
    }
    glm::dvec3 toPatient(const glm::dvec3& ijk) const { return m_geometry.indexToPatient(ijk); }

  private:
    std::size_t index(int i, int j, int k) const { return m_geometry.linearIndex(i, j, k); }
    ImageGeometry m_geometry;
    glm::dmat4 m_toIndex{1.0};
    glm::dmat3 m_gradToPatient{1.0}; ///< index-space gradient → patient-space gradient
    bool m_axisAligned = false;       ///< identity direction: the fast index mapping
    glm::dvec3 m_invSpacing{1.0};
    void initMapping();
    std::vector<float> m_occ;
    std::vector<float> m_hard; ///< per voxel, fixed (the material does not change as it is cut)
    VoxelBox m_changed;
    BoneRamp m_ramp;
    std::vector<Delta>* m_log = nullptr;
};

} // namespace trephine::drill
