// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Reslicing a volume on a plane of the patient frame (not the raw array order), with true
/// aspect: every output pixel is a square of `pixelSize` mm.

#include <string>
#include <vector>

#include "simulation/image/image.h"

namespace trephine {

enum class SliceOrientation { Axial, Sagittal, Coronal };
const char* toString(SliceOrientation o);

/// A plane in the patient frame (LPS mm). Screen x runs along `u`, screen y (up) along `v`;
/// both unit length and orthogonal. `centre` is the patient point shown at the image centre.
struct SlicePlane {
    glm::dvec3 centre{0.0};
    glm::dvec3 u{1.0, 0.0, 0.0};
    glm::dvec3 v{0.0, 1.0, 0.0};
    glm::dvec3 normal() const { return glm::normalize(glm::cross(u, v)); }
    /// Patient point of the plane coordinates (a, b) in mm from the centre.
    glm::dvec3 toPatient(double a, double b) const { return centre + a * u + b * v; }
};

/// The radiological-convention plane through `centre` (as 3D Slicer draws them):
/// axial: screen right = patient Left, up = Anterior; sagittal: right = Posterior, up = Superior;
/// coronal: right = patient Left, up = Superior.
SlicePlane standardPlane(SliceOrientation o, const glm::dvec3& centre);

/// Orientation letter (R/L/A/P/S/I) of the patient direction closest to `dirLps`.
char orientationLetter(const glm::dvec3& dirLps);

/// A resliced image: row 0 is the *bottom* row (screen y up), `width` × `height` floats.
struct Slice {
    int width = 0, height = 0;
    double pixelSize = 1.0; ///< mm per pixel, the same on both axes
    SlicePlane plane;
    std::vector<float> values;
    float at(int x, int y) const { return values[std::size_t(y) * width + x]; }
};

/// Samples `image` trilinearly on `plane` over `width`×`height` pixels of `pixelSize` mm,
/// pixel centres symmetric about the plane centre. Points outside the volume get `outside`.
Slice reslice(const Image& image, const SlicePlane& plane, int width, int height, double pixelSize,
              double outside);

/// A pixel size showing the whole extent of `image` across a `width`×`height` view of `plane`.
double fitPixelSize(const Image& image, const SlicePlane& plane, int width, int height);

} // namespace trephine
