// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/brain_layer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkFloatArray.h>
#include <vtkUnsignedCharArray.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

namespace trephine::viewer {
namespace {

std::vector<float> toFloat(const Image& img) {
    std::vector<float> out(std::size_t(img.geometry().voxelCount()));
    std::visit(
        [&](const auto& v) {
            for (std::size_t i = 0; i < out.size(); ++i) out[i] = float(v[i]);
        },
        img.buffer());
    return out;
}

std::unique_ptr<tetray::Renderer> makeBest() {
    if (auto r = tetray::makeCudaRenderer()) return r;
    return tetray::makeCpuRenderer();
}

} // namespace

BrainLayer::BrainLayer() : m_renderer(makeBest()) {
    m_params.mode = tetray::Mode::Fvr;
    m_params.step = 0.5f;
    m_params.isovalue = 95.0f;
    m_params.isoColour = glm::vec3(0.93f, 0.72f, 0.68f);
    m_params.illumination = tetray::Illumination::GradientCorrection; // exact; as fast as the light transform on our GPUs
    m_params.headlight = 1;
    m_params.jitter = 1.0f;
}

BrainLayer::~BrainLayer() { detach(); }

void BrainLayer::setBrain(const TetMesh& mesh, const Image& mri) {
    m_renderer->setMesh(tetray::prepareMesh(mesh));
    m_renderer->setVolume(toFloat(mri), mri.geometry().dims);
    m_renderer->setTransferFunction(mrBrainTransfer());
}

void BrainLayer::setPositions(const std::vector<glm::vec3>& positions) {
    m_zeroCopy = false;
    m_renderer->setPositions(positions);
}

bool BrainLayer::readDisplacementBuffer(const glm::dvec3* u, bool onDevice) {
    // The CPU ray caster could read a host buffer too, but the CPU FEM thread writes it while the
    // frame reads: only the device path, where a half-written batch is a drawing matter.
    if (!u || !onDevice || std::string(m_renderer->name()) != "cuda") return false;
    m_renderer->setDisplacementBuffer(u, 1000.0);
    m_zeroCopy = true;
    return true;
}

void BrainLayer::setStyles(const tetray::PackedStyles* styles) {
    if (!styles) {
        m_renderer->setStyles(std::nullopt);
        m_styled = false;
        return;
    }
    if (!styles->consistent()) throw Error("brain styles: the packed styles' sizes disagree");
    m_styles = *styles;
    // No boundary emphasis: the brain's boundary is where the MRI's opacity starts, and the
    // gradient there is its normal.
    m_styles.gradLo = m_styles.gradHi = 0.0f;
    m_renderer->setStyles(m_styles.view());
    m_styled = true;
}

void BrainLayer::setOccluder(const Image& ct, float isoHu, std::optional<double> keepXAbove) {
    const ImageGeometry& g = ct.geometry();
    if (!m_occluder) m_occluder = makeBest();
    m_occluder->setVolume(toFloat(ct), g.dims);
    tetray::TransferFunction tf;
    tf.points = {{-2000.0f, {1, 1, 1}, 0.0f}, {4000.0f, {1, 1, 1}, 0.0f}};
    m_occluder->setTransferFunction(tf);
    const glm::dmat3 M = g.direction * glm::dmat3(glm::dvec3(g.spacing.x, 0, 0), glm::dvec3(0, g.spacing.y, 0), glm::dvec3(0, 0, g.spacing.z));
    tetray::Renderer::StraightSetup s;
    s.kind = 0;
    s.affine.A = glm::mat3(glm::inverse(M));
    s.affine.w0 = glm::vec3(g.origin);
    s.affine.v0 = glm::vec3(0.0f);
    s.affine.lo = glm::vec3(0.0f);
    s.affine.hi = glm::vec3(g.dims - 1);
    if (keepXAbove) { // the index axis closest to patient x carries the cut
        int a = 0;
        for (int k = 1; k < 3; ++k)
            if (std::abs(g.direction[k].x) > std::abs(g.direction[a].x)) a = k;
        const double ia = (*keepXAbove - g.origin.x) / (g.direction[a].x * g.spacing[a]);
        if (g.direction[a].x > 0) s.affine.lo[a] = float(std::max(0.0, ia));
        else s.affine.hi[a] = float(std::min(double(g.dims[a] - 1), ia));
    }
    glm::vec3 bmin(3e38f), bmax(-3e38f);
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 ijk(c & 1 ? s.affine.hi.x : s.affine.lo.x, c & 2 ? s.affine.hi.y : s.affine.lo.y, c & 4 ? s.affine.hi.z : s.affine.lo.z);
        const glm::vec3 p(g.indexToPatient(ijk));
        bmin = glm::min(bmin, p);
        bmax = glm::max(bmax, p);
    }
    s.bmin = bmin;
    s.bmax = bmax;
    s.worldStep = float(std::min({g.spacing.x, g.spacing.y, g.spacing.z}));
    m_occluderSetup = s;
    m_occluderIso = isoHu;
    m_haveOccluder = true;
}

tetray::Camera BrainLayer::cameraOf(vtkRenderer* renderer, int width, int height) {
    vtkCamera* c = renderer->GetActiveCamera();
    double eye[3], focal[3], up[3];
    c->GetPosition(eye);
    c->GetFocalPoint(focal);
    c->GetViewUp(up);
    return tetray::lookAt(glm::vec3(eye[0], eye[1], eye[2]), glm::vec3(focal[0], focal[1], focal[2]), glm::vec3(up[0], up[1], up[2]),
                          float(c->GetViewAngle()), width, height);
}

std::vector<float> BrainLayer::opaqueDepthOf(vtkRenderer* renderer, int w, int h) {
    const tetray::Camera cam = cameraOf(renderer, w, h);
    // Opaque depth as ray t: VTK's z-buffer (rows bottom-up) through the projection. Along the
    // pixel's ray d = normalize(forward + u·right + v·up), eye depth z is t·(d·forward), and
    // d·forward = 1/sqrt(1 + u² + v²): no normalisation per pixel (pixelRay's u and v).
    std::vector<float> z(std::size_t(w) * std::size_t(h));
    renderer->GetRenderWindow()->GetZbufferData(0, 0, w - 1, h - 1, z.data());
    double range[2];
    renderer->GetActiveCamera()->GetClippingRange(range);
    const double n = range[0], f = range[1];
    const double aspect = double(w) / double(h), th = double(cam.tanHalfFovY);
    std::vector<float> opaque(z.size(), 3.0e38f);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y) {
        const double v = (1.0 - 2.0 * (double(y) + 0.5) / double(h)) * th;
        for (int x = 0; x < w; ++x) {
            const float zb = z[std::size_t(h - 1 - y) * std::size_t(w) + std::size_t(x)];
            if (zb >= 1.0f) continue;
            const double u = (2.0 * (double(x) + 0.5) / double(w) - 1.0) * th * aspect;
            const double ndc = 2.0 * zb - 1.0;
            const double zEye = 2.0 * n * f / ((f + n) - ndc * (f - n));
            opaque[std::size_t(y) * std::size_t(w) + std::size_t(x)] = float(zEye * std::sqrt(1.0 + u * u + v * v));
        }
    }
    return opaque;
}

BrainLayer::PixelRect BrainLayer::coveredRect(const tetray::Image& frame) {
    const int w = frame.width, h = frame.height;
    int y0 = h, y1 = -1, x0 = w, x1 = -1;
#pragma omp parallel for schedule(static) reduction(min : y0, x0) reduction(max : y1, x1)
    for (int y = 0; y < h; ++y) {
        const glm::vec4* row = frame.rgba.data() + std::size_t(y) * std::size_t(w);
        int a = -1, b = -1;
        for (int x = 0; x < w; ++x)
            if (row[x].w > 0.0f) {
                if (a < 0) a = x;
                b = x;
            }
        if (a < 0) continue;
        y0 = std::min(y0, y), y1 = std::max(y1, y), x0 = std::min(x0, a), x1 = std::max(x1, b);
    }
    return {x0, y0, x1, y1};
}
void BrainLayer::composite(vtkRenderer* renderer) {
    vtkRenderWindow* win = renderer->GetRenderWindow();
    const int* size = win->GetSize();
    const int w = size[0], h = size[1];
    if (w < 1 || h < 1) return;
    using Clock = std::chrono::steady_clock;
    const auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    const auto t0 = Clock::now();
    const tetray::Camera cam = cameraOf(renderer, w, h);
    std::vector<float> opaque = opaqueDepthOf(renderer, w, h);
    const auto t1 = Clock::now();
    if (m_haveOccluder) {
        tetray::Params p;
        p.mode = tetray::Mode::Isosurface;
        p.isovalue = m_occluderIso;
        p.refineIterations = 2;
        p.shade = 0;
        tetray::Image skull;
        m_occluder->renderStraight(m_occluderSetup, cam, p, skull);
        for (std::size_t i = 0; i < opaque.size(); ++i) opaque[i] = std::min(opaque[i], skull.depth[i]);
    }
    const auto t2 = Clock::now();
    ++m_params.frame;
    m_renderer->render(cam, m_params, m_frame, &opaque);
    const auto t3 = Clock::now();
    // Blend only where the brain was drawn (the opening: a few % of a 1080p frame), in 8 bits as
    // the window holds them: reading and writing the whole frame as floats through the host cost
    // 54 ms a frame at 1920x1080 on an H200.
    const PixelRect r = coveredRect(m_frame); // rows top-down, as the ray caster's image
    if (!r.empty()) {
        const int rw = r.x1 - r.x0 + 1;
        const int vy0 = h - 1 - r.y1, vy1 = h - 1 - r.y0; // VTK's rows are bottom-up
        auto rgba = vtkSmartPointer<vtkUnsignedCharArray>::New();
        win->GetRGBACharPixelData(r.x0, vy0, r.x1, vy1, 0, rgba);
        unsigned char* px = rgba->GetPointer(0);
#pragma omp parallel for schedule(static)
        for (int y = r.y0; y <= r.y1; ++y)
            for (int x = r.x0; x <= r.x1; ++x) {
                const glm::vec4 b = m_frame.rgba[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                if (b.w <= 0.0f) continue;
                unsigned char* q = px + 4 * (std::size_t(r.y1 - y) * std::size_t(rw) + std::size_t(x - r.x0));
                for (int c = 0; c < 3; ++c)
                    q[c] = (unsigned char)std::lround(255.0f * std::clamp(b[c] + (1.0f - b.w) * (q[c] / 255.0f), 0.0f, 1.0f));
                q[3] = (unsigned char)std::lround(255.0f * std::clamp(b.w + (1.0f - b.w) * (q[3] / 255.0f), 0.0f, 1.0f));
            }
        win->SetRGBACharPixelData(r.x0, vy0, r.x1, vy1, rgba, 0, 0);
    }
    m_lastRect = r;
    const auto t4 = Clock::now();
    m_timing.depthMs += ms(t0, t1);
    m_timing.occluderMs += ms(t1, t2);
    m_timing.castMs += ms(t2, t3);
    m_timing.blendMs += ms(t3, t4);
    ++m_timing.frames;
}

void BrainLayer::attach(vtkRenderer* renderer) {
    detach();
    auto cb = vtkSmartPointer<vtkCallbackCommand>::New();
    cb->SetClientData(this);
    cb->SetCallback([](vtkObject* caller, unsigned long, void* self, void*) {
        static_cast<BrainLayer*>(self)->composite(static_cast<vtkRenderer*>(caller));
    });
    m_observer = renderer->AddObserver(vtkCommand::EndEvent, cb);
    m_attached = renderer;
}

void BrainLayer::detach() {
    if (m_attached) m_attached->RemoveObserver(m_observer);
    m_attached = nullptr;
}

} // namespace trephine::viewer
