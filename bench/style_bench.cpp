// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/style_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkVolume.h>

#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "stylefx/io/library_io.h"
#include "stylefx/render/packed_styles.h"
#include "stylefx/render/style_preview.h"
#include "stylefx/render/styled_render.h"
#include "viewer/core/rigid_study.h"
#include "viewer/core/vtk_image.h"

namespace trephine::bench {

using viewer::rigid::Frame;
using viewer::rigid::Scene;

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

int runStyleStudy(const StyleStudyOptions& opt, std::ostream& out) {
    if (opt.caseDir.empty()) throw Error("bench styles: --case is required (the default case's CT)");
    const PatientCase c = PatientCase::open(opt.caseDir);
    const Image ct = c.ct();
    const stylefx::StyleLibrary lib = stylefx::defaultLibrary();
    const stylefx::StyledCamera cam = stylefx::frontCamera(ct);
    auto vtkImage = viewer::toVtkImage(ct);
    char line[256];
    std::ostringstream csv;
    csv << "mode,size,unstyled_ms,styled_ms,overhead_pct,psnr_vs_cpu_db\n";
    out << "Styles through the VTK path (RigidVolumeMapper) on the default CT from the front, sample distance " << opt.stepMm
        << " mm (FVR) and " << opt.isoStepMm << " mm (isosurface, exact crossings), median of " << opt.frames
        << " frames; unstyled = VTK's shading in the same mapper (CT-Bone preset for FVR, the refined 400 HU isosurface); "
        << "dB = styled frame against the CPU reference (stylefx/render), single samples per pixel.\n\n"
        << "| mode | size | unstyled ms | styled ms | styles cost | styled vs CPU |\n|---|---:|---:|---:|---:|---:|\n";
    double worstOverhead = 0;
    for (const int size : opt.sizes) {
        Scene s(size, size);
        s.setInput(vtkImage);
        s.volume()->SetUserMatrix(viewer::patientMatrix(ct.geometry()));
        s.lookAt({cam.eye.x, cam.eye.y, cam.eye.z}, {cam.focal.x, cam.focal.y, cam.focal.z}, {cam.up.x, cam.up.y, cam.up.z});
        s.mapper()->SetStyleLibrary(stylefx::pack(lib, lib.ct));
        for (const bool iso : {false, true}) {
            if (iso)
                s.setIsosurfaces({400}, {{0.95, 0.92, 0.85}});
            else
                s.setComposite("CT-Bone");
            s.setSampleDistance(iso ? opt.isoStepMm : opt.stepMm);
            s.mapper()->StyleRenderingOff();
            const Frame plain = s.render(opt.frames);
            s.mapper()->StyleRenderingOn();
            const Frame styled = s.render(opt.frames);
            stylefx::StyledRenderOptions o;
            o.width = o.height = size;
            o.stepMm = float(opt.stepMm);
            o.isosurface = iso;
            o.isovalue = 400.0f;
            o.earlyTermination = 1.0f - 1.0f / 255.0f;
            const double db = viewer::rigid::psnr(styled, viewer::rigid::frameOf(stylefx::renderStyled(ct, lib, lib.ct, cam, o)));
            const double overhead = 100.0 * (styled.ms / plain.ms - 1.0);
            worstOverhead = std::max(worstOverhead, overhead);
            std::snprintf(line, sizeof line, "| %s | %d² | %.0f | %.0f | %+.0f %% | %.1f dB |\n", iso ? "isosurface" : "FVR", size, plain.ms,
                          styled.ms, overhead, db);
            out << line;
            std::snprintf(line, sizeof line, "%s,%d,%.2f,%.2f,%.1f,%.2f\n", iso ? "iso" : "fvr", size, plain.ms, styled.ms, overhead, db);
            csv << line;
        }
    }
    // The designer's light drag at 256²: each move re-synthesises the maps, uploads them and
    // renders (the preview's own sample distance), against the CPU reference it replaced.
    stylefx::StylePreview preview(ct, 256);
    stylefx::StyleLibrary dragged = lib;
    const Frame still = [&] {
        const viewer::RgbImage im = preview.render(dragged); // shaders built, volume uploaded
        Frame f;
        f.width = im.width, f.height = im.height;
        for (std::uint8_t v : im.rgb) f.rgb.push_back(float(v) / 255.0f);
        return f;
    }();
    {
        const viewer::RgbImage im = preview.render(dragged, true);
        Frame f;
        f.width = im.width, f.height = im.height;
        for (std::uint8_t v : im.rgb) f.rgb.push_back(float(v) / 255.0f);
        std::snprintf(line, sizeof line, "\nDesigner preview at 256²: the drag's frames (twice the sample distance) are %.1f dB from the release's\n",
                      viewer::rigid::psnr(f, still));
        out << line;
    }
    std::vector<double> gpu, synth;
    for (int i = 0; i < opt.drags; ++i) {
        const float a = 0.3f * float(i);
        dragged.light = glm::normalize(glm::vec3(std::cos(a), std::sin(a), 1.2f));
        auto t0 = std::chrono::steady_clock::now();
        (void)stylefx::synthesizeAll(dragged, 128);
        synth.push_back(msSince(t0));
        preview.render(dragged, true);
        gpu.push_back(preview.lastMs());
    }
    std::sort(gpu.begin(), gpu.end());
    std::sort(synth.begin(), synth.end());
    stylefx::StyledRenderOptions co;
    co.width = co.height = 256;
    auto t0 = std::chrono::steady_clock::now();
    (void)stylefx::renderStyledCt(ct, dragged, co);
    const double cpuMs = msSince(t0);
    const double gpuMs = gpu[gpu.size() / 2];
    out << "Designer, light drag at 256² (" << opt.drags << " moves, median): GPU path ";
    std::snprintf(line, sizeof line, "%.0f ms per update (%.1f Hz; of it sphere-map synthesis %.1f ms), CPU reference %.0f ms (%.1f Hz)\n",
                  gpuMs, 1000.0 / gpuMs, synth[synth.size() / 2], cpuMs, 1000.0 / cpuMs);
    out << line;
    std::snprintf(line, sizeof line, "styles: worst cost over VTK's shading %+.0f %% (target <= 25 %%); designer drag %.1f Hz at 256^2 (target >= 10 Hz)\n",
                  worstOverhead, 1000.0 / gpuMs);
    out << line;
    std::snprintf(line, sizeof line, "designer,256,%.2f,%.2f,,\n", cpuMs, gpuMs);
    csv << line;
    if (!opt.csv.empty()) writeTextAtomically(opt.csv, csv.str());
    return 0;
}

} // namespace trephine::bench
