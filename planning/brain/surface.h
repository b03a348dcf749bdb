// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Mask → closed triangle surface in the patient frame (VTK: Gaussian smoothing, flying edges,
/// windowed-sinc smoothing, quadric decimation to a target); VTU mesh files in mesh_vtu.h.
#include <string>

#include "simulation/image/image.h"
#include "planning/brain/mesh_vtu.h"
#include "simulation/mesh/tetgen_mesher.h"

namespace trephine::brain {

/// The isosurface of a 0/1 mask at 0.5, smoothed and sampled at `resolutionMm` (0: the mask's
/// own grid), so triangle edges are about that long; in the mask's patient frame (LPS mm).
/// Throws Error for an empty mask.
SurfaceMesh maskSurface(const Image& mask, double resolutionMm);


} // namespace trephine::brain
