// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/render/styled_render.h"

#include <algorithm>
#include <cmath>

#include <thread>

#include "simulation/image/cell_crossing.h"
#include "viewer/tetray/host_volume.h"
#include "viewer/tetray/tetray.h"

namespace trephine::stylefx {

StyledCamera frontCamera(const Image& ct) {
    const auto [blo, bhi] = ct.geometry().patientBounds();
    const glm::vec3 c = glm::vec3(0.5 * (blo + bhi));
    const float radius = 0.5f * glm::length(glm::vec3(bhi - blo));
    StyledCamera cam;
    cam.fovDeg = 30.0f;
    const float dist = radius / std::sin(glm::radians(cam.fovDeg) * 0.5f) * 0.92f;
    // LPS: anterior is −y; superior up.
    cam.eye = c + glm::vec3(0.0f, -dist, 0.0f);
    cam.focal = c;
    cam.up = glm::vec3(0, 0, 1);
    return cam;
}

tetray::Image renderStyled(const Image& volume, const StyleLibrary& lib, const StyleTransfer& tf, const StyledCamera& camera,
                           const StyledRenderOptions& o) {
    if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192) throw Error("styles: render size out of range (16..8192)");
    if (!(o.stepMm > 0.0f)) throw Error("styles: the step must be positive (got " + std::to_string(o.stepMm) + " mm)");
    const tetray::PackedStyles packed = pack(lib, tf, o.mapSize);
    const ImageGeometry& g = volume.geometry();
    std::vector<float> voxels(std::size_t(g.voxelCount()));
    std::visit([&](const auto& v) { for (std::size_t i = 0; i < voxels.size(); ++i) voxels[i] = float(v[i]); }, volume.buffer());
    auto r = tetray::makeCpuRenderer();
    r->setVolume(voxels, g.dims);
    tetray::TransferFunction dummy;
    dummy.points = {{-2000.0f, {0, 0, 0}, 0.0f}, {4000.0f, {0, 0, 0}, 0.0f}};
    r->setTransferFunction(dummy);
    tetray::StyleView view = packed.view();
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
    const tetray::Camera cam = tetray::lookAt(camera.eye, camera.focal, camera.up, camera.fovDeg, o.width, o.height);
    if (o.isosurface) {
        // The exact first crossing per pixel (cell_crossing.h: the cubic of each cell the ray
        // passes), so a grazing ray meets a lens of bone however thin, as the GPU path's exact
        // crossings do; shaded by the style the style transfer function gives the isovalue.
        tetray::StyleView sv = packed.view();
        sv.eyeRight = cam.right;
        sv.eyeUp = cam.up;
        sv.eyeBack = -cam.forward;
        const glm::vec4 e = tetray::styleEntry(sv, o.isovalue);
        const tetray::HostVolume vol{voxels.data(), g.dims.x, g.dims.y, g.dims.z};
        const glm::dmat3 Ad = glm::inverse(M);
        const glm::mat3 A(Ad);
        tetray::Image img;
        img.width = o.width;
        img.height = o.height;
        img.rgba.assign(std::size_t(o.width) * std::size_t(o.height), glm::vec4(0.0f));
        img.depth.assign(img.rgba.size(), 3.0e38f);
        const auto rows = [&](int y0, int y1) {
            for (int y = y0; y < y1; ++y)
                for (int x = 0; x < o.width; ++x) {
                    const glm::vec3 d = tetray::pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
                    const glm::dvec3 oi = Ad * (glm::dvec3(cam.eye) - g.origin), di = Ad * glm::dvec3(d);
                    double tHit = 0;
                    if (!cellx::firstGridCrossing(g.dims, oi, di, 0.0, 1e9, double(o.isovalue),
                                           [&](int i, int j, int k) { return double(vol.at(i, j, k)); }, tHit))
                        continue;
                    const std::size_t idx = std::size_t(y) * std::size_t(o.width) + std::size_t(x);
                    glm::vec4 c;
                    const glm::vec3 hv(oi + di * tHit);
                    if (e.x >= 0.0f) {
                        c = tetray::styleShade(sv, e, tetray::volumeGradient(vol, hv), A, d);
                    } else { // no style at the isovalue: flat white, as a marker
                        c = glm::vec4(1.0f);
                    }
                    img.rgba[idx] = c;
                    img.depth[idx] = float(tHit);
                }
        };
        const int n = int(std::max(1u, std::min(16u, std::thread::hardware_concurrency())));
        std::vector<std::thread> pool;
        for (int i = 0; i < n; ++i) pool.emplace_back(rows, o.height * i / n, o.height * (i + 1) / n);
        for (std::thread& t : pool) t.join();
        return img;
    }
    tetray::Params p;
    p.mode = o.isosurface ? tetray::Mode::Isosurface : tetray::Mode::Fvr;
    p.isovalue = o.isovalue;
    p.step = 1.0f; // unused by the straight path's sampling, which takes worldStep
    p.illumination = tetray::Illumination::GradientCorrection;
    p.earlyTermination = o.earlyTermination;
    p.jitter = o.jitter;
    tetray::Image img;
    r->renderStraight(s, cam, p, img);
    return img;
}

viewer::RgbImage renderStyledCt(const Image& ct, const StyleLibrary& lib, const StyledRenderOptions& o) {
    if (lib.ct.ranges.empty()) throw Error("styles: the library has no CT style transfer function");
    const tetray::Image img = renderStyled(ct, lib, lib.ct, frontCamera(ct), o);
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
