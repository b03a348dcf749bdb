// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Straight-ray casting through a world→volume map: the oracles and alternatives the
/// tetrahedral ray caster is measured against, sharing its sampling and shading code.
///  - AffineMap: the undeformed case (a plain ray cast of a box region of the volume).
///  - PushMap: an analytic smooth deformation (a Gaussian push) inverted exactly per sample by
///    Newton's method: the converged reference of the study ("tiny step, exact per-sample inverse
///    mapping").
///  - The resampling path the reference avoids: the deformed mesh rasterised into a world-space
///    grid (resampleTet), then that grid cast with an AffineMap.
#include "viewer/tetray/tetray_kernels.h"

namespace trephine::tetray {

/// volume = v0 + A·(world − w0); inside when lo ≤ volume ≤ hi.
struct AffineMap {
    glm::mat3 A{1.0f};
    glm::vec3 w0{0.0f}, v0{0.0f};
    glm::vec3 lo{0.0f}, hi{0.0f};
    TREPHINE_HD bool map(const glm::vec3& w, glm::vec3& X, glm::mat3& Aout, glm::vec3& /*guess*/) const {
        X = v0 + A * (w - w0);
        Aout = A;
        const float e = 1e-4f; // the box-entry sample must count as inside despite rounding
        return X.x >= lo.x - e && X.y >= lo.y - e && X.z >= lo.z - e && X.x <= hi.x + e && X.y <= hi.y + e && X.z <= hi.z + e;
    }
};

/// φ(Y) = Y + a·exp(−|Y − c|² / 2σ²): rest world → deformed world. Invertible while
/// |a|/σ·e^{−1/2} < 1.
struct GaussianPush {
    glm::vec3 centre{0.0f}, offset{0.0f};
    float sigma = 1.0f;
    TREPHINE_HD glm::vec3 apply(const glm::vec3& Y) const {
        const glm::vec3 r = Y - centre;
        return Y + offset * glm::exp(-glm::dot(r, r) / (2.0f * sigma * sigma));
    }
    TREPHINE_HD glm::mat3 jacobian(const glm::vec3& Y) const {
        const glm::vec3 r = Y - centre;
        const float g = glm::exp(-glm::dot(r, r) / (2.0f * sigma * sigma));
        return glm::mat3(1.0f) + glm::outerProduct(offset, -g * r / (sigma * sigma));
    }
};

/// The deformed object: rest = AffineMap from rest world to volume, deformed by φ.
struct PushMap {
    GaussianPush phi;
    AffineMap rest;
    int iterations = 6;
    TREPHINE_HD bool map(const glm::vec3& w, glm::vec3& X, glm::mat3& Aout, glm::vec3& guess) const {
        glm::vec3 Y = guess;
        for (int i = 0; i < iterations; ++i) {
            const glm::vec3 r = phi.apply(Y) - w;
            Y -= glm::inverse(phi.jacobian(Y)) * r;
        }
        guess = Y;
        glm::mat3 Ar;
        const bool in = rest.map(Y, X, Ar, guess);
        Aout = Ar * glm::inverse(phi.jacobian(Y));
        return in;
    }
};

/// φ(Y) = R_z(θ(Y_z)) · (s_x(Y_z)·Y_x, Y_y, k·Y_z), θ(z) = α·z/H, s_x(z) = 1 + γ·z/H: a rotation
/// about z that grows along z (a twist of α per H mm), a stretch of x that varies across the
/// mesh, and a uniform stretch k of z. Large rotations and non-uniform stretch, which the Gaussian
/// push does not have, with an exact closed-form inverse (the oracle of sampling on deformed
/// meshes). Invertible while |γ| < 1 over |z| ≤ H and k > 0.
struct TwistStretch {
    float alpha = 0.0f, gamma = 0.0f, k = 1.0f, H = 1.0f;
    TREPHINE_HD glm::vec3 apply(const glm::vec3& Y) const {
        const float th = alpha * Y.z / H, c = glm::cos(th), s = glm::sin(th);
        const float ux = (1.0f + gamma * Y.z / H) * Y.x, uy = Y.y;
        return {c * ux - s * uy, s * ux + c * uy, k * Y.z};
    }
    TREPHINE_HD glm::vec3 inverse(const glm::vec3& w) const {
        const float z = w.z / k, th = alpha * z / H, c = glm::cos(th), s = glm::sin(th);
        const float ux = c * w.x + s * w.y, uy = -s * w.x + c * w.y;
        return {ux / (1.0f + gamma * z / H), uy, z};
    }
    /// ∂φ/∂Y (columns: derivatives by Y_x, Y_y, Y_z).
    TREPHINE_HD glm::mat3 jacobian(const glm::vec3& Y) const {
        const float th = alpha * Y.z / H, c = glm::cos(th), s = glm::sin(th);
        const float sx = 1.0f + gamma * Y.z / H, ux = sx * Y.x, uy = Y.y, dth = alpha / H;
        const glm::vec3 dX(c * sx, s * sx, 0.0f), dY(-s, c, 0.0f);
        const glm::vec3 dZ(dth * (-s * ux - c * uy) + c * gamma / H * Y.x, dth * (c * ux - s * uy) + s * gamma / H * Y.x, k);
        return glm::mat3(dX, dY, dZ);
    }
};

/// The twisted object: rest = AffineMap from rest world to volume, deformed by the twist.
struct TwistMap {
    TwistStretch phi;
    AffineMap rest;
    TREPHINE_HD bool map(const glm::vec3& w, glm::vec3& X, glm::mat3& Aout, glm::vec3& guess) const {
        const glm::vec3 Y = phi.inverse(w);
        glm::mat3 Ar;
        const bool in = rest.map(Y, X, Ar, guess);
        Aout = Ar * glm::inverse(phi.jacobian(Y));
        return in;
    }
};

/// Slab test of the ray against an axis-aligned box; false when missed.
TREPHINE_HD bool rayBox(const glm::vec3& o, const glm::vec3& d, const glm::vec3& bmin, const glm::vec3& bmax, float& t0, float& t1) {
    t0 = 0.0f;
    t1 = 3.0e38f;
    for (int a = 0; a < 3; ++a) {
        const float inv = 1.0f / d[a];
        float ta = (bmin[a] - o[a]) * inv, tb = (bmax[a] - o[a]) * inv;
        if (ta > tb) { const float s = ta; ta = tb; tb = s; }
        t0 = glm::max(t0, ta);
        t1 = glm::min(t1, tb);
    }
    return t1 >= t0;
}

/// One pixel of a straight ray cast through `map` inside the world box [bmin, bmax], with the
/// world step chosen so that one step covers `p.step` volume units where the map is the rest
/// map (`worldStep`). Each sample weighs its local volume-space length |A·d|·worldStep. Samples
/// start at the box entry, so an affine map reproduces the tetrahedral caster's floor rounding.
template <class Map, class Sampler>
TREPHINE_HD PixelResult renderStraightPixel(const Map& map, const Sampler& vol, const TransferView& tf, const Params& p,
                                            const Camera& cam, const glm::vec3& bmin, const glm::vec3& bmax, float worldStep,
                                            int x, int y, float maxDepth) {
    PixelResult out;
    const glm::vec3 o = cam.eye;
    const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
    float t0, t1;
    if (!rayBox(o, d, bmin, bmax, t0, t1)) return out;
    const glm::vec3 Lw = p.headlight ? -d : glm::normalize(p.lightDir);
    MeshView none;
    const RayContext<Sampler> c{none, vol, tf, p, o, d, Lw, -d, maxDepth};
    Integrator it;
    glm::vec3 guess = o + d * t0;
    bool wasInside = false;
    const std::uint32_t jseed = hash32(std::uint32_t(y * cam.width + x) * 9781u + p.frame * 6271u + 1u);
    float t = t0 + p.jitter * worldStep * (float(jseed >> 8) * (1.0f / 16777216.0f));
    for (; t <= t1 && !it.done; t += worldStep) {
        const glm::vec3 w = o + d * t;
        glm::vec3 X;
        glm::mat3 A;
        const bool inside = map.map(w, X, A, guess);
        if (!inside) {
            if (wasInside) it.havePrev = false;
            wasInside = false;
            continue;
        }
        wasInside = true;
        const ShadeFrame fr = frameFromA(A, Lw, -d);
        takeSample(c, it, X, w, t, glm::length(A * d) * worldStep, fr);
        ++out.tets;
    }
    out.rgba = glm::vec4(it.colour, it.alpha);
    out.depth = it.depth;
    out.samples = it.samples;
    return out;
}

/// A world-space grid: voxel (i, j, k) centre at origin + h·(i, j, k).
struct GridGeometry {
    glm::vec3 origin{0.0f};
    float h = 1.0f;
    glm::ivec3 dims{0};
};

/// Resamples the underlying volume into `grid` over deformed tet t: every grid voxel centre
/// inside the tet gets the volume's value at the barycentrically mapped volume coordinate.
/// Voxels no tet covers keep their initial value.
template <class Sampler>
TREPHINE_HD void resampleTet(const MeshView& m, const Sampler& vol, int t, const GridGeometry& g, float* grid) {
    const glm::ivec4 v = m.tets[t];
    const glm::vec3 w[4] = {vertexWorld(m, v.x), vertexWorld(m, v.y), vertexWorld(m, v.z), vertexWorld(m, v.w)};
    const glm::mat3 DW(w[1] - w[0], w[2] - w[0], w[3] - w[0]);
    const float det = glm::determinant(DW);
    if (!(glm::abs(det) > 1e-12f)) return;
    const glm::mat3 inv = glm::inverse(DW);
    glm::vec3 lo = glm::min(glm::min(w[0], w[1]), glm::min(w[2], w[3]));
    glm::vec3 hi = glm::max(glm::max(w[0], w[1]), glm::max(w[2], w[3]));
    const glm::ivec3 i0 = glm::max(glm::ivec3(glm::ceil((lo - g.origin) / g.h)), glm::ivec3(0));
    const glm::ivec3 i1 = glm::min(glm::ivec3(glm::floor((hi - g.origin) / g.h)), g.dims - 1);
    const glm::vec3 u0 = m.vol[v.x];
    const glm::mat3 DV(m.vol[v.y] - u0, m.vol[v.z] - u0, m.vol[v.w] - u0);
    for (int k = i0.z; k <= i1.z; ++k)
        for (int j = i0.y; j <= i1.y; ++j)
            for (int i = i0.x; i <= i1.x; ++i) {
                const glm::vec3 pw = g.origin + g.h * glm::vec3(i, j, k);
                const glm::vec3 q = inv * (pw - w[0]);
                const float q0 = 1.0f - q.x - q.y - q.z;
                const float e = -1e-5f;
                if (q.x < e || q.y < e || q.z < e || q0 < e) continue;
                grid[(std::size_t(k) * std::size_t(g.dims.y) + std::size_t(j)) * std::size_t(g.dims.x) + std::size_t(i)] =
                    vol(u0 + DV * q);
            }
}

} // namespace trephine::tetray
