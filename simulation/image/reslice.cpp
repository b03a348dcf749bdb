// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/image/reslice.h"

#include <algorithm>
#include <cmath>

namespace trephine {

const char* toString(SliceOrientation o) {
    switch (o) {
    case SliceOrientation::Axial: return "axial";
    case SliceOrientation::Sagittal: return "sagittal";
    case SliceOrientation::Coronal: return "coronal";
    }
    return "?";
}

SlicePlane standardPlane(SliceOrientation o, const glm::dvec3& centre) {
    // LPS unit vectors.
    const glm::dvec3 L(1, 0, 0), P(0, 1, 0), S(0, 0, 1);
    SlicePlane p;
    p.centre = centre;
    switch (o) {
    case SliceOrientation::Axial: p.u = L; p.v = -P; break;
    case SliceOrientation::Sagittal: p.u = P; p.v = S; break;
    case SliceOrientation::Coronal: p.u = L; p.v = S; break;
    }
    return p;
}

char orientationLetter(const glm::dvec3& d) {
    const glm::dvec3 a = glm::abs(d);
    if (a.x >= a.y && a.x >= a.z) return d.x >= 0 ? 'L' : 'R';
    if (a.y >= a.z) return d.y >= 0 ? 'P' : 'A';
    return d.z >= 0 ? 'S' : 'I';
}

Slice reslice(const Image& image, const SlicePlane& plane, int width, int height, double pixelSize,
              double outside) {
    if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
        throw Error("reslice: output size " + std::to_string(width) + "x" + std::to_string(height) + " is invalid");
    if (!(pixelSize > 0.0)) throw Error("reslice: pixel size must be positive");
    Slice s;
    s.width = width;
    s.height = height;
    s.pixelSize = pixelSize;
    s.plane = plane;
    s.values.resize(std::size_t(width) * height);
    const ImageGeometry& g = image.geometry();
    // Work in index space: the plane's axes become index-space steps once, then each pixel is an
    // affine combination (no per-pixel matrix inverse).
    const glm::dmat3 toIndex = glm::inverse(g.direction);
    const glm::dvec3 du = (toIndex * (plane.u * pixelSize)) / g.spacing;
    const glm::dvec3 dv = (toIndex * (plane.v * pixelSize)) / g.spacing;
    const glm::dvec3 corner = g.patientToIndex(plane.centre) - du * (0.5 * (width - 1)) - dv * (0.5 * (height - 1));
    for (int y = 0; y < height; ++y) {
        glm::dvec3 ijk = corner + dv * double(y);
        float* row = &s.values[std::size_t(y) * width];
        for (int x = 0; x < width; ++x, ijk += du)
            row[x] = float(image.sampleIndex(ijk, outside));
    }
    return s;
}

double fitPixelSize(const Image& image, const SlicePlane& plane, int width, int height) {
    auto [lo, hi] = image.geometry().patientBounds();
    double extU = 0, extV = 0;
    for (int c = 0; c < 8; ++c) {
        glm::dvec3 p((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z);
        extU = std::max(extU, std::abs(glm::dot(p - plane.centre, plane.u)));
        extV = std::max(extV, std::abs(glm::dot(p - plane.centre, plane.v)));
    }
    const double mm = std::max(2.0 * extU / std::max(width, 1), 2.0 * extV / std::max(height, 1));
    return mm > 0 ? mm * 1.02 : 1.0;
}

} // namespace trephine
