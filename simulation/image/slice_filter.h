// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Reconstruction across thick slices. A CT of 1.5 mm slices and 0.96 mm pixels, interpolated
/// trilinearly, has a surface that is piecewise linear between slices with a kink at every slice:
/// the skull shows concentric rings and streaks at the slice frequency (a reconstruction effect,
/// not a sampling one: no step size removes it). `refineSlices` resamples the slice axis (index
/// k) `factor` times finer with a cubic across slices, so the trilinear surface of the result
/// bends smoothly where the original kinked: the uniform cubic B-spline on the slices (the
/// default: C², approximating — it also damps the aliasing of a sharp bone edge sampled every
/// 1.5 mm) or the Catmull–Rom cubic (C¹, interpolating: every original slice kept exactly).
/// Measured on a scanned sphere (tests/simulation/test_slice_filter.cpp): the B-spline halves the
/// shading normals' error and the surface's kinks where Catmull–Rom gains ~10 %, and keeps a thin
/// plate's thickness. Masks take the nearest original slice (no new labels). The drill's bone and
/// the rendered skull are both made from the refined CT (the session's setup), so the tool
/// touches the bone that is drawn.
#include "simulation/image/image.h"

namespace trephine {

/// How many times finer the slice axis should be sampled so that slices are no farther apart
/// than the finer in-plane spacing: ceil(sk / min(si, sj)), 1 when the slices are already as
/// fine (within 10 %) or when another axis is the coarsest.
int sliceRefinementFactor(const ImageGeometry& g);

/// The image with (dims.z − 1)·factor + 1 slices, spacing.z / factor apart, over the same
/// bounds (output slice k·factor lies where input slice k did). Intensities: the kernel's cubic
/// across slices (ends clamped), rounded and clamped to the pixel type; Modality::Mask: the
/// nearest slice. factor 1 returns a copy. Throws Error for factor < 1 or a result past the image
/// size limits.
enum class SliceKernel {
    CatmullRom, ///< interpolating (original slices kept), C¹
    BSpline,    ///< the uniform cubic B-spline on the slices (approximating: smooths across slices), C²
};
Image refineSlices(const Image& image, int factor, SliceKernel kernel = SliceKernel::BSpline);

} // namespace trephine
