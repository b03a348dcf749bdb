// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/image/distance_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "simulation/common/error.h"

namespace trephine {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/// One line: d[i] = min_j ((i − j)·s)² + f[j] (Felzenszwalb & Huttenlocher's lower envelope of
/// parabolas). `v` and `z` are scratch of n and n+1.
void envelope1d(const float* f, float* d, int n, double s, std::vector<int>& v, std::vector<double>& z) {
    const double s2 = s * s;
    int k = -1;
    for (int q = 0; q < n; ++q) {
        if (!(f[q] < kInf)) continue;
        if (k < 0) {
            k = 0;
            v[0] = q;
            z[0] = -std::numeric_limits<double>::infinity();
            z[1] = std::numeric_limits<double>::infinity();
            continue;
        }
        double x;
        for (;;) {
            const int p = v[std::size_t(k)];
            // Where the parabolas from q and p cross (in index units).
            x = ((double(f[q]) + s2 * double(q) * q) - (double(f[p]) + s2 * double(p) * p)) / (2.0 * s2 * double(q - p));
            if (x <= z[std::size_t(k)] && k > 0) --k;
            else break;
        }
        if (x <= z[std::size_t(k)]) { // k == 0 and q's parabola is lower everywhere
            v[0] = q;
            z[0] = -std::numeric_limits<double>::infinity();
            z[1] = std::numeric_limits<double>::infinity();
            continue;
        }
        ++k;
        v[std::size_t(k)] = q;
        z[std::size_t(k)] = x;
        z[std::size_t(k) + 1] = std::numeric_limits<double>::infinity();
    }
    if (k < 0) {
        std::fill(d, d + n, kInf);
        return;
    }
    int j = 0;
    for (int q = 0; q < n; ++q) {
        while (z[std::size_t(j) + 1] < double(q)) ++j;
        const int p = v[std::size_t(j)];
        d[q] = float(s2 * double(q - p) * double(q - p) + double(f[p]));
    }
}

template <class F> void parallelLines(long lines, F&& body) {
    const int nt = int(std::clamp<long>(long(std::thread::hardware_concurrency()), 1L, 16L));
    if (nt == 1 || lines < 64) {
        body(0L, lines);
        return;
    }
    std::vector<std::thread> pool;
    const long chunk = (lines + nt - 1) / nt;
    for (int t = 0; t < nt; ++t) {
        const long a = long(t) * chunk, b = std::min(lines, a + chunk);
        if (a < b) pool.emplace_back([&body, a, b] { body(a, b); });
    }
    for (std::thread& th : pool) th.join();
}

/// The pass along `axis` (0, 1, 2) in place.
void pass(std::vector<float>& g, const glm::ivec3& dims, int axis, double spacing) {
    const int n = dims[axis];
    const std::size_t stride = axis == 0 ? 1 : axis == 1 ? std::size_t(dims.x) : std::size_t(dims.x) * std::size_t(dims.y);
    const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2; // the other two axes
    const long lines = long(dims[a1]) * long(dims[a2]);
    parallelLines(lines, [&](long from, long to) {
        const std::size_t len = static_cast<std::size_t>(n);
        std::vector<float> f(len), d(len);
        std::vector<int> v(len);
        std::vector<double> z(len + 1);
        for (long l = from; l < to; ++l) {
            glm::ivec3 ijk(0);
            ijk[a1] = int(l % dims[a1]);
            ijk[a2] = int(l / dims[a1]);
            const std::size_t base = (std::size_t(ijk.z) * std::size_t(dims.y) + std::size_t(ijk.y)) * std::size_t(dims.x) + std::size_t(ijk.x);
            for (int q = 0; q < n; ++q) f[std::size_t(q)] = g[base + std::size_t(q) * stride];
            envelope1d(f.data(), d.data(), n, spacing, v, z);
            for (int q = 0; q < n; ++q) g[base + std::size_t(q) * stride] = d[std::size_t(q)];
        }
    });
}

} // namespace

std::vector<float> squaredDistanceToSeedsMm2(const ImageGeometry& geo, const std::vector<std::uint8_t>& seed) {
    if (seed.size() != geo.voxelCount()) throw Error("distance map: seed count does not match the grid");
    std::vector<float> g(seed.size());
    for (std::size_t i = 0; i < seed.size(); ++i) g[i] = seed[i] ? 0.0f : kInf;
    const glm::dvec3 s = glm::abs(geo.spacing);
    for (int axis = 0; axis < 3; ++axis) pass(g, geo.dims, axis, s[axis]);
    return g;
}

Image signedDistanceMm(const Image& mask, const std::function<bool(double)>& inside, const std::function<void(double)>& progress) {
    const ImageGeometry& geo = mask.geometry();
    geo.validate("distance map");
    const std::size_t n = geo.voxelCount();
    std::vector<std::uint8_t> in(n), out(n);
    std::size_t nIn = 0;
    for (int k = 0, idx = 0; k < geo.dims.z; ++k)
        for (int j = 0; j < geo.dims.y; ++j)
            for (int i = 0; i < geo.dims.x; ++i, ++idx) {
                const bool b = inside(mask.at(i, j, k));
                in[std::size_t(idx)] = b;
                out[std::size_t(idx)] = !b;
                nIn += b;
            }
    std::vector<float> sdf(n);
    if (nIn == 0 || nIn == n) {
        std::fill(sdf.begin(), sdf.end(), nIn == 0 ? 3e38f : -3e38f);
        if (progress) progress(1.0);
        return Image(geo, std::move(sdf));
    }
    if (progress) progress(0.0);
    const std::vector<float> toIn = squaredDistanceToSeedsMm2(geo, in);
    if (progress) progress(0.5);
    const std::vector<float> toOut = squaredDistanceToSeedsMm2(geo, out);
    const glm::dvec3 s = glm::abs(geo.spacing);
    const float half = float(0.5 * std::min({s.x, s.y, s.z}));
    for (std::size_t i = 0; i < n; ++i) sdf[i] = in[i] ? -(std::sqrt(toOut[i]) - half) : std::sqrt(toIn[i]) - half;
    if (progress) progress(1.0);
    return Image(geo, std::move(sdf));
}

} // namespace trephine
