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

constexpr float kNoContour = 1e6f;             // a distance marking "no contour in this slice"
constexpr double kMaxContourDistanceMm = 40.0; // farther from any contour: none

// 1D squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012) of f (0 at seeds,
// a large value elsewhere), samples `step` mm apart; writes into d.
void edt1d(const double* f, int n, double step, double* d, std::vector<int>& v, std::vector<double>& z) {
    v.assign(std::size_t(n), 0);
    z.assign(std::size_t(n) + 1, 0.0);
    int k = 0;
    v[0] = 0;
    z[0] = -1e300, z[1] = 1e300;
    const auto pos = [step](int q) { return q * step; };
    for (int q = 1; q < n; ++q) {
        double sOut;
        for (;;) {
            const int p = v[std::size_t(k)];
            sOut = ((f[q] + pos(q) * pos(q)) - (f[p] + pos(p) * pos(p))) / (2.0 * (pos(q) - pos(p)));
            if (sOut <= z[std::size_t(k)] && k > 0) {
                --k;
                continue;
            }
            break;
        }
        if (sOut <= z[std::size_t(k)]) { // k == 0
            v[0] = q;
            z[0] = -1e300, z[1] = 1e300;
            continue;
        }
        ++k;
        v[std::size_t(k)] = q;
        z[std::size_t(k)] = sOut;
        z[std::size_t(k) + 1] = 1e300;
    }
    k = 0;
    for (int q = 0; q < n; ++q) {
        while (z[std::size_t(k) + 1] < pos(q)) ++k;
        const int p = v[std::size_t(k)];
        d[q] = (pos(q) - pos(p)) * (pos(q) - pos(p)) + f[p];
    }
}

// Squared distance (mm²) from every pixel of a slice to the nearest pixel where `seed` holds.
void edt2d(const std::vector<char>& seed, int nx, int ny, double sx, double sy, std::vector<double>& out) {
    const double big = 1e20;
    std::vector<double> f(std::size_t(std::max(nx, ny))), d(f.size());
    std::vector<int> v;
    std::vector<double> z;
    out.assign(std::size_t(nx) * std::size_t(ny), big);
    for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) f[std::size_t(i)] = seed[std::size_t(j) * nx + i] ? 0.0 : big;
        edt1d(f.data(), nx, sx, d.data(), v, z);
        for (int i = 0; i < nx; ++i) out[std::size_t(j) * nx + i] = d[std::size_t(i)];
    }
    for (int i = 0; i < nx; ++i) {
        for (int j = 0; j < ny; ++j) f[std::size_t(j)] = out[std::size_t(j) * nx + i];
        edt1d(f.data(), ny, sy, d.data(), v, z);
        for (int j = 0; j < ny; ++j) out[std::size_t(j) * nx + i] = d[std::size_t(j)];
    }
}

// The signed in-plane distance (mm, positive where v ≥ iso) to the iso contour of each slice.
template <class T>
std::vector<float> signedDistances(const T* src, const ImageGeometry& g, double iso) {
    const int nx = g.dims.x, ny = g.dims.y;
    const std::size_t plane = std::size_t(nx) * std::size_t(ny);
    std::vector<float> out(plane * std::size_t(g.dims.z));
    std::vector<char> inside(plane), outside(plane);
    std::vector<double> dIn, dOut;
    const double sx = g.spacing.x, sy = g.spacing.y, half = 0.5 * std::min(sx, sy), dMax = kMaxContourDistanceMm;
    for (int k = 0; k < g.dims.z; ++k) {
        const T* s = src + std::size_t(k) * plane;
        for (std::size_t i = 0; i < plane; ++i) inside[i] = double(s[i]) >= iso, outside[i] = !inside[i];
        edt2d(outside, nx, ny, sx, sy, dIn);  // inside pixels: to the nearest outside one
        edt2d(inside, nx, ny, sx, sy, dOut);  // outside pixels: to the nearest inside one
        float* o = out.data() + std::size_t(k) * plane;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const std::size_t n = std::size_t(j) * nx + i;
                double d = inside[n] ? std::sqrt(dIn[n]) - half : -(std::sqrt(dOut[n]) - half);
                // At the contour: the subpixel linear estimate from the in-plane gradient.
                if (std::abs(d) < 1.5 * std::min(sx, sy)) {
                    const auto at = [&](int a, int b) { return double(s[std::size_t(std::clamp(b, 0, ny - 1)) * nx + std::size_t(std::clamp(a, 0, nx - 1))]); };
                    const double gx = (at(i + 1, j) - at(i - 1, j)) / (2 * sx), gy = (at(i, j + 1) - at(i, j - 1)) / (2 * sy);
                    const double gn = std::sqrt(gx * gx + gy * gy);
                    if (gn > 1e-6) {
                        const double lin = (double(s[n]) - iso) / gn;
                        if (std::abs(lin) < 1.5 * std::min(sx, sy)) d = lin;
                    }
                }
                // A slice without contour (past the top of the skull) has no finite distance:
                // marked, and the columns it bounds keep the intensities' interpolation.
                o[n] = std::abs(d) < dMax ? float(d) : (d > 0 ? kNoContour : -kNoContour);
            }
        // The distance transform's ripples (distances to pixel centres, ± a quarter pixel) would
        // ripple the surface between slices: a binomial blur (σ ≈ 1 pixel) in the slice, away
        // from the contour only (there the subpixel estimate is kept: blurring a thin plate's
        // tent of distances would erase the plate).
        std::vector<float> tmp(plane);
        const float nearContour = float(2.0 * std::min(sx, sy));
        static constexpr float b5[5] = {1.f / 16, 4.f / 16, 6.f / 16, 4.f / 16, 1.f / 16};
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                float acc = 0;
                bool valid = true;
                for (int q = -2; q <= 2; ++q) {
                    const float x = o[std::size_t(j) * nx + std::size_t(std::clamp(i + q, 0, nx - 1))];
                    valid = valid && std::abs(x) < kNoContour;
                    acc += b5[q + 2] * x;
                }
                const float here = o[std::size_t(j) * nx + i];
                tmp[std::size_t(j) * nx + i] = valid && std::abs(here) > nearContour ? acc : here;
            }
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                float acc = 0;
                bool valid = true;
                for (int q = -2; q <= 2; ++q) {
                    const float x = tmp[std::size_t(std::clamp(j + q, 0, ny - 1)) * nx + i];
                    valid = valid && std::abs(x) < kNoContour;
                    acc += b5[q + 2] * x;
                }
                const float here = tmp[std::size_t(j) * nx + i];
                o[std::size_t(j) * nx + i] = valid && std::abs(here) > nearContour ? acc : here;
            }
    }
    return out;
}

} // namespace

Image refineSlices(const Image& image, int factor, SliceKernel kernel, double iso) {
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
    const ShapeBasedOptions sb;
    return std::visit(
        [&](const auto& src) -> Image {
            using T = typename std::decay_t<decltype(src)>::value_type;
            std::vector<T> dst(plane * std::size_t(nz));
            std::vector<float> sd;
            if (kernel == SliceKernel::ShapeBased && !mask) sd = signedDistances(src.data(), g, iso);
            for (int m = 0; m < int(nz); ++m) {
                const int k = std::min(m / factor, last);
                const double t = double(m - k * factor) / factor;
                T* o = dst.data() + std::size_t(m) * plane;
                if ((t == 0.0 && kernel == SliceKernel::CatmullRom) || (k == last && kernel != SliceKernel::ShapeBased)) {
                    std::copy_n(src.data() + std::size_t(k) * plane, plane, o);
                    continue;
                }
                if (mask) { // the nearest slice (t = 0: slice k itself)
                    std::copy_n(src.data() + std::size_t(t < 0.5 ? k : k + 1) * plane, plane, o);
                    continue;
                }
                // Catmull–Rom weights of slices k−1, k, k+1, k+2 (clamped at the ends).
                const double t2 = t * t, t3 = t2 * t;
                double w[4] = {0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2), 0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2)};
                if (!sd.empty()) {
                    // Shape-based: the contour's distance interpolated across slices (Catmull–Rom),
                    // the value a ramp of it near the surface, the cubic's beyond on that side.
                    const float* dk[4];
                    for (int q = 0; q < 4; ++q) dk[q] = sd.data() + std::size_t(std::clamp(k - 1 + q, 0, last)) * plane;
                    const T* sk[4];
                    for (int q = 0; q < 4; ++q) sk[q] = src.data() + std::size_t(std::clamp(k - 1 + q, 0, last)) * plane;
                    // The distance's slope across slices (the Catmull–Rom derivative, per mm): the
                    // in-plane distance d over |∇d| is the distance in 3D (a shallow surface's
                    // contours lie far apart in-plane but close in z).
                    const double dw[4] = {0.5 * (-3 * t2 + 4 * t - 1), 0.5 * (9 * t2 - 10 * t), 0.5 * (-9 * t2 + 8 * t + 1), 0.5 * (3 * t2 - 2 * t)};
                    const double perMm = 1.0 / g.spacing.z;
                    for (std::size_t i = 0; i < plane; ++i) {
                        const double v = w[0] * double(sk[0][i]) + w[1] * double(sk[1][i]) + w[2] * double(sk[2][i]) + w[3] * double(sk[3][i]);
                        float e[4] = {dk[0][i], dk[1][i], dk[2][i], dk[3][i]};
                        if (std::abs(e[1]) >= kNoContour || std::abs(e[2]) >= kNoContour) {
                            o[i] = roundTo<T>(v); // no contour on one side: the intensities decide (a cap)
                            continue;
                        }
                        if (std::abs(e[0]) >= kNoContour) e[0] = 2 * e[1] - e[2]; // the outer taps: extrapolated
                        if (std::abs(e[3]) >= kNoContour) e[3] = 2 * e[2] - e[1];
                        const double dIn = w[0] * e[0] + w[1] * e[1] + w[2] * e[2] + w[3] * e[3];
                        const double dz = perMm * (dw[0] * e[0] + dw[1] * e[1] + dw[2] * e[2] + dw[3] * e[3]);
                        const double d = dIn / std::sqrt(1.0 + dz * dz);
                        // Near the surface a ramp of the distance from iso to the cubic's value
                        // (at least bandHu away, so the surface is where d = 0); beyond, the
                        // cubic's value kept on the side the distance gives.
                        double x;
                        if (d >= 0) {
                            const double edge = std::max(v, iso + sb.bandHu);
                            x = d < sb.bandMm ? iso + (edge - iso) * d / sb.bandMm : std::max(v, iso + 1.0);
                        } else {
                            const double edge = std::min(v, iso - sb.bandHu);
                            x = -d < sb.bandMm ? iso + (edge - iso) * -d / sb.bandMm : std::min(v, iso - 1.0);
                        }
                        o[i] = roundTo<T>(x);
                    }
                    continue;
                }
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
