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
/// plate's thickness — but on a skull lying nearly along the slices no kernel across slices
/// removes the terraces (see ShapeBased). Masks take the nearest original slice (no new labels).
/// A session that refines makes the drill's bone and the rendered skull from the same refined CT
/// (session::refineCaseImages), so the tool touches the bone that is drawn.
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
    ShapeBased, ///< the isosurface itself interpolated between slices (see below); other values Catmull–Rom
};
/// `iso`: the surface ShapeBased keeps smooth (the bone's 400 HU; ignored by the others).
Image refineSlices(const Image& image, int factor, SliceKernel kernel = SliceKernel::BSpline, double iso = 400.0);

/// Shape-based interpolation (Raya & Udupa 1990) of the `iso` surface: why a cubic across slices
/// is not enough. Where the skull lies nearly along the slices, each slice cuts it in a contour
/// several mm from the next one's; between them one slice holds bone and the next air, so any
/// interpolant across slices alone puts the surface at one height over the whole band and then
/// jumps at the contour: terraces 1.5 mm high, whatever the kernel. ShapeBased instead takes in
/// each slice the signed in-plane distance to the iso contour (exact 2D distance transform; at
/// the contour, the subpixel linear estimate (v − iso) / |∇v|), interpolates those distances
/// across slices (Catmull–Rom), and writes between slices a value whose iso surface is that
/// interpolated contour: the surface slides from one slice's contour to the next, no terraces.
/// Within `bandMm` of the surface the value ramps from iso to the Catmull–Rom value (at least
/// `bandHu` away); beyond, the Catmull–Rom value is kept, on the side the distances give.
/// The ramp is of the distance in 3D (the in-plane distance over |∇d|, d's slope across slices
/// from the same cubic), so shallow and steep surfaces get the same profile. Where a bracketing
/// slice has no contour within 40 mm (past the skull's top), the column keeps the Catmull–Rom
/// value (the cap closes as the intensities say).
struct ShapeBasedOptions {
    double bandMm = 1.0;   ///< within this of the surface the value is a ramp of the distance
    double bandHu = 600.0; ///< the ramp's value at ± bandMm from iso
};

} // namespace trephine
