// SPDX-License-Identifier: GPL-2.0-or-later
// Exact crossings of a trilinear field along a ray (simulation/image/cell_crossing.h): the cubic
// is the interpolant, a lens of "bone" far thinner than any sampling step is found, a field that
// only touches the isovalue gives none, crossings on cell faces are found once, and random cells
// agree with a dense march.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "simulation/image/cell_crossing.h"

using namespace trephine;
using namespace trephine::cellx;

namespace {

/// A cell (z-independent) whose field along the diagonal x = y = t is A + 2·k·tm·t − k·t²: its
/// largest value, iso + eps, at t = tm, so above iso only within |t − tm| < √(eps / k).
void lensCell(double iso, double eps, double tm, double k, double (&v)[8]) {
    const double A = iso + eps - k * tm * tm, B = k * tm, C = k * tm, D = -k;
    const double face[4] = {A, A + B, A + C, A + B + C + D};
    for (int c = 0; c < 8; ++c) v[c] = face[c & 3];
}

} // namespace

TEST(CellCrossing, TheCubicIsTheTrilinearInterpolantAlongTheRay) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0), p(0.0, 1.0);
    for (int n = 0; n < 1000; ++n) {
        double v[8];
        for (double& x : v) x = u(rng) * 1000.0;
        const glm::dvec3 p0(p(rng), p(rng), p(rng)), d(u(rng), u(rng), u(rng));
        const Cubic f = alongRay(v, p0, d);
        for (double t : {0.0, 0.1, 0.37, 0.5, 1.0})
            EXPECT_NEAR(f(t), trilinear(v, p0 + d * t), 1e-9 * (1.0 + std::abs(f(t))));
    }
}

TEST(CellCrossing, ALensFarThinnerThanAStepIsFoundAndAMarchMissesIt) {
    const double iso = 0.5, tm = 0.37, k = 1.0;
    for (double eps : {1e-4, 1e-6, 1e-8}) {
        double v[8];
        lensCell(iso, eps, tm, k, v);
        const Cubic f = alongRay(v, {0, 0, 0.5}, {1, 1, 0});
        const double half = std::sqrt(eps / k); // the lens spans 2·half of t, 2·half·√2 voxels
        ASSERT_LT(2 * half * std::sqrt(2.0), 0.05) << "thinner than 0.05 voxel";
        double t = -1;
        ASSERT_TRUE(firstCrossing(f, iso, 0.0, 1.0, t)) << eps;
        EXPECT_NEAR(t, tm - half, 1e-9 + 1e-6 * half) << "the lens's near side, eps " << eps;
        // The same cell on a grid, the ray along its diagonal from outside the lens's cell.
        const glm::ivec3 dims(4, 4, 2);
        std::vector<double> grid(std::size_t(dims.x * dims.y * dims.z), iso - 0.4);
        auto at = [&](int i, int j, int kk) -> double& { return grid[std::size_t((kk * dims.y + j) * dims.x + i)]; };
        for (int kk = 0; kk < 2; ++kk) {
            at(1, 1, kk) = v[0];
            at(2, 1, kk) = v[1];
            at(1, 2, kk) = v[2];
            at(2, 2, kk) = v[3];
        }
        double tg = -1;
        ASSERT_TRUE(firstGridCrossing(dims, {0, 0, 0.5}, {1, 1, 0}, 0.0, 3.0, iso, [&](int i, int j, int kk) { return at(i, j, kk); }, tg));
        EXPECT_NEAR(tg, 1.0 + tm - half, 1e-9 + 1e-6 * half);
        // A march at any of the usual steps samples t = n·step and never lands in the lens.
        for (double step : {0.1, 0.25, 0.3, 0.5, 1.0, 2.0}) {
            bool hit = false;
            for (double s = 0; s <= 3.0 + 1e-12; s += step) {
                const glm::dvec3 q = glm::dvec3(0, 0, 0.5) + glm::dvec3(1, 1, 0) * s;
                const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(q)), glm::ivec3(0), dims - 2);
                double w[8];
                for (int cc = 0; cc < 8; ++cc) w[cc] = at(c.x + (cc & 1), c.y + ((cc >> 1) & 1), c.z + ((cc >> 2) & 1));
                hit = hit || trilinear(w, q - glm::dvec3(c)) > iso;
            }
            EXPECT_FALSE(hit) << "a march at step " << step << " finds the lens (eps " << eps << "): the test would prove nothing";
        }
    }
}

TEST(CellCrossing, AFieldThatOnlyTouchesTheIsovalueIsNotCrossed) {
    const double iso = 0.5;
    for (double eps : {0.0, -1e-9, -1e-3}) {
        double v[8];
        lensCell(iso, eps, 0.37, 1.0, v);
        double t = -1;
        EXPECT_FALSE(firstCrossing(alongRay(v, {0, 0, 0.5}, {1, 1, 0}), iso, 0.0, 1.0, t)) << "eps " << eps << ": t " << t;
    }
    // A corner exactly at the isovalue, the rest below, the ray through that corner.
    double v[8] = {0.1, 0.2, 0.3, 0.5, 0.1, 0.2, 0.3, 0.2};
    double t = -1;
    EXPECT_FALSE(firstCrossing(alongRay(v, {0, 0, 0}, {1, 1, 0}), 0.5, 0.0, 1.0, t)) << t;
    // A flat field at the isovalue: no crossing either (nothing changes side).
    double flat[8] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    EXPECT_FALSE(firstCrossing(alongRay(flat, {0.2, 0.3, 0.4}, {0.3, 0.2, 0.1}), 0.5, 0.0, 1.0, t));
}

TEST(CellCrossing, ACrossingOnACellFaceIsFoundOnceAndExactly) {
    // f = x − 1 on a 4×2×2 grid: the isovalue 0 lies on the face between cells 0 and 1.
    const glm::ivec3 dims(4, 2, 2);
    auto value = [](int i, int, int) { return double(i) - 1.0; };
    double t = -1;
    ASSERT_TRUE(firstGridCrossing(dims, {0.3, 0.5, 0.5}, {1, 0, 0}, 0.0, 3.0, 0.0, value, t));
    EXPECT_NEAR(t, 0.7, 1e-12);
    // From the other side, and obliquely.
    ASSERT_TRUE(firstGridCrossing(dims, {2.6, 0.5, 0.5}, {-1, 0, 0}, 0.0, 3.0, 0.0, value, t));
    EXPECT_NEAR(t, 1.6, 1e-12);
    ASSERT_TRUE(firstGridCrossing(dims, {0.0, 0.1, 0.1}, {1, 0.2, 0.3}, 0.0, 3.0, 0.0, value, t));
    EXPECT_NEAR(t, 1.0, 1e-12);
    // A ray that misses the grid, or stays below the isovalue, finds nothing.
    EXPECT_FALSE(firstGridCrossing(dims, {0.3, 5.0, 0.5}, {1, 0, 0}, 0.0, 3.0, 0.0, value, t));
    EXPECT_FALSE(firstGridCrossing(dims, {0.1, 0.5, 0.5}, {1, 0, 0}, 0.0, 0.5, 0.0, value, t));
}

TEST(CellCrossing, RandomCellsAgreeWithADenseMarchAndNeverFindALaterRoot) {
    std::mt19937 rng(2026);
    std::uniform_real_distribution<double> u(-1.0, 1.0), p(0.0, 1.0);
    int found = 0, both = 0;
    for (int n = 0; n < 3000; ++n) {
        double v[8];
        for (double& x : v) x = u(rng);
        glm::dvec3 p0(p(rng), p(rng), p(rng)), d(u(rng), u(rng), u(rng));
        const Cubic f = alongRay(v, p0, d);
        // The stretch of t where the ray stays in the cell.
        double t0 = 0, t1 = 1e9;
        for (int k = 0; k < 3; ++k) {
            if (std::abs(d[k]) < 1e-12) continue;
            double a = (0 - p0[k]) / d[k], b = (1 - p0[k]) / d[k];
            if (a > b) std::swap(a, b);
            t0 = std::max(t0, a), t1 = std::min(t1, b);
        }
        if (!(t1 > t0)) continue;
        // Dense: the first sample on the other side of the isovalue from the start.
        const int N = 20000;
        const double s0 = f(t0);
        double dense = -1;
        for (int i = 1; i <= N; ++i) {
            const double t = t0 + (t1 - t0) * i / N;
            if ((f(t) > 0) != (s0 > 0)) {
                dense = t;
                break;
            }
        }
        double t = -1;
        const bool hit = firstCrossing(f, 0.0, t0, t1, t);
        if (dense >= 0) {
            ++both;
            ASSERT_TRUE(hit) << n;
            EXPECT_LE(t, dense + 1e-12) << n << ": the exact root lies at or before the dense march's first change";
            EXPECT_GE(t, dense - (t1 - t0) / N - 1e-9) << n;
        }
        if (hit) {
            ++found;
            EXPECT_NEAR(f(t), 0.0, 1e-9) << n;
        }
    }
    EXPECT_GT(both, 300) << "enough crossings to mean something";
    EXPECT_GE(found, both) << "the exact test finds every crossing the march finds, and lenses besides";
}
