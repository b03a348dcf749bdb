// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/mesh/mesh_io.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "simulation/common/atomic_file.h"

namespace trephine {

namespace {

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

/// Lines of a TetGen file without comments and blank lines, with their line numbers.
std::vector<std::pair<int, std::string>> contentLines(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw Error(path + ": file not found");
    std::vector<std::pair<int, std::string>> out;
    std::string line;
    int no = 0;
    while (std::getline(f, line)) {
        ++no;
        if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        out.emplace_back(no, line);
    }
    return out;
}

} // namespace

void writeTetgenMesh(const TetMesh& m, const std::string& base) {
    const bool vc = m.volumeCoords.size() == m.positions.size() && !m.positions.empty();
    std::ostringstream node, ele, face;
    node << "# Trephine mesh: positions in LPS mm" << (vc ? "; attributes = MRI voxel-index coordinates" : "") << "\n";
    node << m.positions.size() << " 3 " << (vc ? 3 : 0) << " 0\n";
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        node << i << " " << fmt(m.positions[i].x) << " " << fmt(m.positions[i].y) << " " << fmt(m.positions[i].z);
        if (vc) node << " " << fmt(m.volumeCoords[i].x) << " " << fmt(m.volumeCoords[i].y) << " " << fmt(m.volumeCoords[i].z);
        node << "\n";
    }
    ele << m.tets.size() << " 4 1\n";
    for (std::size_t t = 0; t < m.tets.size(); ++t)
        ele << t << " " << m.tets[t].x << " " << m.tets[t].y << " " << m.tets[t].z << " " << m.tets[t].w << " "
            << int(m.labels.empty() ? 0 : m.labels[t]) << "\n";
    face << m.boundaryFaces.size() << " 0\n";
    for (std::size_t i = 0; i < m.boundaryFaces.size(); ++i) {
        const glm::ivec4 t = m.tets[std::size_t(m.boundaryFaces[i].tet)];
        const int* f = kTetFaces[m.boundaryFaces[i].face];
        face << i << " " << t[f[0]] << " " << t[f[1]] << " " << t[f[2]] << "\n";
    }
    writeTextAtomically(base + ".node", node.str());
    writeTextAtomically(base + ".ele", ele.str());
    writeTextAtomically(base + ".face", face.str());
}

TetMesh readTetgenMesh(const std::string& base) {
    TetMesh m;
    const std::string nodePath = base + ".node", elePath = base + ".ele";
    auto nodes = contentLines(nodePath);
    if (nodes.empty()) throw Error(nodePath + ": empty");
    long long n = 0;
    int dim = 0, attrs = 0, markers = 0;
    {
        std::istringstream h(nodes[0].second);
        if (!(h >> n >> dim >> attrs >> markers) || n <= 0 || dim != 3 || attrs < 0 || n > 100000000)
            throw Error(nodePath + ":" + std::to_string(nodes[0].first) + ": bad header (expected '<points> 3 <attributes> <markers>')");
    }
    if (std::size_t(n) + 1 > nodes.size()) throw Error(nodePath + ": header announces " + std::to_string(n) + " points, the file has fewer");
    int first = 0;
    m.positions.resize(std::size_t(n));
    if (attrs >= 3) m.volumeCoords.resize(std::size_t(n));
    for (long long i = 0; i < n; ++i) {
        std::istringstream l(nodes[std::size_t(i) + 1].second);
        long long id;
        glm::dvec3 p, a;
        if (!(l >> id >> p.x >> p.y >> p.z)) throw Error(nodePath + ":" + std::to_string(nodes[std::size_t(i) + 1].first) + ": malformed point");
        if (i == 0) first = int(id);
        if (id != i + first) throw Error(nodePath + ":" + std::to_string(nodes[std::size_t(i) + 1].first) + ": points out of order");
        m.positions[std::size_t(i)] = glm::vec3(p);
        if (attrs >= 3) {
            if (!(l >> a.x >> a.y >> a.z)) throw Error(nodePath + ":" + std::to_string(nodes[std::size_t(i) + 1].first) + ": missing attributes");
            m.volumeCoords[std::size_t(i)] = glm::vec3(a);
        }
    }
    auto eles = contentLines(elePath);
    if (eles.empty()) throw Error(elePath + ": empty");
    long long ne = 0;
    int corners = 0, regionAttr = 0;
    {
        std::istringstream h(eles[0].second);
        if (!(h >> ne >> corners) || ne <= 0 || corners != 4 || ne > 500000000)
            throw Error(elePath + ":" + std::to_string(eles[0].first) + ": bad header (expected '<tets> 4 <attribute>')");
        h >> regionAttr;
    }
    if (std::size_t(ne) + 1 > eles.size()) throw Error(elePath + ": header announces " + std::to_string(ne) + " tets, the file has fewer");
    m.tets.resize(std::size_t(ne));
    m.labels.assign(std::size_t(ne), 0);
    for (long long t = 0; t < ne; ++t) {
        const auto& [lineNo, text] = eles[std::size_t(t) + 1];
        std::istringstream l(text);
        long long id, v[4];
        if (!(l >> id >> v[0] >> v[1] >> v[2] >> v[3])) throw Error(elePath + ":" + std::to_string(lineNo) + ": malformed tet");
        for (int k = 0; k < 4; ++k) {
            const long long vi = v[k] - first;
            if (vi < 0 || vi >= n)
                throw Error(elePath + ":" + std::to_string(lineNo) + ": vertex index " + std::to_string(v[k]) + " out of range");
            m.tets[std::size_t(t)][k] = int(vi);
        }
        int label = 0;
        if (regionAttr && (l >> label)) m.labels[std::size_t(t)] = std::uint8_t(std::clamp(label, 0, 255));
    }
    m.validate(elePath);
    m.buildTopology();
    return m;
}

} // namespace trephine
