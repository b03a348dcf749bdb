// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/tetray_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "simulation/common/atomic_file.h"
#include "viewer/tetray/study.h"
#include "viewer/tetray/tetray.h"

namespace trephine::bench {
namespace {

using namespace trephine::tetray;

struct Variant {
    const char* name;
    int smoothRay, smoothGradient;
};
constexpr Variant kVariants[] = {{"Basic", 0, 0}, {"Smooth ray", 1, 0}, {"Smooth gradients", 0, 1}, {"Smooth ray+gradients", 1, 1}};

std::string fmt(const char* f, double a) {
    char b[64];
    std::snprintf(b, sizeof b, f, a);
    return b;
}

struct Timing {
    double ms = 0.0;
    double db = 0.0;
    Image img;
};

Timing timeFrames(Renderer& r, const Camera& cam, const Params& p, int frames, const Image* ref,
                  const std::vector<float>* opaque = nullptr) {
    Timing t;
    r.render(cam, p, t.img, opaque); // warm-up (and the image measured)
    std::vector<double> ms;
    for (int i = 0; i < frames; ++i) {
        Image tmp;
        r.render(cam, p, tmp, opaque);
        ms.push_back(tmp.milliseconds);
    }
    std::sort(ms.begin(), ms.end());
    t.ms = ms.empty() ? t.img.milliseconds : ms[ms.size() / 2];
    t.db = ref ? psnr(t.img, *ref) : 0.0;
    return t;
}

Params studyParams(Mode mode, float step) {
    Params p;
    p.mode = mode;
    p.step = step;
    p.rounding = Rounding::Ceil;
    p.illumination = Illumination::GradientCorrection;
    p.isovalue = 0.3f;
    p.headlight = 0;
    p.lightDir = glm::normalize(glm::vec3(0.4f, -0.7f, 0.6f));
    return p;
}

void writeSvg(const std::string& path, const std::vector<int>& tets, const std::map<std::string, std::vector<double>>& fps,
              const std::map<std::string, std::vector<double>>& db, const std::string& device) {
    const int W = 980, H = 420, panel = 440, top = 50, ph = 300;
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n"
      << "<text x='20' y='22' font-size='15'>Tetrahedral ray caster: FPS and error vs mesh size (" << device << ")</text>\n";
    const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"};
    auto drawPanel = [&](int x0, const std::map<std::string, std::vector<double>>& data, const char* ylabel, bool logy) {
        double lo = 1e300, hi = -1e300;
        for (const auto& [k, v] : data)
            for (double y : v)
                if (y > 0 && std::isfinite(y)) { lo = std::min(lo, y); hi = std::max(hi, y); }
        if (!(hi > lo)) { lo = 0; hi = 1; }
        if (logy) { lo = std::log10(lo) - 0.1; hi = std::log10(hi) + 0.1; }
        else { const double m = 0.05 * (hi - lo); lo -= m; hi += m; }
        const double xl = std::log10(double(tets.front())) - 0.1, xh = std::log10(double(tets.back())) + 0.1;
        auto X = [&](double t) { return x0 + 50 + (std::log10(t) - xl) / (xh - xl) * (panel - 70); };
        auto Y = [&](double y) { return top + ph - ((logy ? std::log10(y) : y) - lo) / (hi - lo) * ph; };
        s << "<rect x='" << x0 + 50 << "' y='" << top << "' width='" << panel - 70 << "' height='" << ph
          << "' fill='none' stroke='#444'/>\n";
        s << "<text x='" << x0 + 5 << "' y='" << top - 8 << "'>" << ylabel << "</text>\n";
        for (int i = 0; i <= 4; ++i) {
            const double v = lo + (hi - lo) * i / 4.0;
            const double shown = logy ? std::pow(10.0, v) : v;
            s << "<text x='" << x0 + 5 << "' y='" << Y(logy ? shown : v) + 4 << "'>" << fmt(shown >= 100 ? "%.0f" : "%.1f", shown)
              << "</text>\n";
        }
        for (int t : tets)
            s << "<text x='" << X(t) - 14 << "' y='" << top + ph + 16 << "'>" << fmt("%.0fk", t / 1000.0) << "</text>\n";
        s << "<text x='" << x0 + panel / 2 - 20 << "' y='" << top + ph + 34 << "'>tetrahedra</text>\n";
        int c = 0;
        for (const auto& [k, v] : data) {
            s << "<polyline fill='none' stroke-width='2' stroke='" << colours[(c / 2) % 4] << "'"
              << (k.find("iso") != std::string::npos ? " stroke-dasharray='6,3'" : "") << " points='";
            for (std::size_t i = 0; i < v.size() && i < tets.size(); ++i)
                if (v[i] > 0) s << X(tets[i]) << "," << Y(v[i]) << " ";
            s << "'/>\n";
            ++c;
        }
    };
    drawPanel(0, fps, "frames per second (log)", true);
    drawPanel(panel + 40, db, "PSNR vs converged reference (dB)", false);
    int c = 0, row = 0;
    for (const auto& [k, v] : fps) {
        (void)v;
        s << "<text x='" << 60 + (row % 4) * 230 << "' y='" << H - 18 + (row / 4) * 14 - 10 << "' fill='" << colours[(c / 2) % 4] << "'>"
          << k << "</text>\n";
        ++c;
        ++row;
    }
    s << "</svg>\n";
    writeTextAtomically(path, s.str());
}

} // namespace

int runTetrayStudy(const TetrayStudyOptions& o, std::ostream& out) {
    std::unique_ptr<Renderer> r = o.cpu ? nullptr : makeCudaRenderer();
    std::string device = r ? cudaRendererDevice() : "CPU";
    if (!r) r = makeCpuRenderer();
    out << "# Tetrahedral ray caster study (reference 4.5): backend " << r->name() << ", device " << device << "\n";
    out << "# viewport " << o.size << "x" << o.size << ", phantom " << o.volume << "^3, step " << o.step
        << " voxel, ceil rounding, normals corrected by A^T (=F^-T), no jitter, " << o.frames
        << " timed frames (median) after a warm-up; error = PSNR of RGB vs the converged reference (straight rays, step "
        << o.referenceStep << ", exact per-sample inverse of the analytic push by Newton, normals by its exact Jacobian)\n";
    const int n = o.volume;
    const study::Phantom ph = study::makePhantom(n);
    const GaussianPush push = study::defaultPush(n);
    const Camera cam = study::studyCamera(n, o.size, o.size);
    r->setVolume(ph.voxels, ph.dims);
    r->setTransferFunction(study::phantomTransfer());

    // Converged references (they depend on the mode only).
    std::map<int, Image> ref;
    for (Mode mode : {Mode::Fvr, Mode::Isosurface}) {
        Params p = studyParams(mode, o.referenceStep);
        p.illumination = Illumination::GradientCorrection; // exact: the map's Jacobian per sample
        r->renderStraight(study::straightPushed(n, push, o.referenceStep), cam, p, ref[int(mode)]);
        out << "# reference " << (mode == Mode::Fvr ? "FVR" : "iso") << ": " << fmt("%.0f", ref[int(mode)].milliseconds) << " ms, "
            << fmt("%.0f", ref[int(mode)].samplesPerTracedRay) << " samples/pixel\n";
    }
    const glm::vec3 lo(0.0f), hi(float(n - 1));

    std::map<std::string, std::vector<double>> fpsSeries, dbSeries;
    std::ostringstream csv;
    csv << "table,tets,variant,mode,step,ms,fps,psnr\n";
    out << "\n## FPS and error per mesh size (Table 4.1 models; Fig. 4.21 FVR, Fig. 4.22 isosurface)\n";
    out << "| tets | vertices | coverage | variant | FVR FPS | FVR dB | iso FPS | iso dB | tets/ray | samples/ray |\n";
    out << "|---|---|---|---|---|---|---|---|---|---|\n";
    double basicFvr520 = 0, basicIso520 = 0;
    int largest = 0;
    for (int target : o.tets) {
        const int cubes = study::cubesForTets(target);
        TetMesh mesh = study::makeCubeMesh(cubes, n, lo, hi);
        r->setMesh(prepareMesh(mesh));
        r->setPositions(study::deformed(mesh, push));
        for (const Variant& v : kVariants) {
            Timing t[2];
            for (Mode mode : {Mode::Fvr, Mode::Isosurface}) {
                Params p = studyParams(mode, o.step);
                p.smoothRay = v.smoothRay;
                p.smoothGradient = v.smoothGradient;
                t[int(mode)] = timeFrames(*r, cam, p, o.frames, &ref[int(mode)]);
                const std::string key = std::string(v.name) + (mode == Mode::Fvr ? " FVR" : " iso");
                fpsSeries[key].push_back(1000.0 / t[int(mode)].ms);
                dbSeries[key].push_back(t[int(mode)].db);
                csv << "size," << mesh.tetCount() << "," << v.name << "," << (mode == Mode::Fvr ? "fvr" : "iso") << "," << o.step << ","
                    << t[int(mode)].ms << "," << 1000.0 / t[int(mode)].ms << "," << t[int(mode)].db << "\n";
            }
            const double cover = double(t[0].img.pixelsTraced) / double(o.size) / double(o.size);
            out << "| " << mesh.tetCount() << " | " << mesh.vertexCount() << " | " << fmt("%.0f %%", 100.0 * cover) << " | " << v.name
                << " | " << fmt("%.1f", 1000.0 / t[0].ms) << " | " << fmt("%.1f", t[0].db) << " | " << fmt("%.1f", 1000.0 / t[1].ms)
                << " | " << fmt("%.1f", t[1].db) << " | " << fmt("%.0f", t[0].img.tetsPerTracedRay) << " | "
                << fmt("%.0f", t[0].img.samplesPerTracedRay) << " |\n";
            if (v.smoothRay == 0 && v.smoothGradient == 0 && int(mesh.tetCount()) >= largest) {
                largest = int(mesh.tetCount());
                basicFvr520 = 1000.0 / t[0].ms;
                basicIso520 = 1000.0 / t[1].ms;
            }
        }
        out.flush();
    }

    // Sampling-rate sweep (Fig. 4.23) and the alternatives on the sweep model.
    {
        const int cubes = study::cubesForTets(o.sweepTets);
        TetMesh mesh = study::makeCubeMesh(cubes, n, lo, hi);
        const std::vector<glm::vec3> pos = study::deformed(mesh, push);
        r->setMesh(prepareMesh(mesh));
        r->setPositions(pos);
        out << "\n## Sampling-rate sweep, FVR, " << mesh.tetCount() << " tets (Fig. 4.23): FPS / dB\n";
        out << "| step (voxel) | Basic | Smooth ray | Smooth gradients | Smooth ray+gradients |\n|---|---|---|---|---|\n";
        for (float step : {2.0f, 1.0f, 0.5f, 0.25f, 0.125f}) {
            out << "| " << step;
            for (const Variant& v : kVariants) {
                Params p = studyParams(Mode::Fvr, step);
                p.smoothRay = v.smoothRay;
                p.smoothGradient = v.smoothGradient;
                const Timing t = timeFrames(*r, cam, p, o.frames, &ref[0]);
                out << " | " << fmt("%.1f", 1000.0 / t.ms) << " / " << fmt("%.1f", t.db);
                csv << "sweep," << mesh.tetCount() << "," << v.name << ",fvr," << step << "," << t.ms << "," << 1000.0 / t.ms << ","
                    << t.db << "\n";
            }
            out << " |\n";
            out.flush();
        }

        out << "\n## Alternatives, Basic FVR at step " << o.step << ", " << mesh.tetCount() << " tets: ms / dB\n";
        out << "| option | ms | FPS | dB |\n|---|---|---|---|\n";
        auto row = [&](const std::string& name, const Params& p) {
            const Timing t = timeFrames(*r, cam, p, o.frames, &ref[int(p.mode)]);
            out << "| " << name << " | " << fmt("%.2f", t.ms) << " | " << fmt("%.1f", 1000.0 / t.ms) << " | " << fmt("%.1f", t.db) << " |\n";
            return t;
        };
        Params base = studyParams(Mode::Fvr, o.step);
        row("ceil rounding, gradient correction F^-T (study default)", base);
        { Params p = base; p.rounding = Rounding::Floor; row("floor rounding", p); }
        { Params p = base; p.rounding = Rounding::None; row("no rounding", p); }
        { Params p = base; p.illumination = Illumination::LightTransform; row("light/camera transformed by F^-1 (the reference's choice)", p); }
        { Params p = base; p.illumination = Illumination::LightTransform; p.smoothGradient = 1; row("light transform, smooth gradients", p); }
        { Params p = base; p.illumination = Illumination::Off; row("no illumination correction", p); }
        { Params p = base; p.smoothGradient = 1; row("smooth gradients, gradient correction", p); }
        { Params p = base; p.jitter = 1.0f; row("stochastic jittering (1 step)", p); }
        { Params p = base; p.smoothRay = 1; p.newtonIterations = 0; row("smooth ray, linear dt only (no Newton)", p); }
        { Params p = base; p.smoothRay = 1; row("smooth ray, 2 Newton iterations", p); }
        { Params p = base; p.arbitraryOrientation = 1; row("entry layers, arbitrary orientation (odd layers)", p); }
        { Params p = base; p.orientationCheck = 1; row("orientation check (Alg. 4.3)", p); }
        { Params p = base; p.layers = 1; row("1 entry layer instead of 5", p); }

        // Only what the scene needs: an opaque skull with a round opening (20 % of the pixels
        // visible) in front of the mesh.
        std::vector<float> opaque(std::size_t(o.size) * std::size_t(o.size));
        for (int y = 0; y < o.size; ++y)
            for (int x = 0; x < o.size; ++x) {
                const double dx = (x + 0.5) / o.size - 0.5, dy = (y + 0.5) / o.size - 0.5;
                opaque[std::size_t(y) * std::size_t(o.size) + std::size_t(x)] = dx * dx + dy * dy < 0.2 / 3.14159265 ? 3.0e38f : 1.0f;
            }
        const Timing masked = timeFrames(*r, cam, base, o.frames, nullptr, &opaque);
        out << "| skull in front, opening of 20 % of the viewport (rays only there) | " << fmt("%.2f", masked.ms) << " | "
            << fmt("%.1f", 1000.0 / masked.ms) << " | - |\n";

        // The path the reference avoids: deform, resample into a grid, ray cast the grid.
        out << "\n## Resampling path vs inverse ray deformation, " << mesh.tetCount() << " tets, step " << o.step << "\n";
        GridGeometry g;
        g.h = 1.0f;
        glm::vec3 bmin(3e38f), bmax(-3e38f);
        for (const glm::vec3& p : pos) { bmin = glm::min(bmin, p); bmax = glm::max(bmax, p); }
        g.origin = bmin;
        g.dims = glm::ivec3(glm::ceil((bmax - bmin) / g.h)) + 1;
        std::vector<double> rs;
        for (int i = 0; i < std::max(1, o.frames / 2); ++i) rs.push_back(r->resampleGrid(g));
        std::sort(rs.begin(), rs.end());
        const double resampleMs = rs[rs.size() / 2];
        Renderer::StraightSetup s;
        s.kind = 0;
        s.affine.A = glm::mat3(1.0f / g.h);
        s.affine.w0 = g.origin;
        s.affine.v0 = glm::vec3(0.0f);
        s.affine.lo = glm::vec3(0.0f);
        s.affine.hi = glm::vec3(g.dims - 1);
        s.bmin = bmin;
        s.bmax = bmax;
        s.worldStep = o.step * g.h;
        s.sampleGrid = true;
        const double gridMb = double(g.dims.x) * g.dims.y * g.dims.z * 4.0 / 1048576.0;
        const double meshMb = (double(mesh.vertexCount()) * (12 + 12 + 12 + 36) + double(mesh.tetCount()) * (16 + 16 + 36 + 36 + 4)) /
                              1048576.0;
        out << "| path | mode | ms/frame | FPS | dB | memory |\n|---|---|---|---|---|---|\n";
        for (Mode mode : {Mode::Fvr, Mode::Isosurface}) {
            Params p = studyParams(mode, o.step);
            Image img;
            std::vector<double> ms;
            for (int i = 0; i < std::max(1, o.frames); ++i) {
                r->renderStraight(s, cam, p, img);
                ms.push_back(img.milliseconds);
            }
            std::sort(ms.begin(), ms.end());
            const double renderMs = ms[ms.size() / 2];
            const Timing tet = timeFrames(*r, cam, p, o.frames, &ref[int(mode)]);
            const char* mname = mode == Mode::Fvr ? "FVR" : "iso";
            out << "| resample " << g.dims.x << "x" << g.dims.y << "x" << g.dims.z << " grid + ray cast | " << mname << " | "
                << fmt("%.2f", resampleMs) << " + " << fmt("%.2f", renderMs) << " = " << fmt("%.2f", resampleMs + renderMs) << " | "
                << fmt("%.1f", 1000.0 / (resampleMs + renderMs)) << " | " << fmt("%.1f", psnr(img, ref[int(mode)])) << " | "
                << fmt("%.0f MB grid", gridMb) << " |\n";
            out << "| inverse ray deformation (Basic) | " << mname << " | " << fmt("%.2f", tet.ms) << " | " << fmt("%.1f", 1000.0 / tet.ms)
                << " | " << fmt("%.1f", tet.db) << " | " << fmt("%.0f MB mesh", meshMb) << " |\n";
            if (mode == Mode::Fvr)
                out << "# resampling/inverse time ratio (FVR): " << fmt("%.2f", (resampleMs + renderMs) / tet.ms) << "\n";
        }
    }
    if (!o.svg.empty()) writeSvg(o.svg, o.tets, fpsSeries, dbSeries, device);
    if (!o.csv.empty()) writeTextAtomically(o.csv, csv.str());
    out << "\nBasic FVR on " << largest << " tets: " << fmt("%.1f", basicFvr520) << " FPS, isosurface " << fmt("%.1f", basicIso520)
        << " FPS at " << o.size << "x" << o.size << " on " << device << " (" << r->name() << ")\n";
    return 0;
}

} // namespace trephine::bench
