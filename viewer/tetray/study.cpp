// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/tetray/study.h"

#include <cmath>

namespace trephine::tetray::study {

Phantom makePhantom(int n) {
    Phantom p;
    p.dims = glm::ivec3(n);
    p.voxels.resize(std::size_t(n) * std::size_t(n) * std::size_t(n));
    const float c = 0.5f * float(n - 1), s = 0.5f * float(n);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const glm::vec3 q = (glm::vec3(i, j, k) - c) / s;
                const float r = glm::length(q);
                const float theta = std::acos(glm::clamp(q.z / std::max(r, 1e-6f), -1.0f, 1.0f));
                const float phi = std::atan2(q.y, q.x);
                const float R = 0.78f * (1.0f + 0.05f * std::sin(7.0f * theta) * std::cos(5.0f * phi));
                const float base = glm::smoothstep(R + 0.04f, R - 0.04f, r);
                const float layer = 0.5f + 0.5f * std::sin(22.0f * r + 2.0f * std::sin(4.0f * theta) + 1.5f * std::cos(3.0f * phi));
                p.voxels[(std::size_t(k) * std::size_t(n) + std::size_t(j)) * std::size_t(n) + std::size_t(i)] =
                    base * (0.55f + 0.45f * layer);
            }
    return p;
}

Phantom makeUniform(int n, float v) {
    Phantom p;
    p.dims = glm::ivec3(n);
    p.voxels.assign(std::size_t(n) * std::size_t(n) * std::size_t(n), v);
    return p;
}

AffineMap restMap(int n) {
    AffineMap a;
    a.A = glm::mat3(1.0f);
    a.w0 = glm::vec3(0.0f);
    a.v0 = glm::vec3(0.5f * float(n - 1));
    a.lo = glm::vec3(0.0f);
    a.hi = glm::vec3(float(n - 1));
    return a;
}

TetMesh makeCubeMesh(int cubes, int n, const glm::vec3& lo, const glm::vec3& hi) {
    const glm::vec3 off(0.5f * float(n - 1));
    TetMesh m = makeBoxMesh(cubes, cubes, cubes, hi - lo, lo - off);
    m.volumeCoords.resize(m.positions.size());
    for (std::size_t i = 0; i < m.positions.size(); ++i) m.volumeCoords[i] = m.positions[i] + off;
    return m;
}

int cubesForTets(int tets) { return std::max(1, int(std::lround(std::cbrt(double(tets) / 6.0)))); }

TetMesh makeHollowMesh(int cubes, int n, const glm::vec3& lo, const glm::vec3& hi, const glm::vec3& clo, const glm::vec3& chi) {
    TetMesh full = makeCubeMesh(cubes, n, lo, hi);
    TetMesh m;
    m.positions = full.positions;
    m.volumeCoords = full.volumeCoords;
    for (const glm::ivec4& t : full.tets) {
        const glm::vec3 c = 0.25f * (full.volumeCoords[std::size_t(t.x)] + full.volumeCoords[std::size_t(t.y)] +
                                     full.volumeCoords[std::size_t(t.z)] + full.volumeCoords[std::size_t(t.w)]);
        if (glm::all(glm::greaterThan(c, clo)) && glm::all(glm::lessThan(c, chi))) continue;
        m.tets.push_back(t);
    }
    m.labels.assign(m.tets.size(), 0);
    m.buildTopology();
    return m;
}

GaussianPush defaultPush(int n) {
    GaussianPush g;
    const float s = float(n);
    g.centre = glm::vec3(0.1f * s, -0.05f * s, 0.5f * s);
    g.offset = glm::vec3(0.0f, 0.0f, -0.18f * s);
    g.sigma = 0.22f * s;
    return g;
}

std::vector<glm::vec3> deformed(const TetMesh& m, const GaussianPush& push) {
    std::vector<glm::vec3> out(m.positions.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = push.apply(m.positions[i]);
    return out;
}

TwistStretch defaultTwist(int n, float alpha, float gamma, float k) {
    TwistStretch t;
    t.alpha = alpha;
    t.gamma = gamma;
    t.k = k;
    t.H = 0.5f * float(n);
    return t;
}

std::vector<glm::vec3> deformed(const TetMesh& m, const TwistStretch& twist) {
    std::vector<glm::vec3> out(m.positions.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = twist.apply(m.positions[i]);
    return out;
}

Camera studyCamera(int n, int width, int height) {
    const glm::vec3 dir = glm::normalize(glm::vec3(0.55f, -0.75f, 0.45f));
    return lookAt(dir * (2.9f * float(n)), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, width, height);
}

TransferFunction phantomTransfer() {
    TransferFunction tf;
    tf.points = {{0.0f, {0, 0, 0}, 0.0f},
                 {0.5f, {0.75f, 0.45f, 0.35f}, 0.0f},
                 {0.6f, {0.9f, 0.6f, 0.45f}, 0.015f},
                 {0.8f, {0.95f, 0.85f, 0.7f}, 0.04f},
                 {1.0f, {1.0f, 1.0f, 0.95f}, 0.09f}};
    return tf;
}

Renderer::StraightSetup straightRest(int n, const glm::vec3& lo, const glm::vec3& hi, float step) {
    Renderer::StraightSetup s;
    s.kind = 0;
    s.affine = restMap(n);
    s.affine.lo = lo;
    s.affine.hi = hi;
    const glm::vec3 off(0.5f * float(n - 1));
    s.bmin = lo - off;
    s.bmax = hi - off;
    s.worldStep = step;
    return s;
}

Renderer::StraightSetup straightPushed(int n, const GaussianPush& push, float step) {
    Renderer::StraightSetup s;
    s.kind = 1;
    s.push.phi = push;
    s.push.rest = restMap(n);
    const glm::vec3 off(0.5f * float(n - 1));
    const float reach = glm::length(push.offset);
    s.bmin = -off - glm::vec3(reach);
    s.bmax = off + glm::vec3(reach);
    s.worldStep = step;
    return s;
}

Renderer::StraightSetup straightTwisted(int n, const glm::vec3& lo, const glm::vec3& hi, const TwistStretch& twist, float step) {
    Renderer::StraightSetup s;
    s.kind = 2;
    s.twist.phi = twist;
    s.twist.rest = restMap(n);
    s.twist.rest.lo = lo;
    s.twist.rest.hi = hi;
    // The world box of the deformed region: the twist keeps |(x, y)| ≤ (1 + |γ|)·r, z scales by k.
    const glm::vec3 off(0.5f * float(n - 1));
    const glm::vec3 a = lo - off, b = hi - off;
    const float r = (1.0f + std::abs(twist.gamma)) * std::sqrt(std::max(a.x * a.x, b.x * b.x) + std::max(a.y * a.y, b.y * b.y));
    s.bmin = glm::vec3(-r, -r, std::min(twist.k * a.z, twist.k * b.z));
    s.bmax = glm::vec3(r, r, std::max(twist.k * a.z, twist.k * b.z));
    s.worldStep = step;
    return s;
}

} // namespace trephine::tetray::study
