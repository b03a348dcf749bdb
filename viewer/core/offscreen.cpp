// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/offscreen.h"

#include <cstdio>

#include "viewer/core/brain_layer.h"
#include "viewer/core/gl_context.h"

#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>

#include <chrono>
#include <thread>

#include <X11/Xlib.h>
#include <vtkPointData.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVolume.h>
#include <vtkWindowToImageFilter.h>

#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "viewer/core/scenes.h"

namespace trephine::viewer {

ViewKind viewKindFromString(const std::string& s) {
    if (s == "3d" || s == "3D") return ViewKind::ThreeD;
    if (s == "axial") return ViewKind::Axial;
    if (s == "sagittal") return ViewKind::Sagittal;
    if (s == "coronal") return ViewKind::Coronal;
    if (s == "trajectory") return ViewKind::Trajectory;
    throw Error("unknown view '" + s + "' (expected 3d, axial, sagittal, coronal or trajectory)");
}

const char* toString(ViewKind v) {
    switch (v) {
    case ViewKind::ThreeD: return "3d";
    case ViewKind::Axial: return "axial";
    case ViewKind::Sagittal: return "sagittal";
    case ViewKind::Coronal: return "coronal";
    case ViewKind::Trajectory: return "trajectory";
    }
    return "?";
}

bool haveOffscreenGL() { return offscreenBackend() != GlBackend::Unavailable; }

std::string noOffscreenGLReason() {
    return "no OpenGL for off-screen rendering: " + offscreenBackendNote() +
           " (run under Xvfb: xvfb-run -a …, or TREPHINE_GL=egl where an EGL device exists)";
}

vtkSmartPointer<vtkRenderWindow> newOffscreenWindow(int width, int height) {
    switch (offscreenBackend()) {
    case GlBackend::Egl: return newEglWindow(width, height);
    case GlBackend::Unavailable: throw Error(noOffscreenGLReason());
    case GlBackend::Glx: break;
    }
    static Display* shared = [] {
        Display* d = nullptr;
        for (int attempt = 0; attempt < 20 && !d; ++attempt) {
            d = XOpenDisplay(nullptr);
            if (!d) std::this_thread::sleep_for(std::chrono::milliseconds(250));
        }
        return d; // kept for the process's life: VTK does not close a display it did not open
    }();
    if (!shared)
        throw Error(std::string("cannot open the X display '") + (std::getenv("DISPLAY") ? std::getenv("DISPLAY") : "") +
                    "' for OpenGL (run under Xvfb: xvfb-run -a …)");
    auto window = vtkSmartPointer<vtkRenderWindow>::New();
    window->SetDisplayId(shared);
    window->SetOffScreenRendering(1);
    window->SetSize(width, height);
    window->SetMultiSamples(0);
    return window;
}

RgbImage capture(vtkRenderWindow* window) {
    auto w2i = vtkSmartPointer<vtkWindowToImageFilter>::New();
    w2i->SetInput(window);
    w2i->SetInputBufferTypeToRGB();
    w2i->ReadFrontBufferOff();
    w2i->ShouldRerenderOff(); // the caller rendered; a re-render would drop layers composited afterwards
    w2i->Update();
    vtkImageData* im = w2i->GetOutput();
    int dims[3];
    im->GetDimensions(dims);
    RgbImage out;
    out.width = dims[0];
    out.height = dims[1];
    out.rgb.resize(std::size_t(dims[0]) * dims[1] * 3);
    const auto* src = static_cast<const std::uint8_t*>(im->GetScalarPointer());
    const int nc = im->GetNumberOfScalarComponents();
    for (int y = 0; y < dims[1]; ++y) // VTK's row 0 is the bottom
        for (int x = 0; x < dims[0]; ++x)
            for (int c = 0; c < 3; ++c)
                out.rgb[(std::size_t(dims[1] - 1 - y) * dims[0] + x) * 3 + c] =
                    src[(std::size_t(y) * dims[0] + x) * nc + c];
    return out;
}

SlicePlane trajectoryPlane(const glm::dvec3& entry, const glm::dvec3& target, double alongMm) {
    const glm::dvec3 dir = glm::normalize(target - entry);
    // Screen up: superior projected onto the plane, or anterior (−y in LPS) when nearly vertical.
    glm::dvec3 up = glm::dvec3(0, 0, 1) - dir * dir.z;
    if (glm::length(up) < 0.2) up = glm::dvec3(0, -1, 0) - dir * (-dir.y);
    SlicePlane p;
    p.v = glm::normalize(up);
    p.u = glm::normalize(glm::cross(p.v, -dir)); // normal = u × v = −dir: the viewer looks down the probe
    p.centre = entry + dir * alongMm;
    return p;
}

glm::dmat4 drillPoseAboveEntry(const Image& ct, const std::vector<TrajectoryOverlay>& trajectories, double offsetMm) {
    const TrajectoryOverlay* sel = nullptr;
    for (const TrajectoryOverlay& t : trajectories)
        if (t.entry && t.target && (!sel || t.selected)) sel = &t;
    glm::dvec3 tip, axis;
    if (sel) {
        axis = glm::normalize(*sel->entry - *sel->target); // outward, from the target through the entry
        tip = *sel->entry + axis * offsetMm;
    } else {
        axis = glm::dvec3(0, 0, 1);
        tip = topOfHead(ct) + axis * offsetMm;
    }
    // Tilt the handpiece a little toward the viewer's right so its shaft does not hide the burr.
    const glm::dvec3 ref = std::abs(axis.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
    const glm::dvec3 x = glm::normalize(glm::cross(ref, axis)), y = glm::cross(axis, x);
    const glm::dvec3 z = glm::normalize(axis + 0.35 * x);
    const glm::dvec3 xx = glm::normalize(glm::cross(y, z));
    glm::dmat4 m(1.0);
    m[0] = glm::dvec4(xx, 0);
    m[1] = glm::dvec4(glm::cross(z, xx), 0);
    m[2] = glm::dvec4(z, 0);
    m[3] = glm::dvec4(tip, 1);
    return m;
}

RgbImage renderView(const Image& image, ViewKind view, const RenderOptions& opts) {
    if (!haveOffscreenGL()) throw Error(noOffscreenGLReason());
    if (opts.width < 16 || opts.height < 16 || opts.width > 8192 || opts.height > 8192)
        throw Error("render size " + std::to_string(opts.width) + "x" + std::to_string(opts.height) +
                    " is out of range (16..8192)");
    auto window = newOffscreenWindow(opts.width, opts.height);
    auto renderer = vtkSmartPointer<vtkRenderer>::New();
    window->AddRenderer(renderer);
    std::unique_ptr<VolumeScene> volume;
    std::unique_ptr<SliceScene> slice;
    if (view == ViewKind::ThreeD) {
        volume = std::make_unique<VolumeScene>(renderer);
        volume->setImage(image, builtinPreset(opts.preset));
        volume->resetCamera();
        if (opts.mesh) {
            if (opts.brainMri) volume->cutAwayBelowX(image.geometry().centre().x);
            else volume->showMesh(*opts.mesh, {0.95, 0.55, 0.6}, image.geometry().centre().x);
            if (opts.brainMri && !opts.skull) volume->volume()->SetVisibility(false);
            // Look from the cut side (patient's right, −x), a little from above and in front.
            vtkCamera* cam = renderer->GetActiveCamera();
            const glm::dvec3 c = image.geometry().centre();
            cam->SetFocalPoint(c.x, c.y, c.z);
            cam->SetPosition(c.x - 420, c.y - 200, c.z + 150);
            cam->SetViewUp(0, 0, 1);
            renderer->ResetCameraClippingRange();
        }
        volume->setTrajectories(opts.trajectories);
        const auto& cm = opts.clearanceMap;
        volume->setClearanceMap(cm.points, cm.valid, cm.side, cm.clearanceMm, cm.marginMm);
        volume->setMode(opts.volumeMode);
        volume->setSampleDistance(opts.sampleDistance.value_or(0.5));
        volume->mapper()->SetRefinement(opts.refine);
        if (opts.jitter) volume->mapper()->SetJitter(*opts.jitter);
        if (opts.imageSampleDistance) volume->mapper()->SetImageSampleDistance(float(*opts.imageSampleDistance));
        if (opts.subStepVoxels) {
            volume->mapper()->SetSubStepping(*opts.subStepVoxels > 0);
            if (*opts.subStepVoxels > 0) volume->mapper()->SetSubStepVoxels(*opts.subStepVoxels);
        }
        if (opts.wholeRay) volume->mapper()->SetBrickTraversal(*opts.wholeRay);
        volume->mapper()->SetShadowMode(opts.shadows);
        if (opts.drill) {
            const auto burrs = standardBurrs();
            if (*opts.drill >= burrs.size())
                throw Error("drill " + std::to_string(*opts.drill) + " is not one of the " + std::to_string(burrs.size()) + " burrs");
            const glm::dmat4 pose = drillPoseAboveEntry(image, opts.trajectories, 4.0);
            volume->setDrill(burrs[*opts.drill], pose);
            const glm::dvec3 tip(pose[3]);
            vtkCamera* cam = renderer->GetActiveCamera();
            const glm::dvec3 eye = tip + glm::normalize(glm::dvec3(-0.55, -1.0, 0.9)) * 240.0;
            cam->SetFocalPoint(tip.x, tip.y, tip.z);
            cam->SetPosition(eye.x, eye.y, eye.z);
            cam->SetViewUp(0, 0, 1);
            renderer->ResetCameraClippingRange();
        }
    } else {
        const SliceOrientation o = view == ViewKind::Axial      ? SliceOrientation::Axial
                                   : view == ViewKind::Sagittal ? SliceOrientation::Sagittal
                                                                : SliceOrientation::Coronal;
        slice = std::make_unique<SliceScene>(renderer, o);
        slice->setImage(&image);
        const TrajectoryOverlay* sel = nullptr;
        for (const TrajectoryOverlay& t : opts.trajectories)
            if (t.entry && t.target && (!sel || t.selected)) sel = &t;
        if (sel) slice->setCursor(*sel->target);
        if (opts.cursor) slice->setCursor(*opts.cursor);
        if (view == ViewKind::Trajectory) {
            if (!sel) throw Error("the trajectory view needs a plan with a complete trajectory (entry and target)");
            const double len = glm::length(*sel->target - *sel->entry);
            slice->setPlane(trajectoryPlane(*sel->entry, *sel->target, opts.alongMm < 0 ? 0.5 * len : opts.alongMm));
        }
        slice->setTrajectories(opts.trajectories);
        if (opts.outline) slice->setOutline(opts.outline, {1.0, 0.35, 0.6});
        slice->setWindow(opts.level.value_or(kCtWindowPresets[0].level), opts.width_.value_or(kCtWindowPresets[0].width));
        slice->update(opts.width, opts.height);
    }
    window->Render();
    if (view == ViewKind::ThreeD && opts.mesh && opts.brainMri) {
        BrainLayer brain;
        if (opts.brainParams) brain.params() = *opts.brainParams;
        brain.setBrain(*opts.mesh, *opts.brainMri);
        if (opts.brainPositions) brain.setPositions(*opts.brainPositions);
        if (opts.skull) brain.setOccluder(image, 250.0f, image.geometry().centre().x);
        brain.composite(renderer);
        if (opts.report) {
            const tetray::Image& f = brain.lastFrame();
            char line[256];
            std::snprintf(line, sizeof line, "brain: %s backend, %.0f ms, %lld rays traced, %lld hidden by the skull, %.1f tets and %.1f samples per ray",
                          brain.backendName(), f.milliseconds, f.pixelsTraced, f.pixelsSkipped, f.tetsPerTracedRay, f.samplesPerTracedRay);
            *opts.report = line;
        }
    }
    RgbImage out = capture(window);
    if (out.width != opts.width || out.height != opts.height)
        throw Error("the OpenGL context rendered " + std::to_string(out.width) + "x" + std::to_string(out.height) +
                    " instead of the requested size");
    return out;
}

void writePng(const RgbImage& image, const std::string& path) {
    auto im = vtkSmartPointer<vtkImageData>::New();
    im->SetDimensions(image.width, image.height, 1);
    im->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
    auto* dst = static_cast<std::uint8_t*>(im->GetScalarPointer());
    for (int y = 0; y < image.height; ++y)
        std::memcpy(dst + std::size_t(image.height - 1 - y) * image.width * 3, image.px(0, y), std::size_t(image.width) * 3);
    writeAtomically(path, [&](const std::string& tmp) {
        auto w = vtkSmartPointer<vtkPNGWriter>::New();
        w->SetInputData(im);
        w->SetFileName(tmp.c_str());
        w->Write();
        std::error_code ec;
        if (w->GetErrorCode() != 0 || std::filesystem::file_size(tmp, ec) == 0)
            throw Error(path + ": cannot write the PNG (disk full or no permission?)");
    });
}

RgbImage readPng(const std::string& path) {
    auto r = vtkSmartPointer<vtkPNGReader>::New();
    if (!r->CanReadFile(path.c_str())) throw Error(path + ": not a readable PNG");
    r->SetFileName(path.c_str());
    r->Update();
    vtkImageData* im = r->GetOutput();
    int dims[3];
    im->GetDimensions(dims);
    const int nc = im->GetNumberOfScalarComponents();
    RgbImage out;
    out.width = dims[0];
    out.height = dims[1];
    out.rgb.resize(std::size_t(dims[0]) * dims[1] * 3);
    const auto* src = static_cast<const std::uint8_t*>(im->GetScalarPointer());
    for (int y = 0; y < dims[1]; ++y)
        for (int x = 0; x < dims[0]; ++x)
            for (int c = 0; c < 3; ++c)
                out.rgb[(std::size_t(dims[1] - 1 - y) * dims[0] + x) * 3 + c] =
                    src[(std::size_t(y) * dims[0] + x) * nc + std::min(c, nc - 1)];
    return out;
}

} // namespace trephine::viewer
