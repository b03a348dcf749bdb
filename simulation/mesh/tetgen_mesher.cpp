// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/mesh/tetgen_mesher.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <iomanip>
#include <sstream>

#define TETLIBRARY
#include <tetgen.h>

namespace trephine {

namespace {

const char* tetgenError(int code) {
    switch (code) {
    case 1: return "out of memory";
    case 2: return "internal error (a TetGen bug)";
    case 3: return "self-intersections in the surface";
    case 4: return "a very small input feature (faces or edges nearly touching)";
    case 5: return "two very close input facets";
    case 10: return "an input error (bad or inconsistent facets)";
    default: return "an unknown failure";
    }
}

double enclosedVolume(const SurfaceMesh& s) {
    double v = 0;
    for (const glm::ivec3& t : s.triangles)
        v += glm::dot(s.points[std::size_t(t.x)], glm::cross(s.points[std::size_t(t.y)], s.points[std::size_t(t.z)])) / 6.0;
    return std::abs(v);
}

TetMesh runTetgen(const SurfaceMesh& s, double maxVolume, const TetgenOptions& opt) {
    tetgenio in, out;
    in.firstnumber = 0;
    in.numberofpoints = int(s.points.size());
    in.pointlist = new REAL[s.points.size() * 3];
    for (std::size_t i = 0; i < s.points.size(); ++i)
        for (int k = 0; k < 3; ++k) in.pointlist[i * 3 + std::size_t(k)] = s.points[i][k];
    in.numberoffacets = int(s.triangles.size());
    in.facetlist = new tetgenio::facet[s.triangles.size()];
    for (std::size_t f = 0; f < s.triangles.size(); ++f) {
        tetgenio::facet& fa = in.facetlist[f];
        tetgenio::init(&fa);
        fa.numberofpolygons = 1;
        fa.polygonlist = new tetgenio::polygon[1];
        tetgenio::init(&fa.polygonlist[0]);
        fa.polygonlist[0].numberofvertices = 3;
        fa.polygonlist[0].vertexlist = new int[3]{s.triangles[f].x, s.triangles[f].y, s.triangles[f].z};
    }
    // TetGen 1.5 can crash (rather than report) on a self-intersecting surface: check first
    // ('d' only detects, in about a tenth of a second).
    {
        tetgenio check;
        char dsw[] = "dQ";
        try {
            tetrahedralize(dsw, &in, &check);
        } catch (int code) {
            throw Error(std::string("TetGen rejected the surface: ") + tetgenError(code) + " (step: self-intersection check)");
        }
        if (check.numberoftrifaces > 0)
            throw Error("TetGen rejected the surface: self-intersections (" + std::to_string(check.numberoftrifaces) +
                        " intersecting faces; step: self-intersection check)");
    }
    char sw[128];
    // p: PLC, q: quality, a: volume bound, A: region attributes (cavities separable), Q: quiet.
    std::snprintf(sw, sizeof sw, "pq%.3g/%.3ga%.6gAQ", opt.radiusEdgeRatio, opt.minDihedralDeg, maxVolume);
    try {
        tetrahedralize(sw, &in, &out);
    } catch (int code) {
        throw Error(std::string("TetGen rejected the surface: ") + tetgenError(code) + " (step: tetrahedralize, switches " + sw + ")");
    }
    if (out.numberoftetrahedra <= 0) throw Error("TetGen produced no tetrahedra (step: tetrahedralize)");
    TetMesh m;
    m.positions.resize(std::size_t(out.numberofpoints));
    for (std::size_t i = 0; i < m.positions.size(); ++i)
        m.positions[i] = glm::vec3(out.pointlist[i * 3], out.pointlist[i * 3 + 1], out.pointlist[i * 3 + 2]);
    m.tets.resize(std::size_t(out.numberoftetrahedra));
    m.labels.assign(m.tets.size(), 0);
    for (std::size_t t = 0; t < m.tets.size(); ++t) {
        for (int k = 0; k < 4; ++k) m.tets[t][k] = out.tetrahedronlist[t * std::size_t(out.numberofcorners) + std::size_t(k)];
        // Region number (regions are the parts the closed surfaces separate), kept in the label
        // until the caller has chosen the regions inside the domain.
        if (out.numberoftetrahedronattributes > 0)
            m.labels[t] = std::uint8_t(std::min(255.0, out.tetrahedronattributelist[t * std::size_t(out.numberoftetrahedronattributes)]));
    }
    return m;
}

double dihedral(const glm::dvec3& n1, const glm::dvec3& n2) {
    // Interior dihedral angle between two faces with outward normals n1, n2.
    return std::acos(std::clamp(-glm::dot(glm::normalize(n1), glm::normalize(n2)), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

} // namespace

void removeUnusedVertices(TetMesh& m) {
    std::vector<int> map(m.positions.size(), -1);
    int next = 0;
    for (const glm::ivec4& t : m.tets)
        for (int k = 0; k < 4; ++k)
            if (map[std::size_t(t[k])] < 0) map[std::size_t(t[k])] = next++;
    std::vector<glm::vec3> pos(static_cast<std::size_t>(next));
    std::vector<glm::vec3> vc(m.volumeCoords.empty() ? 0 : static_cast<std::size_t>(next));
    for (std::size_t i = 0; i < map.size(); ++i)
        if (map[i] >= 0) {
            pos[std::size_t(map[i])] = m.positions[i];
            if (!vc.empty()) vc[std::size_t(map[i])] = m.volumeCoords[i];
        }
    for (glm::ivec4& t : m.tets)
        for (int k = 0; k < 4; ++k) t[k] = map[std::size_t(t[k])];
    m.positions = std::move(pos);
    m.volumeCoords = std::move(vc);
}

TetMesh tetrahedralizeSurface(const SurfaceMesh& s, const TetgenOptions& opt,
                              const std::function<bool(const glm::dvec3&)>& inside,
                              const std::function<void(double, const std::string&)>& progress) {
    if (s.triangles.size() < 4 || s.points.size() < 4) throw Error("meshing: the surface is empty or degenerate");
    if (opt.targetTets < 10) throw Error("meshing: at least 10 tets must be requested");
    const double V = enclosedVolume(s);
    if (!(V > 0)) throw Error("meshing: the surface encloses no volume");
    // TetGen's quality refinement leaves most tets under the bound: start a little above the mean.
    double a = opt.maxVolume > 0 ? opt.maxVolume : 1.3 * V / opt.targetTets;
    TetMesh best;
    double bestErr = 1e30;
    const int passes = opt.maxVolume > 0 ? 1 : opt.maxPasses;
    for (int pass = 0; pass < passes; ++pass) {
        if (progress) progress(double(pass) / passes, "TetGen pass " + std::to_string(pass + 1));
        TetMesh m = runTetgen(s, a, opt);
        if (inside) {
            // Drop the regions TetGen filled that lie outside the domain (internal cavities): a
            // region is kept when most of its tets' centroids are inside.
            std::map<int, std::pair<std::size_t, std::size_t>> votes; // region → (inside, all)
            for (std::size_t t = 0; t < m.tets.size(); ++t) {
                glm::dvec3 c(0);
                for (int k = 0; k < 4; ++k) c += glm::dvec3(m.positions[std::size_t(m.tets[t][k])]) * 0.25;
                auto& v = votes[m.labels[t]];
                v.first += inside(c) ? 1 : 0;
                ++v.second;
            }
            std::vector<glm::ivec4> keep;
            keep.reserve(m.tets.size());
            for (std::size_t t = 0; t < m.tets.size(); ++t) {
                const auto& v = votes[m.labels[t]];
                if (2 * v.first > v.second) keep.push_back(m.tets[t]);
            }
            m.tets = std::move(keep);
            removeUnusedVertices(m);
        }
        const double err = std::abs(double(m.tets.size()) - opt.targetTets) / opt.targetTets;
        if (err < bestErr) bestErr = err, best = std::move(m);
        if (bestErr <= 0.08) break;
        a *= double(best.tets.size()) / opt.targetTets; // more tets than asked: allow bigger ones
    }
    if (best.tets.empty()) throw Error("meshing: no tetrahedra left inside the domain");
    best.orientPositively();
    best.labels.assign(best.tets.size(), 0);
    best.buildTopology();
    best.validate("TetGen mesh");
    if (progress) progress(1.0, "meshed: " + std::to_string(best.tets.size()) + " tets");
    return best;
}

MeshQuality meshQuality(const TetMesh& m) {
    MeshQuality q;
    q.tets = m.tets.size();
    q.vertices = m.positions.size();
    q.boundaryFaces = m.boundaryFaces.size();
    q.minDihedralDeg = 180, q.maxDihedralDeg = 0, q.minVolume = 1e300, q.maxVolume = 0;
    for (std::size_t t = 0; t < m.tets.size(); ++t) {
        glm::dvec3 p[4];
        for (int k = 0; k < 4; ++k) p[k] = glm::dvec3(m.positions[std::size_t(m.tets[t][k])]);
        const double vol = m.tetVolume(t);
        q.totalVolume += vol;
        q.minVolume = std::min(q.minVolume, vol), q.maxVolume = std::max(q.maxVolume, vol);
        glm::dvec3 n[4];
        for (int f = 0; f < 4; ++f)
            n[f] = glm::cross(p[kTetFaces[f][1]] - p[kTetFaces[f][0]], p[kTetFaces[f][2]] - p[kTetFaces[f][0]]);
        double tmin = 180, tmax = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = a + 1; b < 4; ++b) {
                const double d = dihedral(n[a], n[b]);
                tmin = std::min(tmin, d), tmax = std::max(tmax, d);
            }
        q.minDihedralDeg = std::min(q.minDihedralDeg, tmin), q.maxDihedralDeg = std::max(q.maxDihedralDeg, tmax);
        if (tmin < 5 || tmax > 175) ++q.slivers;
        // Radius–edge ratio: circumradius / shortest edge.
        const glm::dvec3 a = p[1] - p[0], b = p[2] - p[0], c = p[3] - p[0];
        const double det = 2.0 * glm::dot(a, glm::cross(b, c));
        const glm::dvec3 cc = (glm::dot(a, a) * glm::cross(b, c) + glm::dot(b, b) * glm::cross(c, a) + glm::dot(c, c) * glm::cross(a, b)) / det;
        double shortest = 1e300;
        for (int i = 0; i < 4; ++i)
            for (int j = i + 1; j < 4; ++j) shortest = std::min(shortest, glm::length(p[i] - p[j]));
        q.maxRadiusEdge = std::max(q.maxRadiusEdge, glm::length(cc) / shortest);
    }
    // Boundary surface: edges, manifoldness, Euler characteristic.
    std::map<std::pair<int, int>, int> edges;
    std::vector<char> onBoundary(m.positions.size(), 0);
    for (const BoundaryFace& bf : m.boundaryFaces) {
        const glm::ivec4 t = m.tets[std::size_t(bf.tet)];
        int v[3];
        for (int k = 0; k < 3; ++k) v[k] = t[kTetFaces[bf.face][k]], onBoundary[std::size_t(v[k])] = 1;
        for (int k = 0; k < 3; ++k) ++edges[{std::min(v[k], v[(k + 1) % 3]), std::max(v[k], v[(k + 1) % 3])}];
    }
    q.boundaryManifold = !edges.empty();
    for (const auto& [e, n] : edges) q.boundaryManifold &= n == 2;
    const long long Vb = std::count(onBoundary.begin(), onBoundary.end(), 1);
    q.eulerCharacteristic = int(Vb - (long long)edges.size() + (long long)m.boundaryFaces.size());
    return q;
}

std::string MeshQuality::text() const {
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(2);
    s << "tets:              " << tets << "\n"
      << "vertices:          " << vertices << "\n"
      << "boundary faces:    " << boundaryFaces << " (closed 2-manifold: " << (boundaryManifold ? "yes" : "NO")
      << ", Euler characteristic " << eulerCharacteristic << ")\n"
      << "dihedral angles:   " << minDihedralDeg << " .. " << maxDihedralDeg << " deg\n"
      << "radius-edge ratio: max " << maxRadiusEdge << "\n"
      << "tet volumes:       " << std::scientific << std::setprecision(3) << minVolume << " .. " << maxVolume
      << " mm^3, total " << totalVolume << " mm^3\n"
      << "slivers:           " << slivers << " (a dihedral angle < 5 or > 175 deg)\n";
    return s.str();
}

} // namespace trephine
