// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Exact isosurface crossings of a trilinear field along a ray (Marmitt et al. 2004, "Fast and
/// accurate ray-voxel intersection techniques for iso-surface ray tracing"): inside one cell the
/// trilinear interpolant along a ray is a cubic in t, so a crossing is found from the cubic's
/// extrema as well as its end values — a lens of "bone" thinner than any sampling step (a grazing
/// ray on a thin table) is found however thin, and a field that only touches the isovalue gives
/// no hit. The root is then polished on an interval where the cubic is monotonic by regula falsi
/// with the Illinois fix (the secant of reference Eq. 3.6–3.7, kept from sticking to one end).
/// One kernel for the CPU and the GPU (TREPHINE_HD; no exceptions, no heap). Frames: cell-local coordinates [0, 1]³ (corner c at
/// (c & 1, (c >> 1) & 1, (c >> 2) & 1)) and voxel index space for the grid walk.
#include <cmath>

#include <glm/glm.hpp>

#include "simulation/core/hd.h"

namespace trephine::cellx {

/// f(t) = c0 + c1 t + c2 t² + c3 t³.
struct Cubic {
    double c0 = 0, c1 = 0, c2 = 0, c3 = 0;
    TREPHINE_HD double operator()(double t) const { return ((c3 * t + c2) * t + c1) * t + c0; }
    TREPHINE_HD double derivative(double t) const { return (3.0 * c3 * t + 2.0 * c2) * t + c1; }
};

/// The trilinear interpolant of 8 corner values at a cell-local point.
TREPHINE_HD double trilinear(const double (&v)[8], const glm::dvec3& p) {
    const double x = p.x, y = p.y, z = p.z;
    const double a = v[0] + (v[1] - v[0]) * x, b = v[2] + (v[3] - v[2]) * x;
    const double c = v[4] + (v[5] - v[4]) * x, d = v[6] + (v[7] - v[6]) * x;
    const double e = a + (b - a) * y, f = c + (d - c) * y;
    return e + (f - e) * z;
}

/// The cubic f(t) = trilinear(p0 + t·d), exactly (expanded in closed form, no fitting).
TREPHINE_HD Cubic alongRay(const double (&v)[8], const glm::dvec3& p0, const glm::dvec3& d) {
    // trilinear = Σ v_c · Π_axis (bit ? x : 1 − x); each factor is linear in t: (α + β t).
    Cubic r;
    for (int c = 0; c < 8; ++c) {
        double a[3], b[3];
        for (int k = 0; k < 3; ++k) {
            const bool bit = ((c >> k) & 1) != 0;
            a[k] = bit ? p0[k] : 1.0 - p0[k];
            b[k] = bit ? d[k] : -d[k];
        }
        // (a0 + b0 t)(a1 + b1 t)(a2 + b2 t)
        const double k0 = a[0] * a[1] * a[2];
        const double k1 = b[0] * a[1] * a[2] + a[0] * b[1] * a[2] + a[0] * a[1] * b[2];
        const double k2 = a[0] * b[1] * b[2] + b[0] * a[1] * b[2] + b[0] * b[1] * a[2];
        const double k3 = b[0] * b[1] * b[2];
        r.c0 += v[c] * k0;
        r.c1 += v[c] * k1;
        r.c2 += v[c] * k2;
        r.c3 += v[c] * k3;
    }
    return r;
}

/// The first t in [t0, t1] where f crosses `iso` — from below or above: f − iso changes sign
/// (strictly: a field that reaches iso and turns back is not crossed). The interval is split at
/// the cubic's extrema (the roots of f′), so a pair of crossings between t0 and t1 is not missed;
/// on the first monotonic piece whose ends straddle iso the root is polished by regula falsi
/// (Illinois) kept inside the bracket. `signBefore`: the sign of f − iso just before t0 (the
/// previous cell's, on a grid walk; 0: unknown), so a crossing exactly on the boundary between
/// two cells is found once. Returns false when there is none.
TREPHINE_HD bool firstCrossing(const Cubic& f, double iso, double t0, double t1, double& tHit, double signBefore = 0.0,
                               int iterations = 60) {
    if (!(t1 >= t0)) return false;
    // The pieces: [t0, e1, e2, t1] with the extrema inside (t0, t1), in order.
    double cuts[4] = {t0, t1, t1, t1};
    int n = 1;
    const double A = 3.0 * f.c3, B = 2.0 * f.c2, C = f.c1; // f′ = A t² + B t + C
    double e1 = 0, e2 = 0;
    int ne = 0;
    if (std::abs(A) > 1e-300) {
        const double disc = B * B - 4.0 * A * C;
        if (disc >= 0.0) {
            const double s = std::sqrt(disc);
            // The numerically stable pair of roots.
            const double q = -0.5 * (B + (B >= 0.0 ? s : -s));
            double r1 = q / A, r2 = std::abs(q) > 1e-300 ? C / q : r1;
            if (r1 > r2) {
                const double tmp = r1;
                r1 = r2;
                r2 = tmp;
            }
            e1 = r1, e2 = r2, ne = 2;
        }
    } else if (std::abs(B) > 1e-300) {
        e1 = -C / B, ne = 1;
    }
    if (ne >= 1 && e1 > t0 && e1 < t1) cuts[n++] = e1;
    if (ne == 2 && e2 > t0 && e2 < t1 && e2 > (n > 1 ? cuts[n - 1] : t0)) cuts[n++] = e2;
    cuts[n] = t1;
    double a = t0, fa = f(t0) - iso;
    if (fa == 0.0 && signBefore != 0.0) {
        // Exactly on the isovalue where the ray comes in: crossed here if the field goes on to
        // the other side (the first piece is monotonic), else it touched and turned back.
        const double fb = f(cuts[1]) - iso;
        if ((signBefore < 0.0 && fb > 0.0) || (signBefore > 0.0 && fb < 0.0)) {
            tHit = t0;
            return true;
        }
    }
    for (int i = 1; i <= n; ++i) {
        const double b = cuts[i], fb = f(b) - iso;
        if ((fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0)) {
            // A bracket on a monotonic piece: regula falsi with the Illinois fix (the end kept
            // twice has its value halved, so neither end sticks), bisection when a step leaves it.
            double lo = a, flo = fa, hi = b, fhi = fb;
            int kept = 0; // -1: lo kept last time, +1: hi kept
            for (int k = 0; k < iterations; ++k) {
                double m = (lo * fhi - hi * flo) / (fhi - flo);
                if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
                const double fm = f(m) - iso;
                if (fm == 0.0) {
                    tHit = m;
                    return true;
                }
                if ((fm < 0.0) == (fhi < 0.0)) {
                    hi = m, fhi = fm;
                    if (kept == -1) flo *= 0.5;
                    kept = -1;
                } else {
                    lo = m, flo = fm;
                    if (kept == 1) fhi *= 0.5;
                    kept = 1;
                }
                if (hi - lo <= 1e-13 * (1.0 + std::abs(hi))) break;
            }
            tHit = (lo * fhi - hi * flo) / (fhi - flo);
            if (!(tHit >= lo && tHit <= hi)) tHit = 0.5 * (lo + hi);
            return true;
        }
        // f − iso exactly 0 at a piece's end with a sign change across it: the crossing is there.
        if (fb == 0.0 && i < n) {
            const double fc = f(cuts[i + 1]) - iso;
            if ((fa < 0.0 && fc > 0.0) || (fa > 0.0 && fc < 0.0)) {
                tHit = b;
                return true;
            }
        }
        if (fb != 0.0) a = b, fa = fb;
    }
    return false;
}

/// The first crossing of `iso` along a ray through a voxel grid (voxel values at integer
/// indices; a cell is the 8 voxels around [i, i+1]×[j, j+1]×[k, k+1]), walking the cells the
/// ray passes (3D DDA) and solving each exactly. `value(i, j, k)` reads a voxel (indices inside
/// `dims`); origin and dir are in index space (dir per unit t), t in [tMin, tMax].
template <class Value>
TREPHINE_HD bool firstGridCrossing(const glm::ivec3& dims, const glm::dvec3& origin, const glm::dvec3& dir, double tMin, double tMax,
                                   double iso, Value&& value, double& tHit) {
    // Clip the ray to the box of cells [0, dims − 1].
    double t0 = tMin, t1 = tMax;
    for (int k = 0; k < 3; ++k) {
        const double hi = double(dims[k] - 1);
        if (std::abs(dir[k]) < 1e-300) {
            if (origin[k] < 0.0 || origin[k] > hi) return false;
            continue;
        }
        double ta = (0.0 - origin[k]) / dir[k], tb = (hi - origin[k]) / dir[k];
        if (ta > tb) {
            const double tmp = ta;
            ta = tb;
            tb = tmp;
        }
        t0 = ta > t0 ? ta : t0;
        t1 = tb < t1 ? tb : t1;
    }
    if (!(t1 >= t0)) return false;
    // The cell at t0 (a point on a cell face belongs to the cell the ray goes into).
    const glm::dvec3 p = origin + dir * t0;
    glm::ivec3 cell, step;
    glm::dvec3 tNext, tDelta;
    for (int k = 0; k < 3; ++k) {
        int c = int(std::floor(p[k]));
        if (dir[k] < 0.0 && double(c) == p[k]) --c;
        c = c < 0 ? 0 : c > dims[k] - 2 ? dims[k] - 2 : c;
        cell[k] = c;
        if (dir[k] > 0.0) {
            step[k] = 1;
            tNext[k] = t0 + (double(c + 1) - p[k]) / dir[k];
            tDelta[k] = 1.0 / dir[k];
        } else if (dir[k] < 0.0) {
            step[k] = -1;
            tNext[k] = t0 + (double(c) - p[k]) / dir[k];
            tDelta[k] = -1.0 / dir[k];
        } else {
            step[k] = 0;
            tNext[k] = 1e300;
            tDelta[k] = 1e300;
        }
    }
    double tEnter = t0, sign = 0.0; // the sign of f − iso where the last cell ended (0: not yet known)
    for (int guard = 0; guard < 3 * (dims.x + dims.y + dims.z) + 8; ++guard) {
        const double tExit = glm::min(glm::min(tNext.x, tNext.y), glm::min(tNext.z, t1));
        double v[8];
        for (int c = 0; c < 8; ++c) v[c] = value(cell.x + (c & 1), cell.y + ((c >> 1) & 1), cell.z + ((c >> 2) & 1));
        double lo = v[0], hi = v[0];
        for (int c = 1; c < 8; ++c) lo = v[c] < lo ? v[c] : lo, hi = v[c] > hi ? v[c] : hi;
        if (hi < iso || lo > iso) {
            // Every corner on one side: the trilinear field (a convex blend of them) stays there.
            if (tExit >= t1) return false;
            sign = hi < iso ? -1.0 : 1.0;
        } else {
            // The cubic in the cell's own coordinates, over this stretch of the ray.
            const glm::dvec3 local = origin - glm::dvec3(cell);
            const Cubic f = alongRay(v, local, dir);
            if (firstCrossing(f, iso, tEnter, tExit, tHit, sign)) return true;
            if (tExit >= t1) return false;
            const double fe = f(tExit) - iso;
            if (fe != 0.0) sign = fe < 0.0 ? -1.0 : 1.0;
            else if (sign == 0.0) {
                const double fs = f(tEnter) - iso;
                sign = fs < 0.0 ? -1.0 : fs > 0.0 ? 1.0 : 0.0;
            }
        }
        // Into the next cell along the axis whose face comes first.
        int axis = tNext.x <= tNext.y && tNext.x <= tNext.z ? 0 : tNext.y <= tNext.z ? 1 : 2;
        cell[axis] += step[axis];
        if (cell[axis] < 0 || cell[axis] > dims[axis] - 2) return false;
        tEnter = tExit;
        tNext[axis] += tDelta[axis];
    }
    return false;
}

} // namespace trephine::cellx
