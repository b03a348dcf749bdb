// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/mesh/tet_mesh.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <unordered_map>

namespace trephine {

double TetMesh::tetVolume(std::size_t t) const {
    const glm::ivec4 v = tets[t];
    const glm::dvec3 p0(positions[std::size_t(v.x)]);
    const glm::dmat3 d(glm::dvec3(positions[std::size_t(v.y)]) - p0, glm::dvec3(positions[std::size_t(v.z)]) - p0,
                       glm::dvec3(positions[std::size_t(v.w)]) - p0);
    return glm::determinant(d) / 6.0;
}

double TetMesh::totalVolume() const {
    double s = 0;
    for (std::size_t t = 0; t < tets.size(); ++t) s += tetVolume(t);
    return s;
}

void TetMesh::validate(const std::string& what, double minVolume) const {
    const auto n = std::int64_t(positions.size());
    for (std::size_t t = 0; t < tets.size(); ++t) {
        const glm::ivec4 v = tets[t];
        for (int a = 0; a < 4; ++a) {
            if (v[a] < 0 || v[a] >= n)
                throw Error(what + ": tet " + std::to_string(t) + " names vertex " + std::to_string(v[a]) +
                            ", out of range 0.." + std::to_string(n - 1));
            for (int b = 0; b < a; ++b)
                if (v[a] == v[b]) throw Error(what + ": tet " + std::to_string(t) + " repeats vertex " + std::to_string(v[a]));
        }
        const double vol = tetVolume(t);
        if (!(vol > minVolume))
            throw Error(what + ": tet " + std::to_string(t) + " has " + (vol < 0 ? "negative" : "zero") +
                        " volume (" + std::to_string(vol) + " mm³)");
    }
    if (!labels.empty() && labels.size() != tets.size()) throw Error(what + ": one label per tet expected");
    if (!volumeCoords.empty() && volumeCoords.size() != positions.size())
        throw Error(what + ": one volume coordinate per vertex expected");
}

std::size_t TetMesh::orientPositively() {
    std::size_t flipped = 0;
    for (std::size_t t = 0; t < tets.size(); ++t)
        if (tetVolume(t) < 0) {
            std::swap(tets[t].z, tets[t].w);
            ++flipped;
        }
    return flipped;
}

void TetMesh::buildTopology() {
    const auto n = std::int64_t(positions.size());
    struct Key {
        std::array<int, 3> v;
        bool operator==(const Key& o) const { return v == o.v; }
    };
    struct Hash {
        std::size_t operator()(const Key& k) const {
            return (std::size_t(k.v[0]) * 73856093u) ^ (std::size_t(k.v[1]) * 19349663u) ^ (std::size_t(k.v[2]) * 83492791u);
        }
    };
    std::unordered_map<Key, std::pair<int, int>, Hash> open; // face → (tet, local face)
    open.reserve(tets.size() * 2);
    neighbours.assign(tets.size(), glm::ivec4(-1));
    for (std::size_t t = 0; t < tets.size(); ++t) {
        for (int a = 0; a < 4; ++a)
            if (tets[t][a] < 0 || tets[t][a] >= n)
                throw Error("mesh: tet " + std::to_string(t) + " has an out-of-range vertex index");
        for (int f = 0; f < 4; ++f) {
            Key k{{tets[t][kTetFaces[f][0]], tets[t][kTetFaces[f][1]], tets[t][kTetFaces[f][2]]}};
            std::sort(k.v.begin(), k.v.end());
            auto it = open.find(k);
            if (it == open.end()) {
                open.emplace(k, std::make_pair(int(t), f));
            } else {
                const auto [ot, of] = it->second;
                if (ot < 0) throw Error("mesh: face shared by more than two tets (non-manifold) at tet " + std::to_string(t));
                neighbours[t][f] = ot;
                neighbours[std::size_t(ot)][of] = int(t);
                it->second = {-1, -1};
            }
        }
    }
    boundaryFaces.clear();
    for (std::size_t t = 0; t < tets.size(); ++t)
        for (int f = 0; f < 4; ++f)
            if (neighbours[t][f] < 0) boundaryFaces.push_back({std::int32_t(t), f});
}

TetMesh makeBoxMesh(int nx, int ny, int nz, const glm::vec3& size, const glm::vec3& origin) {
    if (nx < 1 || ny < 1 || nz < 1) throw Error("box mesh: at least one cube per axis");
    TetMesh m;
    const glm::vec3 h = size / glm::vec3(nx, ny, nz);
    auto vid = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
    for (int k = 0; k <= nz; ++k)
        for (int j = 0; j <= ny; ++j)
            for (int i = 0; i <= nx; ++i) m.positions.push_back(origin + glm::vec3(i, j, k) * h);
    // Kuhn split: the 6 paths from corner 0 to corner 7 through the cube's vertices.
    static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                for (const auto& p : perms) {
                    glm::ivec3 c(i, j, k);
                    glm::ivec4 t;
                    t[0] = vid(c.x, c.y, c.z);
                    for (int s = 0; s < 3; ++s) {
                        c[p[s]] += 1;
                        t[s + 1] = vid(c.x, c.y, c.z);
                    }
                    m.tets.push_back(t);
                }
    m.orientPositively();
    m.labels.assign(m.tets.size(), 0);
    m.buildTopology();
    return m;
}

std::vector<int> vertexValence(const TetMesh& m) {
    std::vector<int> v(m.positions.size(), 0);
    for (const glm::ivec4& t : m.tets)
        for (int a = 0; a < 4; ++a) ++v[std::size_t(t[a])];
    return v;
}

} // namespace trephine

namespace trephine {
namespace {
/// Spreads the low 10 bits of x so that two zero bits follow each.
std::uint32_t spread3(std::uint32_t x) {
    x &= 0x3ffu;
    x = (x | (x << 16)) & 0x030000ffu;
    x = (x | (x << 8)) & 0x0300f00fu;
    x = (x | (x << 4)) & 0x030c30c3u;
    x = (x | (x << 2)) & 0x09249249u;
    return x;
}
} // namespace

TetMesh reorderForLocality(const TetMesh& m, std::vector<int>* oldOfNew, int valenceWindow) {
    const std::size_t V = m.positions.size(), T = m.tets.size();
    glm::vec3 lo(3e38f), hi(-3e38f);
    for (const glm::vec3& p : m.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    const glm::vec3 ext = glm::max(hi - lo, glm::vec3(1e-6f));
    auto morton = [&](const glm::vec3& p) {
        const glm::vec3 q = glm::clamp((p - lo) / ext, glm::vec3(0.0f), glm::vec3(1.0f)) * 1023.0f;
        return spread3(std::uint32_t(q.x)) | (spread3(std::uint32_t(q.y)) << 1) | (spread3(std::uint32_t(q.z)) << 2);
    };
    std::vector<std::uint32_t> key(V);
    for (std::size_t v = 0; v < V; ++v) key[v] = morton(m.positions[v]);
    std::vector<int> order(V);
    for (std::size_t v = 0; v < V; ++v) order[v] = int(v);
    // Ties (two points in one cell of the code's grid) by position: the order depends on the
    // mesh, not on how it was numbered, so renumbering twice gives the same mesh.
    auto lexLess = [&](int a, int b) {
        const glm::vec3 &p = m.positions[std::size_t(a)], &q = m.positions[std::size_t(b)];
        return p.x != q.x ? p.x < q.x : p.y != q.y ? p.y < q.y : p.z < q.z;
    };
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        return key[std::size_t(a)] != key[std::size_t(b)] ? key[std::size_t(a)] < key[std::size_t(b)] : lexLess(a, b);
    });
    // Within each window of valenceWindow vertices in that order (a compact patch of the mesh),
    // by valence, highest first: a GPU's sliced-ELL gather pads every 32 consecutive nodes to the
    // largest valence among them, and a mesher's valences vary 4-60 from node to node (2.1-2.4
    // slots per element corner in Z-order alone, ~1.1 sorted).
    if (valenceWindow > 1) {
        const std::size_t window = std::size_t(valenceWindow);
        std::vector<int> valence(V, 0);
        for (const glm::ivec4& q : m.tets)
            for (int k = 0; k < 4; ++k) ++valence[std::size_t(q[k])];
        for (std::size_t w = 0; w < V; w += window)
            std::stable_sort(order.begin() + std::ptrdiff_t(w), order.begin() + std::ptrdiff_t(std::min(V, w + window)),
                             [&](int a, int b) { return valence[std::size_t(a)] > valence[std::size_t(b)]; });
    }
    std::vector<int> newOf(V);
    for (std::size_t k = 0; k < V; ++k) newOf[std::size_t(order[k])] = int(k);
    TetMesh r;
    r.positions.resize(V);
    for (std::size_t k = 0; k < V; ++k) r.positions[k] = m.positions[std::size_t(order[k])];
    if (m.volumeCoords.size() == V) {
        r.volumeCoords.resize(V);
        for (std::size_t k = 0; k < V; ++k) r.volumeCoords[k] = m.volumeCoords[std::size_t(order[k])];
    }
    std::vector<std::uint32_t> tkey(T);
    for (std::size_t t = 0; t < T; ++t) {
        const glm::ivec4 q = m.tets[t];
        tkey[t] = morton(0.25f * (m.positions[std::size_t(q.x)] + m.positions[std::size_t(q.y)] + m.positions[std::size_t(q.z)] +
                                  m.positions[std::size_t(q.w)]));
    }
    std::vector<int> torder(T);
    for (std::size_t t = 0; t < T; ++t) torder[t] = int(t);
    // Tets by their centroid's code, ties by their sorted new corner indices (numbering-independent).
    auto corners = [&](int t) {
        const glm::ivec4 q = m.tets[std::size_t(t)];
        std::array<int, 4> c{newOf[std::size_t(q.x)], newOf[std::size_t(q.y)], newOf[std::size_t(q.z)], newOf[std::size_t(q.w)]};
        std::sort(c.begin(), c.end());
        return c;
    };
    std::sort(torder.begin(), torder.end(), [&](int a, int b) {
        return tkey[std::size_t(a)] != tkey[std::size_t(b)] ? tkey[std::size_t(a)] < tkey[std::size_t(b)] : corners(a) < corners(b);
    });
    r.tets.resize(T);
    for (std::size_t k = 0; k < T; ++k) {
        const glm::ivec4 q = m.tets[std::size_t(torder[k])];
        r.tets[k] = {newOf[std::size_t(q.x)], newOf[std::size_t(q.y)], newOf[std::size_t(q.z)], newOf[std::size_t(q.w)]};
    }
    if (m.labels.size() == T) {
        r.labels.resize(T);
        for (std::size_t k = 0; k < T; ++k) r.labels[k] = m.labels[std::size_t(torder[k])];
    }
    if (!m.neighbours.empty() || !m.boundaryFaces.empty()) r.buildTopology();
    if (oldOfNew) *oldOfNew = order;
    return r;
}

double meanTetIndexSpan(const TetMesh& m) {
    if (m.tets.empty()) return 0;
    double sum = 0;
    for (const glm::ivec4& q : m.tets) sum += double(std::max(std::max(q.x, q.y), std::max(q.z, q.w)) - std::min(std::min(q.x, q.y), std::min(q.z, q.w)));
    return sum / double(m.tets.size());
}

} // namespace trephine
