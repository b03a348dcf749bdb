// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/tetray/tetray.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "simulation/image/min_max_bricks.h"
#include "viewer/tetray/host_volume.h"

namespace trephine::tetray {

PreparedMesh prepareMesh(const TetMesh& mesh) {
    if (mesh.tets.empty()) throw Error("tetray: the mesh has no tetrahedra");
    if (mesh.volumeCoords.size() != mesh.positions.size())
        throw Error("tetray: the mesh has no volume coordinates (" + std::to_string(mesh.volumeCoords.size()) + " for " +
                    std::to_string(mesh.positions.size()) + " vertices)");
    if (mesh.neighbours.size() != mesh.tets.size()) throw Error("tetray: the mesh has no topology (call buildTopology)");
    PreparedMesh p;
    p.rest = mesh.positions;
    p.vol = mesh.volumeCoords;
    p.tets = mesh.tets;
    const std::size_t nt = mesh.tets.size();
    p.nb.assign(nt, glm::ivec4(-1));
    p.volToBary.resize(nt);
    p.restA.resize(nt);
    p.restVolume.resize(nt);
    for (std::size_t t = 0; t < nt; ++t) {
        const glm::ivec4 v = mesh.tets[t];
        for (int f = 0; f < 4; ++f) {
            const int n = mesh.neighbours[t][f];
            if (n < 0) continue;
            int back = -1;
            for (int g = 0; g < 4; ++g)
                if (mesh.neighbours[std::size_t(n)][g] == int(t)) back = g;
            if (back < 0) throw Error("tetray: inconsistent neighbours at tet " + std::to_string(t));
            p.nb[t][f] = (n << 2) | back;
        }
        const glm::vec3 u0 = p.vol[std::size_t(v.x)];
        const glm::mat3 DV(p.vol[std::size_t(v.y)] - u0, p.vol[std::size_t(v.z)] - u0, p.vol[std::size_t(v.w)] - u0);
        const glm::vec3 w0 = p.rest[std::size_t(v.x)];
        const glm::mat3 DW(p.rest[std::size_t(v.y)] - w0, p.rest[std::size_t(v.z)] - w0, p.rest[std::size_t(v.w)] - w0);
        const float dv = glm::determinant(DV), dw = glm::determinant(DW);
        p.volToBary[t] = std::abs(dv) > 0.0f ? glm::inverse(DV) : glm::mat3(0.0f);
        p.restA[t] = std::abs(dw) > 0.0f ? DV * glm::inverse(DW) : glm::mat3(1.0f);
        p.restVolume[t] = std::abs(dw) / 6.0f;
    }
    p.bfaces.reserve(mesh.boundaryFaces.size());
    for (const BoundaryFace& b : mesh.boundaryFaces) p.bfaces.push_back({b.tet, b.face});
    p.incOffset.assign(mesh.positions.size() + 1, 0);
    for (const glm::ivec4& t : mesh.tets)
        for (int a = 0; a < 4; ++a) ++p.incOffset[std::size_t(t[a]) + 1];
    for (std::size_t i = 1; i < p.incOffset.size(); ++i) p.incOffset[i] += p.incOffset[i - 1];
    p.incTets.resize(std::size_t(p.incOffset.back()));
    std::vector<int> fill(p.incOffset.begin(), p.incOffset.end() - 1);
    for (std::size_t t = 0; t < nt; ++t)
        for (int a = 0; a < 4; ++a) p.incTets[std::size_t(fill[std::size_t(mesh.tets[t][a])]++)] = int(t);
    return p;
}

MeshView hostView(const PreparedMesh& p, const std::vector<glm::vec3>* positions, const std::vector<glm::mat3>* tetA) {
    MeshView m;
    m.rest = p.rest.data();
    m.positions = positions ? positions->data() : nullptr;
    m.vol = p.vol.data();
    m.tets = p.tets.data();
    m.nb = p.nb.data();
    m.volToBary = p.volToBary.data();
    m.tetA = tetA ? tetA->data() : p.restA.data();
    m.bfaces = p.bfaces.data();
    m.boundaryCount = int(p.bfaces.size());
    m.tetCount = int(p.tets.size());
    m.vertexCount = int(p.rest.size());
    return m;
}

std::vector<glm::vec4> TransferFunction::table(int size) const {
    if (points.empty()) throw Error("transfer function: no control points");
    for (std::size_t i = 1; i < points.size(); ++i)
        if (!(points[i].value > points[i - 1].value))
            throw Error("transfer function: control point values must increase (point " + std::to_string(i) + ")");
    std::vector<glm::vec4> t(std::size_t(std::max(size, 2)));
    for (std::size_t i = 0; i < t.size(); ++i) {
        const float v = lo() + (hi() - lo()) * float(i) / float(t.size() - 1);
        std::size_t k = 0;
        while (k + 2 < points.size() && points[k + 1].value < v) ++k;
        const Point& a = points[k];
        const Point& b = points[std::min(k + 1, points.size() - 1)];
        const float f = b.value > a.value ? std::clamp((v - a.value) / (b.value - a.value), 0.0f, 1.0f) : 0.0f;
        t[i] = glm::vec4(glm::mix(a.colour, b.colour, f), a.opacity + (b.opacity - a.opacity) * f);
    }
    return t;
}

Camera lookAt(const glm::vec3& eye, const glm::vec3& target, const glm::vec3& up, float fovYDeg, int width, int height) {
    Camera c;
    c.eye = eye;
    c.forward = glm::normalize(target - eye);
    c.right = glm::normalize(glm::cross(c.forward, up));
    c.up = glm::cross(c.right, c.forward);
    c.tanHalfFovY = std::tan(glm::radians(fovYDeg) * 0.5f);
    c.width = width;
    c.height = height;
    return c;
}

double psnr(const Image& a, const Image& b) {
    if (a.width != b.width || a.height != b.height) throw Error("psnr: images differ in size");
    double se = 0.0;
    for (std::size_t i = 0; i < a.rgba.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const double d = double(std::clamp(a.rgba[i][c], 0.0f, 1.0f)) - double(std::clamp(b.rgba[i][c], 0.0f, 1.0f));
            se += d * d;
        }
    const double mse = se / (3.0 * double(a.rgba.size()));
    return mse <= 1e-20 ? 200.0 : 10.0 * std::log10(1.0 / mse);
}

void writePpm(const Image& img, const std::string& path, const glm::vec3& bg) {
    std::ofstream f(path, std::ios::binary);
    if (!f) throw Error("cannot write " + path);
    f << "P6\n" << img.width << " " << img.height << "\n255\n";
    for (const glm::vec4& p : img.rgba) {
        const glm::vec3 c = glm::vec3(p) + (1.0f - p.w) * bg;
        for (int k = 0; k < 3; ++k) f.put(char(std::clamp(int(std::lround(c[k] * 255.0f)), 0, 255)));
    }
}

namespace {

class CpuRenderer final : public Renderer {
  public:
    const char* name() const override { return "cpu"; }
    void setMesh(const PreparedMesh& mesh) override {
        m_mesh = mesh;
        m_positions.clear();
        m_disp = nullptr;
        m_classifier.setMesh(mesh);
    }
    void setVolume(const std::vector<float>& voxels, const glm::ivec3& dims) override {
        if (std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z) != voxels.size() || dims.x < 1 || dims.y < 1 || dims.z < 1)
            throw Error("tetray: volume size does not match its dimensions");
        m_voxels = voxels;
        m_dims = dims;
        m_classifier.setVolume(voxels, dims);
    }
    void setTransferFunction(const TransferFunction& tf) override {
        m_table = tf.table();
        m_lo = tf.lo();
        m_hi = tf.hi();
    }
    void setStyles(const std::optional<StyleView>& styles) override { m_styles = styles; }
    void setPositions(const std::vector<glm::vec3>& world) override {
        if (world.size() != m_mesh.rest.size()) throw Error("tetray: positions do not match the mesh's vertices");
        m_positions = world;
        m_disp = nullptr;
    }
    void setDisplacementBuffer(const glm::dvec3* u, double scale) override {
        m_positions.clear();
        m_disp = u;
        m_dispScale = scale;
    }
    void render(const Camera& cam, const Params& p, Image& out, const std::vector<float>* opaque) override {
        if (m_mesh.tets.empty()) throw Error("tetray: no mesh set");
        if (m_voxels.empty()) throw Error("tetray: no volume set");
        if (m_table.empty()) throw Error("tetray: no transfer function set");
        if (cam.width < 1 || cam.height < 1) throw Error("tetray: empty viewport");
        const auto start = std::chrono::steady_clock::now();
        const int nt = int(m_mesh.tets.size()), nv = int(m_mesh.rest.size());
        MeshView m = view();
        m_tetA.resize(std::size_t(nt));
#pragma omp parallel for schedule(static)
        for (int t = 0; t < nt; ++t) m_tetA[std::size_t(t)] = tetAffine(m, t, m_mesh.restA[std::size_t(t)]);
        m.tetA = m_tetA.data();
        if (const std::vector<float>* sc = m_styles ? nullptr : m_classifier.scales(m_table, m_lo, m_hi, p)) m.tetStep = sc->data();
        if (p.smoothGradient) {
            m_vertA.resize(std::size_t(nv));
#pragma omp parallel for schedule(static)
            for (int v = 0; v < nv; ++v)
                m_vertA[std::size_t(v)] =
                    vertexAffine(m_tetA.data(), m_mesh.restVolume.data(), m_mesh.incOffset.data(), m_mesh.incTets.data(), v);
            m.vertA = m_vertA.data();
        }
        const int npix = cam.width * cam.height;
        const int slotCount = p.arbitraryOrientation ? 2 * p.layers : p.layers;
        m_layers.assign(std::size_t(slotCount) * std::size_t(npix), kEmptyLayer);
#pragma omp parallel for schedule(dynamic, 64)
        for (int f = 0; f < m.boundaryCount; ++f) rasterizeBoundaryFace(m, cam, f, slotCount, p.arbitraryOrientation, m_layers.data());

        const HostVolume vol{m_voxels.data(), m_dims.x, m_dims.y, m_dims.z};
        StyleView sv;
        const TransferView tf = transferView(cam, sv);
        out.width = cam.width;
        out.height = cam.height;
        out.rgba.assign(std::size_t(npix), glm::vec4(0.0f));
        out.depth.assign(std::size_t(npix), 3.0e38f);
        long long traced = 0, skipped = 0, tets = 0, samples = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : traced, skipped, tets, samples)
        for (int y = 0; y < cam.height; ++y)
            for (int x = 0; x < cam.width; ++x) {
                const int pix = y * cam.width + x;
                const std::uint64_t first = m_layers[std::size_t(pix)];
                if (first == kEmptyLayer) continue;
                const float maxDepth = opaque ? (*opaque)[std::size_t(pix)] : 3.0e38f;
                if (orderedBitsToFloat(std::uint32_t(first >> 32)) >= maxDepth) { ++skipped; continue; }
                const PixelResult r = renderPixel(m, vol, tf, p, cam, m_layers.data(), x, y, maxDepth);
                out.rgba[std::size_t(pix)] = r.rgba;
                out.depth[std::size_t(pix)] = r.depth;
                ++traced;
                tets += r.tets;
                samples += r.samples;
            }
        out.pixelsTraced = traced;
        out.pixelsSkipped = skipped;
        out.tetsPerTracedRay = traced ? double(tets) / double(traced) : 0.0;
        out.samplesPerTracedRay = traced ? double(samples) / double(traced) : 0.0;
        out.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }

    void renderStraight(const StraightSetup& s, const Camera& cam, const Params& p, Image& out) override {
        if (m_table.empty()) throw Error("tetray: no transfer function set");
        const auto start = std::chrono::steady_clock::now();
        const HostVolume vol = s.sampleGrid ? HostVolume{m_grid.data(), m_gridGeom.dims.x, m_gridGeom.dims.y, m_gridGeom.dims.z}
                                            : HostVolume{m_voxels.data(), m_dims.x, m_dims.y, m_dims.z};
        if (!vol.data) throw Error("tetray: nothing to sample (no volume or no resampled grid)");
        StyleView sv;
        const TransferView tf = transferView(cam, sv);
        out.width = cam.width;
        out.height = cam.height;
        out.rgba.assign(std::size_t(cam.width) * std::size_t(cam.height), glm::vec4(0.0f));
        out.depth.assign(out.rgba.size(), 3.0e38f);
        long long samples = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : samples)
        for (int y = 0; y < cam.height; ++y)
            for (int x = 0; x < cam.width; ++x) {
                const PixelResult r = withStraightMap(s, [&](const auto& map) {
                    return renderStraightPixel(map, vol, tf, p, cam, s.bmin, s.bmax, s.worldStep, x, y, 3.0e38f);
                });
                out.rgba[std::size_t(y * cam.width + x)] = r.rgba;
                out.depth[std::size_t(y * cam.width + x)] = r.depth;
                samples += r.samples;
            }
        out.samplesPerTracedRay = double(samples) / double(out.rgba.size());
        out.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    double resampleGrid(const GridGeometry& g) override {
        const auto start = std::chrono::steady_clock::now();
        m_gridGeom = g;
        m_grid.assign(std::size_t(g.dims.x) * std::size_t(g.dims.y) * std::size_t(g.dims.z), 0.0f);
        MeshView m = view();
        const HostVolume vol{m_voxels.data(), m_dims.x, m_dims.y, m_dims.z};
        // Tets write disjoint voxels except on shared faces, where both write the same value.
#pragma omp parallel for schedule(dynamic, 256)
        for (int t = 0; t < int(m_mesh.tets.size()); ++t) resampleTet(m, vol, t, g, m_grid.data());
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }

  private:
    /// The transfer function, with the styles' eye basis taken from this frame's camera.
    TransferView transferView(const Camera& cam, StyleView& sv) const {
        TransferView tf{m_table.data(), int(m_table.size()), m_lo, m_hi};
        if (m_styles) {
            sv = *m_styles;
            sv.eyeRight = cam.right;
            sv.eyeUp = cam.up;
            sv.eyeBack = -cam.forward;
            tf.styles = &sv;
        }
        return tf;
    }
    MeshView view() const {
        MeshView m = hostView(m_mesh, m_positions.empty() ? nullptr : &m_positions);
        m.disp = m_disp;
        m.dispScale = m_dispScale;
        return m;
    }
    std::vector<float> m_grid;
    GridGeometry m_gridGeom;
    PreparedMesh m_mesh;
    std::vector<glm::vec3> m_positions;
    const glm::dvec3* m_disp = nullptr;
    double m_dispScale = 1000.0;
    std::vector<float> m_voxels;
    glm::ivec3 m_dims{0};
    std::vector<glm::vec4> m_table;
    float m_lo = 0, m_hi = 1;
    std::vector<glm::mat3> m_tetA, m_vertA;
    std::optional<StyleView> m_styles;
    std::vector<std::uint64_t> m_layers;
    TetClassifier m_classifier;
};

} // namespace

std::unique_ptr<Renderer> makeCpuRenderer() { return std::make_unique<CpuRenderer>(); }

#if !defined(TREPHINE_HAVE_CUDA)
std::unique_ptr<Renderer> makeCudaRenderer() { return nullptr; }
std::string cudaRendererDevice() { return {}; }
#endif

void TetClassifier::setMesh(const PreparedMesh& mesh) {
    const std::size_t nt = mesh.tets.size();
    m_lo.resize(nt);
    m_hi.resize(nt);
    for (std::size_t t = 0; t < nt; ++t) {
        const glm::ivec4 v = mesh.tets[t];
        glm::vec3 lo(3e38f), hi(-3e38f);
        for (int i = 0; i < 4; ++i) {
            lo = glm::min(lo, mesh.vol[std::size_t(v[i])]);
            hi = glm::max(hi, mesh.vol[std::size_t(v[i])]);
        }
        m_lo[t] = lo;
        m_hi[t] = hi;
    }
    m_rangesValid = false;
    m_key = {};
}

void TetClassifier::setVolume(const std::vector<float>& voxels, const glm::ivec3& dims) {
    m_dims = dims;
    m_brickDims = brickGridDims(dims);
    m_bricks.assign(2 * std::size_t(m_brickDims.x) * std::size_t(m_brickDims.y) * std::size_t(m_brickDims.z), 0.0f);
#pragma omp parallel for schedule(static)
    for (int bz = 0; bz < m_brickDims.z; ++bz)
        scanMinMaxBricks(voxels.data(), dims, glm::ivec3(0, 0, bz), glm::ivec3(m_brickDims.x - 1, m_brickDims.y - 1, bz), m_bricks.data());
    m_rangesValid = false;
    m_key = {};
}

const std::vector<glm::vec2>& TetClassifier::ranges() {
    if (m_lo.empty() || m_bricks.empty()) throw Error("tetray: classifying tets needs a mesh and a volume");
    if (m_rangesValid) return m_ranges;
    const std::size_t nt = m_lo.size();
    m_ranges.resize(nt);
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t t = 0; t < std::ptrdiff_t(nt); ++t) {
        // Samples at p read voxels floor(p)..floor(p)+1 (clamped); the gradient ±0.5 further. A
        // brick's range already includes one voxel around it.
        const glm::ivec3 v0 = glm::clamp(glm::ivec3(glm::floor(m_lo[std::size_t(t)])), glm::ivec3(0), m_dims - 1);
        const glm::ivec3 v1 = glm::clamp(glm::ivec3(glm::ceil(m_hi[std::size_t(t)])), glm::ivec3(0), m_dims - 1);
        const glm::ivec3 b0 = v0 / 4, b1 = v1 / 4;
        glm::vec2 r(3e38f, -3e38f);
        for (int k = b0.z; k <= b1.z; ++k)
            for (int j = b0.y; j <= b1.y; ++j)
                for (int i = b0.x; i <= b1.x; ++i) {
                    const std::size_t b = 2 * ((std::size_t(k) * std::size_t(m_brickDims.y) + std::size_t(j)) * std::size_t(m_brickDims.x) + std::size_t(i));
                    r.x = std::min(r.x, m_bricks[b]);
                    r.y = std::max(r.y, m_bricks[b + 1]);
                }
        m_ranges[std::size_t(t)] = r;
    }
    m_rangesValid = true;
    return m_ranges;
}

const std::vector<float>* TetClassifier::scales(const std::vector<glm::vec4>& table, float lo, float hi, const Params& p) {
    const bool adaptive = p.adaptiveMaxScale > 1.0f;
    if (p.mode != Mode::Fvr || p.smoothRay || (!p.emptySkip && !adaptive) || table.size() < 2) return nullptr;
    const Key key{p.emptySkip, adaptive ? p.adaptiveMaxScale : 1.0f, p.adaptiveTolerance, lo, hi, table};
    if (key == m_key) return &m_scales;
    const float maxScale = key.maxScale;
    const std::vector<glm::vec2>& r = ranges();
    m_scales.resize(r.size());
    const int n = int(table.size());
    auto bin = [&](float v) { return std::clamp((v - lo) / (hi - lo) * float(n - 1), 0.0f, float(n - 1)); };
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t t = 0; t < std::ptrdiff_t(r.size()); ++t) {
        // lookupTransfer interpolates between bins floor(x) and floor(x) + 1.
        const int i0 = int(std::floor(bin(r[std::size_t(t)].x))), i1 = std::min(int(std::floor(bin(r[std::size_t(t)].y))) + 1, n - 1);
        float amin = 3e38f, amax = 0.0f;
        glm::vec3 cmin(3e38f), cmax(-3e38f);
        for (int i = i0; i <= i1; ++i) {
            const glm::vec4 e = table[std::size_t(i)];
            amin = std::min(amin, e.w);
            amax = std::max(amax, e.w);
            cmin = glm::min(cmin, glm::vec3(e) * e.w);
            cmax = glm::max(cmax, glm::vec3(e) * e.w);
        }
        float sc = 1.0f;
        if (p.emptySkip && !(amax > 0.0f)) sc = 0.0f;
        else if (adaptive) {
            const float var = std::max(amax - amin, std::max(std::max(cmax.x - cmin.x, cmax.y - cmin.y), cmax.z - cmin.z));
            sc = var > 0.0f ? std::clamp(p.adaptiveTolerance / var, 1.0f, maxScale) : maxScale;
        }
        m_scales[std::size_t(t)] = sc;
    }
    m_key = key;
    ++m_version;
    return &m_scales;
}

tetray::TransferFunction mrBrainTransfer() {
    // 8-bit T1 (Colin27 scale): CSF < 45 transparent, grey matter ~70–110 rose, white matter
    // ~120–200 pale; opacity per voxel of path.
    tetray::TransferFunction tf;
    tf.points = {{0.0f, {0.0f, 0.0f, 0.0f}, 0.0f},
                 {45.0f, {0.55f, 0.25f, 0.25f}, 0.0f},
                 {75.0f, {0.85f, 0.5f, 0.48f}, 0.12f},
                 {110.0f, {0.92f, 0.7f, 0.62f}, 0.25f},
                 {150.0f, {0.97f, 0.9f, 0.82f}, 0.45f},
                 {255.0f, {1.0f, 0.97f, 0.92f}, 0.6f}};
    return tf;
}

} // namespace trephine::tetray
