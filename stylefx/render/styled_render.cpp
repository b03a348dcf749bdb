// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/render/styled_render.h"

#include <algorithm>
#include <cmath>

#include "viewer/tetray/tetray.h"

namespace trephine::stylefx {

void pack(const StyleLibrary& lib, const StyleTransfer& tf, int mapSize, PackedStyles& out) {
    if (tf.ranges.empty()) throw Error("styles: the style transfer function has no ranges");
    lib.validate("styles");
    const std::vector<SphereMap> maps = synthesizeAll(lib, mapSize);
    out.maps.clear();
    for (const SphereMap& m : maps) out.maps.insert(out.maps.end(), m.rgba.begin(), m.rgba.end());
    float lo = 3e38f, hi = -3e38f;
    for (const StyleRange& r : tf.ranges) {
        lo = std::min(lo, r.lo - r.ramp);
        hi = std::max(hi, r.hi + r.ramp);
    }
    constexpr int n = 1024;
    out.lut.resize(n);
    for (int i = 0; i < n; ++i) {
        const float v = lo + (hi - lo) * float(i) / float(n - 1);
        const StyleBlend b = lib.blend(tf, v);
        out.lut[std::size_t(i)] = glm::vec4(float(b.styleA), float(b.styleB), b.weightB, b.styleA >= 0 ? b.opacity : 0.0f);
    }
    out.view = {};
    out.view.maps = out.maps.data();
    out.view.mapSize = mapSize;
    out.view.count = int(maps.size());
    out.view.lut = out.lut.data();
    out.view.lutSize = n;
    out.view.lo = lo;
    out.view.hi = hi;
}

viewer::RgbImage renderStyledCt(const Image& ct, const StyleLibrary& lib, const StyledRenderOptions& o) {
    if (lib.ct.ranges.empty()) throw Error("styles: the library has no CT style transfer function");
    if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192) throw Error("styles: render size out of range (16..8192)");
    PackedStyles packed;
    pack(lib, lib.ct, o.mapSize, packed);
    const ImageGeometry& g = ct.geometry();
    std::vector<float> voxels(std::size_t(g.voxelCount()));
    std::visit([&](const auto& v) { for (std::size_t i = 0; i < voxels.size(); ++i) voxels[i] = float(v[i]); }, ct.buffer());
    auto r = tetray::makeCpuRenderer();
    r->setVolume(voxels, g.dims);
    tetray::TransferFunction dummy;
    dummy.points = {{-2000.0f, {0, 0, 0}, 0.0f}, {4000.0f, {0, 0, 0}, 0.0f}};
    r->setTransferFunction(dummy);
    tetray::StyleView view = packed.view;
    view.gradLo = o.gradLoHu;
    view.gradHi = o.gradHiHu;
    r->setStyles(view);
    const glm::dmat3 M = g.direction * glm::dmat3(glm::dvec3(g.spacing.x, 0, 0), glm::dvec3(0, g.spacing.y, 0), glm::dvec3(0, 0, g.spacing.z));
    tetray::Renderer::StraightSetup s;
    s.affine.A = glm::mat3(glm::inverse(M));
    s.affine.w0 = glm::vec3(g.origin);
    s.affine.lo = glm::vec3(0.0f);
    s.affine.hi = glm::vec3(g.dims - 1);
    const auto [blo, bhi] = g.patientBounds();
    s.bmin = glm::vec3(blo);
    s.bmax = glm::vec3(bhi);
    s.worldStep = o.stepMm;
    // From the front (LPS: anterior is −y), superior up, the head's bounding sphere in view.
    const glm::vec3 c = glm::vec3(0.5 * (blo + bhi));
    const float radius = 0.5f * glm::length(glm::vec3(bhi - blo));
    const float fov = 30.0f;
    const float dist = radius / std::sin(glm::radians(fov) * 0.5f) * 0.92f;
    const tetray::Camera cam = tetray::lookAt(c + glm::vec3(0.0f, -dist, 0.0f), c, glm::vec3(0, 0, 1), fov, o.width, o.height);
    tetray::Params p;
    p.mode = tetray::Mode::Fvr;
    p.step = 1.0f; // unused by the straight path's sampling, which takes worldStep
    p.illumination = tetray::Illumination::GradientCorrection;
    p.earlyTermination = 0.98f;
    tetray::Image img;
    r->renderStraight(s, cam, p, img);
    viewer::RgbImage out;
    out.width = o.width;
    out.height = o.height;
    out.rgb.resize(std::size_t(o.width) * std::size_t(o.height) * 3);
    for (std::size_t i = 0; i < img.rgba.size(); ++i) {
        const glm::vec3 col = glm::vec3(img.rgba[i]) + (1.0f - img.rgba[i].w) * o.background;
        for (int k = 0; k < 3; ++k) out.rgb[i * 3 + std::size_t(k)] = std::uint8_t(std::lround(std::clamp(col[k], 0.0f, 1.0f) * 255.0f));
    }
    return out;
}

} // namespace trephine::stylefx
