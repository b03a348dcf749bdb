// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/image/slice_filter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

namespace trephine {

int sliceRefinementFactor(const ImageGeometry& g) {
    const double inPlane = std::min(g.spacing.x, g.spacing.y);
    if (!(inPlane > 0) || g.dims.z < 2) return 1;
    if (g.spacing.z <= 1.1 * inPlane) return 1;
    return std::max(1, int(std::ceil(g.spacing.z / inPlane - 1e-9)));
}

namespace {

template <class T> T roundTo(double v) {
    if constexpr (std::is_floating_point_v<T>) {
        return T(v);
    } else {
        const double lo = double(std::numeric_limits<T>::lowest()), hi = double(std::numeric_limits<T>::max());
        return T(std::clamp(std::round(v), lo, hi));
    }
}

} // namespace

Image refineSlices(const Image& image, int factor, SliceKernel kernel) {
    if (factor < 1) throw Error("refineSlices: factor " + std::to_string(factor) + " is not a positive integer");
    if (factor == 1 || image.geometry().dims.z < 2) return image;
    const ImageGeometry& g = image.geometry();
    ImageGeometry out = g;
    const std::uint64_t nz = std::uint64_t(g.dims.z - 1) * std::uint64_t(factor) + 1;
    if (nz > std::uint64_t(kMaxImageDim) || std::uint64_t(g.dims.x) * std::uint64_t(g.dims.y) * nz > kMaxImageVoxels)
        throw Error("refineSlices: " + std::to_string(g.dims.z) + " slices refined " + std::to_string(factor) +
                    " times would exceed the image size limits");
    out.dims.z = int(nz);
    out.spacing.z = g.spacing.z / factor;
    const bool mask = image.modality() == Modality::Mask;
    const std::size_t plane = std::size_t(g.dims.x) * std::size_t(g.dims.y);
    const int last = g.dims.z - 1;
    return std::visit(
        [&](const auto& src) -> Image {
            using T = typename std::decay_t<decltype(src)>::value_type;
            std::vector<T> dst(plane * std::size_t(nz));
            for (int m = 0; m < int(nz); ++m) {
                const int k = std::min(m / factor, last);
                const double t = double(m - k * factor) / factor;
                T* o = dst.data() + std::size_t(m) * plane;
                if ((t == 0.0 && kernel == SliceKernel::CatmullRom) || k == last) {
                    std::copy_n(src.data() + std::size_t(k) * plane, plane, o);
                    continue;
                }
                if (mask) {
                    if (t == 0.0) {
                        std::copy_n(src.data() + std::size_t(k) * plane, plane, o);
                        continue;
                    }
                    std::copy_n(src.data() + std::size_t(t < 0.5 ? k : k + 1) * plane, plane, o);
                    continue;
                }
                // Catmull–Rom weights of slices k−1, k, k+1, k+2 (clamped at the ends).
                const double t2 = t * t, t3 = t2 * t;
                double w[4] = {0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2), 0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2)};
                if (kernel == SliceKernel::BSpline) {
                    const double u = 1.0 - t;
                    w[0] = u * u * u / 6.0, w[1] = (3 * t3 - 6 * t2 + 4) / 6.0, w[2] = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0, w[3] = t3 / 6.0;
                }
                const T* s[4];
                for (int q = 0; q < 4; ++q) s[q] = src.data() + std::size_t(std::clamp(k - 1 + q, 0, last)) * plane;
                for (std::size_t i = 0; i < plane; ++i)
                    o[i] = roundTo<T>(w[0] * double(s[0][i]) + w[1] * double(s[1][i]) + w[2] * double(s[2][i]) + w[3] * double(s[3][i]));
            }
            return Image(out, std::move(dst), image.modality());
        },
        image.buffer());
}

} // namespace trephine
