// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Binary masks on the image grid (uint8, 0/1): morphology with true-millimetre radii (voxels
/// may be anisotropic), connected components, hole filling, the CT's intracranial cavity, and
/// overlap figures.
#include <functional>

#include <glm/glm.hpp>

#include "simulation/image/image.h"

namespace trephine::brain {

/// Voxels whose value lies in [lo, hi] → 1.
Image threshold(const Image& image, double lo, double hi);
/// Dilation / erosion by a ball of `radiusMm` (an ellipsoid of voxels on anisotropic grids),
/// computed with exact Euclidean distance transforms.
Image dilate(const Image& mask, double radiusMm);
Image erode(const Image& mask, double radiusMm);
Image closing(const Image& mask, double radiusMm);
Image opening(const Image& mask, double radiusMm);
/// The largest 6-connected component; `components` receives how many there were.
Image largestComponent(const Image& mask, int* components = nullptr);
/// Fills every background region not 6-connected to the volume border.
Image fillHoles(const Image& mask);
/// Per axial slice, the filled convex hull of the mask's pixels.
Image convexHullAxial(const Image& mask);
Image logicalAnd(const Image& a, const Image& b);
Image logicalNot(const Image& a);
std::size_t count(const Image& mask);
double volumeMm3(const Image& mask);

struct CavityOptions {
    double boneHu = 200;       ///< bone: HU above this
    double closingMm = 4.0;    ///< seals sutures, foramina and thin gaps of the skull
    double softLoHu = -100, softHiHu = 150; ///< brain, CSF and vessels inside the skull
    double openingMm = 2.5;    ///< cuts thin leaks (into orbits, sinuses) before choosing the largest part
    double openRingFraction = 0.7; ///< a slice whose ring holes cover less of its bone hull is treated as open
    double openSliceGrowthMm = 2.0; ///< how far an open slice's cavity may reach beyond the slice above
};
/// The intracranial cavity of a head CT (HU): bone threshold, closing of foramina and sutures,
/// axial hole filling inside the skull, soft-tissue range, opening, the largest interior
/// component, and a final 3D hole filling. Throws Error when nothing plausible is found.
Image segmentIntracranialCavity(const Image& ct, const CavityOptions& opt = {},
                                const std::function<void(double, const std::string&)>& progress = {});

/// Resamples `mask` onto `grid` (nearest neighbour): voxel p of the output takes the mask's value
/// at `toMask(patient point of p)`. `toMask` maps the output's patient frame into the mask's.
Image resampleMask(const Image& mask, const ImageGeometry& grid, const std::function<glm::dvec3(const glm::dvec3&)>& toMask);

struct Overlap {
    double inside = 0; ///< fraction of `a` inside `b`
    double dice = 0;
};
/// Overlap of two masks on the same grid.
Overlap overlap(const Image& a, const Image& b);

} // namespace trephine::brain
