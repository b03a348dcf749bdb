// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/integrated_desktop.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <variant>

#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "app/session/simulation_session.h"
#include "app/simulation.h"
#include "bench/integrated_core.h"
#include "planning/brain/mesh_vtu.h"
#include "planning/case/patient_case.h"
#include "simulation/common/error.h"
#include "viewer/core/brain_layer.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/scenes.h"

namespace trephine::bench {
namespace fs = std::filesystem;
using app::CraniotomySetup;
using app::loadCraniotomySetup;
using session::brainSurfaceUnderFlap;
using session::toolMatrix;

int runIntegratedBench(const IntegratedBenchOptions& oIn) {
    IntegratedBenchOptions o = oIn;
    if (o.quick) {
        o.width = 640;
        o.height = 360;
        o.seconds = 1.5;
    }
    if (!viewer::haveOffscreenGL()) throw Error("bench integrated: " + viewer::noOffscreenGLReason());
    const CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    const auto surf = brainSurfaceUnderFlap(s);
    if (!surf) throw Error(o.caseDir + ": no brain mask under the flap (build the case's brain model)");
    // 1. The craniotomy, drilled by replaying the demo cut (as `sim demo-trajectory --flap`), in
    // the session every caller runs; the brain is timed below on the exported scene.
    session::SessionOptions so;
    so.brain = false;
    session::SimulationSession ses(s, so);
    const drill::BurrSpec& burr = ses.burr();
    std::string summary;
    const drill::Trajectory cut = session::flapTrajectory(s, burr, 20.0, false, &summary);
    std::printf("%s", summary.c_str());
    const auto t0 = std::chrono::steady_clock::now();
    const drill::SessionReport rep = ses.replay(cut);
    std::printf("craniotomy replayed in %.1f s: %.0f mm³ removed, flap %s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), rep.boneRemovedMm3,
                rep.flapLifted ? "lifted" : "NOT lifted (the brain stays hidden)");
    ses.takeBoneChanges();
    const Image& work = ses.drilledCt();
    // 2. The view at the session's size: skull (refined isosurface) and the tool over the opening.
    auto window = viewer::newOffscreenWindow(o.width, o.height);
    auto renderer = vtkSmartPointer<vtkRenderer>::New();
    window->AddRenderer(renderer);
    viewer::VolumeScene scene(renderer);
    scene.setImage(work, viewer::builtinPreset("CT-Bone"));
    scene.setMode(viewer::VolumeMode::Isosurface);
    scene.setSampleDistance(1.0);
    const glm::dvec3 out = s.outward;
    const glm::dvec3 ref = std::abs(out.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
    const glm::dvec3 up = glm::normalize(ref - out * glm::dot(ref, out));
    const glm::dvec3 eye = s.entry + glm::normalize(out - 0.35 * up) * 150.0;
    vtkCamera* cam = renderer->GetActiveCamera();
    cam->SetFocalPoint(s.entry.x, s.entry.y, s.entry.z);
    cam->SetPosition(eye.x, eye.y, eye.z);
    cam->SetViewUp(up.x, up.y, up.z);
    cam->SetViewAngle(30);
    renderer->ResetCameraClippingRange();
    scene.setDrill(burr, toolMatrix({*surf + out * 8.0, out}));
    auto timeFrames = [&](double seconds) {
        window->Render();
        const auto a = std::chrono::steady_clock::now();
        int n = 0;
        while (std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count() < seconds || n < 2) {
            renderer->GetActiveCamera()->Azimuth(0.01); // a new frame each time
            window->Render();
            ++n;
        }
        return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count() / n;
    };
    const double skullMs = o.exportOnly ? 0.0 : timeFrames(o.seconds);
    // The scene for the core parts: the skull's depth as ray t, the camera, the brain and MRI.
    BrainBenchScene bs;
    const PatientCase pc = PatientCase::open(o.caseDir);
    bs.brain = brain::readVtu(pc.brainMeshPath());
    const Image& mri = pc.mri();
    bs.mriDims = mri.geometry().dims;
    bs.mri.resize(std::size_t(mri.geometry().voxelCount()));
    std::visit([&](const auto& v) { for (std::size_t i = 0; i < bs.mri.size(); ++i) bs.mri[i] = float(v[i]); }, mri.buffer());
    double e[3], f[3], u[3];
    cam->GetPosition(e);
    cam->GetFocalPoint(f);
    cam->GetViewUp(u);
    bs.eye = glm::vec3(e[0], e[1], e[2]);
    bs.focal = glm::vec3(f[0], f[1], f[2]);
    bs.up = glm::vec3(u[0], u[1], u[2]);
    bs.fovYDeg = float(cam->GetViewAngle());
    bs.width = o.width;
    bs.height = o.height;
    bs.surface = *surf;
    bs.outward = out;
    window->Render();
    bs.opaqueDepth = viewer::BrainLayer::opaqueDepthOf(renderer, o.width, o.height);
    if (o.exportOnly) {
        if (o.exportDir.empty()) throw Error("bench integrated --export-only needs --export DIR");
        fs::create_directories(o.exportDir);
        saveBrainBenchScene(bs, o.exportDir);
        std::printf("scene for bench_integrated_core written to %s (%dx%d)\n", o.exportDir.c_str(), o.width, o.height);
        return 0;
    }
    // Skull + the brain through the opening, composited (the session's frame).
    viewer::BrainLayer layer;
    layer.setBrain(bs.brain, mri);
    layer.attach(renderer);
    window->Render();
    layer.resetTiming();
    const double bothMs = timeFrames(o.seconds);
    const viewer::BrainLayer::Timing lt = layer.timing();
    const double per = lt.frames > 0 ? 1.0 / lt.frames : 0.0;
    viewer::writePng(viewer::capture(window), "bench_integrated_frame.png");
    layer.detach();
    std::printf("\n# Integrated simulator at %dx%d: skull (refined isosurface, VTK) %.0f ms/frame (%.2f FPS); "
                "skull + brain (tetrahedral ray caster, %s) %.0f ms/frame (%.2f FPS); frame in bench_integrated_frame.png\n",
                o.width, o.height, skullMs, 1e3 / skullMs, layer.backendName(), bothMs, 1e3 / bothMs);
    // The composite frame's split: the brain layer's parts per frame (host wall clock, each waiting
    // for its GPU work), measured inside the frame; the skull pass is the rest of that frame (VTK's
    // render and the window's frame), and, for comparison, the skull alone without the layer.
    const double layerMs = lt.totalMs() * per;
    std::printf("# frame split (ms per composite frame of %.1f): skull pass (VTK) %.1f | brain layer %.1f = z-buffer read %.1f "
                "+ skull occluder %.1f + brain ray cast (%s) %.1f + blend (read, blend, write back) %.1f | skull alone, no layer: %.1f\n",
                bothMs, bothMs - layerMs, layerMs, lt.depthMs * per, lt.occluderMs * per, layer.backendName(), lt.castMs * per,
                lt.blendMs * per, skullMs);
    if (!o.exportDir.empty()) {
        fs::create_directories(o.exportDir);
        saveBrainBenchScene(bs, o.exportDir);
        std::printf("scene for bench_integrated_core written to %s\n", o.exportDir.c_str());
    }
    IntegratedCoreOptions co;
    co.seconds = o.seconds;
    co.femRadius = o.femRadiusMm;
    if (o.quick) co.radii = {35.0, 0.0};
    // The core parts' rows as they come (a run cut short keeps what it measured).
    std::fflush(stdout);
    std::cout.setf(std::ios::unitbuf);
    runIntegratedCore(bs, co, std::cout);
    std::cout.unsetf(std::ios::unitbuf);
    return 0;
}

} // namespace trephine::bench
