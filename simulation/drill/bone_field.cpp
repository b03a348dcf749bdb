// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/bone_field.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <variant>

#include "simulation/common/error.h"

namespace trephine::drill {

void VoxelBox::include(const glm::ivec3& p) {
    if (empty()) {
        lo = hi = p;
        return;
    }
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
}

void VoxelBox::include(const VoxelBox& b) {
    if (b.empty()) return;
    include(b.lo);
    include(b.hi);
}

namespace {
float smoothRamp(double hu, const BoneRamp& r) {
    const double t = std::clamp((hu - r.airHu) / (r.boneHu - r.airHu), 0.0, 1.0);
    return float(t * t * (3.0 - 2.0 * t));
}
} // namespace

BoneField::BoneField(const Image& ct, const BoneRamp& ramp, const BoneMaterial& material) : m_geometry(ct.geometry()), m_ramp(ramp) {
    if (!(ramp.boneHu > ramp.airHu)) throw Error("bone ramp: boneHu must exceed airHu");
    if (!(material.corticalHu > material.cancellousHu))
        throw Error("bone material: the cortical threshold (" + std::to_string(material.corticalHu) + " HU) must exceed the cancellous one (" +
                    std::to_string(material.cancellousHu) + " HU)");
    const glm::ivec3 d = m_geometry.dims;
    m_occ.resize(m_geometry.voxelCount());
    std::vector<float> h(m_geometry.voxelCount());
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const double hu = ct.at(i, j, k);
                m_occ[index(i, j, k)] = smoothRamp(hu, ramp);
                h[index(i, j, k)] = float(material.hardness(hu));
            }
    // A surface voxel's HU is part air (or soft tissue): it takes the hardest of its face
    // neighbours, so a table's outermost voxel is as hard as the table, not as the diploë its
    // blurred HU would say. Surface: partial occupancy, or a face neighbour with partial or none.
    m_hard = h;
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const std::size_t n = index(i, j, k);
                if (m_occ[n] <= 0.0f) continue;
                const bool surface = (i > 0 && m_occ[index(i - 1, j, k)] < 1.0f) || (i + 1 < d.x && m_occ[index(i + 1, j, k)] < 1.0f) ||
                                     (j > 0 && m_occ[index(i, j - 1, k)] < 1.0f) || (j + 1 < d.y && m_occ[index(i, j + 1, k)] < 1.0f) ||
                                     (k > 0 && m_occ[index(i, j, k - 1)] < 1.0f) || (k + 1 < d.z && m_occ[index(i, j, k + 1)] < 1.0f);
                if (!surface && m_occ[n] >= 1.0f) continue;
                float m = h[n];
                if (i > 0) m = std::max(m, h[index(i - 1, j, k)]);
                if (i + 1 < d.x) m = std::max(m, h[index(i + 1, j, k)]);
                if (j > 0) m = std::max(m, h[index(i, j - 1, k)]);
                if (j + 1 < d.y) m = std::max(m, h[index(i, j + 1, k)]);
                if (k > 0) m = std::max(m, h[index(i, j, k - 1)]);
                if (k + 1 < d.z) m = std::max(m, h[index(i, j, k + 1)]);
                m_hard[n] = m;
            }
    initMapping();
}

void BoneField::initMapping() {
    m_toIndex = glm::inverse(m_geometry.indexToPatientMatrix());
    m_gradToPatient = glm::transpose(glm::dmat3(m_toIndex));
    m_axisAligned = m_geometry.direction == glm::dmat3(1.0);
    m_invSpacing = 1.0 / m_geometry.spacing;
}

BoneField::BoneField(const ImageGeometry& g, std::vector<float> occupancy, std::vector<float> hardness)
    : m_geometry(g), m_occ(std::move(occupancy)), m_hard(std::move(hardness)) {
    g.validate("bone field");
    if (m_occ.size() != g.voxelCount()) throw Error("bone field: occupancy count does not match the grid");
    if (m_hard.empty()) m_hard.assign(m_occ.size(), 0.0f);
    if (m_hard.size() != m_occ.size()) throw Error("bone field: hardness count does not match the grid");
    for (float& o : m_occ) o = std::clamp(o, 0.0f, 1.0f);
    for (float& o : m_hard) o = std::isfinite(o) ? std::clamp(o, 0.0f, 1.0f) : 0.0f;
    initMapping();
}

glm::ivec3 BoneField::cell(const glm::dvec3& p, double (&w)[8]) const {
    const glm::dvec3 q = toIndex(p), fl = glm::floor(q), t = q - fl;
    for (int c = 0; c < 8; ++c) w[c] = ((c & 1) ? t.x : 1.0 - t.x) * ((c & 2) ? t.y : 1.0 - t.y) * ((c & 4) ? t.z : 1.0 - t.z);
    return glm::ivec3(fl);
}

float BoneField::sample(const glm::dvec3& p) const {
    const glm::dvec3 q = toIndex(p);
    const glm::ivec3 d = m_geometry.dims;
    const double fx = std::floor(q.x), fy = std::floor(q.y), fz = std::floor(q.z);
    const int i = int(fx), j = int(fy), k = int(fz);
    const double tx = q.x - fx, ty = q.y - fy, tz = q.z - fz;
    float v[8];
    if (i >= 0 && j >= 0 && k >= 0 && i + 1 < d.x && j + 1 < d.y && k + 1 < d.z) {
        const std::size_t sx = 1, sy = std::size_t(d.x), sz = std::size_t(d.x) * std::size_t(d.y);
        const float* b = m_occ.data() + index(i, j, k);
        v[0] = b[0], v[1] = b[sx], v[2] = b[sy], v[3] = b[sx + sy];
        v[4] = b[sz], v[5] = b[sz + sx], v[6] = b[sz + sy], v[7] = b[sz + sx + sy];
    } else {
        for (int c = 0; c < 8; ++c) {
            const int a = i + (c & 1), bb = j + ((c >> 1) & 1), cc = k + ((c >> 2) & 1);
            const bool in = a >= 0 && bb >= 0 && cc >= 0 && a < d.x && bb < d.y && cc < d.z;
            v[c] = in ? m_occ[index(a, bb, cc)] : 0.0f;
        }
    }
    const double x00 = v[0] + tx * (v[1] - v[0]), x10 = v[2] + tx * (v[3] - v[2]);
    const double x01 = v[4] + tx * (v[5] - v[4]), x11 = v[6] + tx * (v[7] - v[6]);
    const double y0 = x00 + ty * (x10 - x00), y1 = x01 + ty * (x11 - x01);
    return float(y0 + tz * (y1 - y0));
}

float BoneField::hardness(const glm::dvec3& p) const {
    double w[8];
    const glm::ivec3 b = cell(p, w);
    const glm::ivec3 d = m_geometry.dims;
    double hs = 0.0, ws = 0.0;
    for (int c = 0; c < 8; ++c) {
        const glm::ivec3 v = b + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= d.x || v.y >= d.y || v.z >= d.z) continue;
        const std::size_t n = index(v.x, v.y, v.z);
        const double wo = w[c] * double(m_occ[n]);
        hs += wo * double(m_hard[n]);
        ws += wo;
    }
    return ws > 1e-9 ? float(hs / ws) : 0.0f;
}

glm::dvec3 BoneField::gradient(const glm::dvec3& p) const {
    // Central differences in index space (half a voxel each way), mapped to patient mm.
    const glm::dmat3 toPatient = m_geometry.direction * glm::dmat3(glm::dvec3(m_geometry.spacing.x, 0, 0),
                                                                   glm::dvec3(0, m_geometry.spacing.y, 0),
                                                                   glm::dvec3(0, 0, m_geometry.spacing.z));
    glm::dvec3 g;
    for (int a = 0; a < 3; ++a) {
        glm::dvec3 e(0.0);
        e[a] = 0.5;
        const glm::dvec3 step = toPatient * e;
        g[a] = double(sample(p + step) - sample(p - step)); // per index unit
    }
    return m_gradToPatient * g;
}

float BoneField::removeAt(int i, int j, int k, float target, float maxStep) {
    float& o = m_occ[index(i, j, k)];
    const float next = std::max(std::max(target, 0.0f), o - maxStep);
    if (next >= o) return 0.0f;
    const float removed = o - next;
    o = next;
    m_changed.include(glm::ivec3(i, j, k));
    if (m_log) m_log->push_back({std::uint32_t(index(i, j, k)), next});
    return removed;
}

double BoneField::voxelVolume() const {
    return m_geometry.spacing.x * m_geometry.spacing.y * m_geometry.spacing.z;
}

double BoneField::boneVolume() const {
    double s = 0;
    for (float o : m_occ) s += o;
    return s * voxelVolume();
}

float BoneField::maxInSphere(const glm::dvec3& c, double r) const {
    const glm::dvec3 q = toIndex(c);
    const glm::dvec3 rad = glm::dvec3(r) / glm::abs(m_geometry.spacing) + 1.0;
    const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(q - rad)), glm::ivec3(0));
    const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(q + rad)), m_geometry.dims - 1);
    float m = 0;
    for (int k = lo.z; k <= hi.z; ++k)
        for (int j = lo.y; j <= hi.y; ++j)
            for (int i = lo.x; i <= hi.x; ++i) m = std::max(m, m_occ[index(i, j, k)]);
    return m;
}

double BoneField::ctValue(double orig, float occupancy, double airHu) const {
    // The share of the voxel's bone left scales its excess over air.
    const double occ0 = double(smoothRamp(orig, m_ramp));
    const double left = occ0 > 0.0 ? std::min(1.0, double(occupancy) / occ0) : 1.0;
    return orig <= airHu ? orig : airHu + (orig - airHu) * left;
}

void BoneField::writeDelta(Image& ctCopy, const Image& original, const Delta& d, VoxelBox& box) const {
    const glm::ivec3 dims = m_geometry.dims;
    const std::uint32_t nx = std::uint32_t(dims.x), ny = std::uint32_t(dims.y);
    const glm::ivec3 ijk(int(d.index % nx), int((d.index / nx) % ny), int(d.index / (nx * ny)));
    const double v = ctValue(original.at(ijk.x, ijk.y, ijk.z), d.occupancy);
    std::visit([&](auto& px) { px[d.index] = std::decay_t<decltype(px[0])>(std::lround(v)); }, ctCopy.buffer());
    box.include(ijk);
}

VoxelBox BoneField::takeChanged() {
    const VoxelBox b = m_changed;
    m_changed = VoxelBox{};
    return b;
}

void BoneField::writeInto(Image& ctCopy, const Image& original, const VoxelBox& box, double airHu) const {
    if (box.empty()) return;
    if (ctCopy.geometry().dims != m_geometry.dims || original.geometry().dims != m_geometry.dims)
        throw Error("bone field: the CT copy is on another grid");
    const glm::ivec3 lo = glm::max(box.lo, glm::ivec3(0)), hi = glm::min(box.hi, m_geometry.dims - 1);
    std::visit(
        [&](auto& px) {
            using T = typename std::decay_t<decltype(px)>::value_type;
            for (int k = lo.z; k <= hi.z; ++k)
                for (int j = lo.y; j <= hi.y; ++j)
                    for (int i = lo.x; i <= hi.x; ++i) {
                        const std::size_t n = index(i, j, k);
                        px[n] = T(std::lround(ctValue(original.at(i, j, k), m_occ[n], airHu)));
                    }
        },
        ctCopy.buffer());
}

} // namespace trephine::drill
