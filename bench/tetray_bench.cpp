// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/tetray_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "bench/integrated_core.h"
#include "simulation/common/atomic_file.h"
#include "viewer/tetray/study.h"
#include "viewer/tetray/tetray.h"

namespace trephine::bench {
namespace {

using namespace trephine::tetray;
using tetray::Image; // not trephine::Image (the scene's header brings both)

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

/// The world box of deformed positions.
void boundsOf(const std::vector<glm::vec3>& pos, glm::vec3& bmin, glm::vec3& bmax) {
    bmin = glm::vec3(3e38f);
    bmax = glm::vec3(-3e38f);
    for (const glm::vec3& p : pos) { bmin = glm::min(bmin, p); bmax = glm::max(bmax, p); }
}

/// The resampling path's grid: spacing h over the world box.
GridGeometry gridOver(const glm::vec3& bmin, const glm::vec3& bmax, float h) {
    GridGeometry g;
    g.h = h;
    g.origin = bmin;
    g.dims = glm::ivec3(glm::ceil((bmax - bmin) / h)) + 1;
    return g;
}

/// Straight rays through the box over the last resampled grid `g`.
Renderer::StraightSetup gridCast(const GridGeometry& g, const glm::vec3& bmin, const glm::vec3& bmax, float worldStep) {
    Renderer::StraightSetup s;
    s.kind = 0;
    s.affine.A = glm::mat3(1.0f / g.h);
    s.affine.w0 = g.origin;
    s.affine.v0 = glm::vec3(0.0f);
    s.affine.lo = glm::vec3(0.0f);
    s.affine.hi = glm::vec3(g.dims - 1);
    s.bmin = bmin;
    s.bmax = bmax;
    s.worldStep = worldStep;
    s.sampleGrid = true;
    return s;
}

Params studyParams(Mode mode, float step) {
    Params p;
    p.mode = mode;
    p.step = step;
    p.rounding = Rounding::Floor;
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
        << " voxel, floor rounding, normals corrected by A^T (=F^-T), no jitter, " << o.frames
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
        row("floor rounding, gradient correction F^-T (study default)", base);
        { Params p = base; p.rounding = Rounding::Ceil; row("ceil rounding (the reference's choice; overshoot carried)", p); }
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
        { Params p = base; p.rounding = Rounding::Floor; p.emptySkip = 1; row("floor + empty-space skipping (round 2)", p); }
        { Params p = base; p.rounding = Rounding::Floor; p.emptySkip = 1; p.adaptiveMaxScale = 2.0f; row("floor + skipping + adaptive steps <=2x", p); }
        { Params p = base; p.rounding = Rounding::Floor; p.emptySkip = 1; p.adaptiveMaxScale = 4.0f; row("floor + skipping + adaptive steps <=4x", p); }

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
        glm::vec3 bmin, bmax;
        boundsOf(pos, bmin, bmax);
        const GridGeometry g = gridOver(bmin, bmax, 1.0f);
        std::vector<double> rs;
        for (int i = 0; i < std::max(1, o.frames / 2); ++i) rs.push_back(r->resampleGrid(g));
        std::sort(rs.begin(), rs.end());
        const double resampleMs = rs[rs.size() / 2];
        const Renderer::StraightSetup s = gridCast(g, bmin, bmax, o.step * g.h);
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

namespace {

/// One case of the crossover: the renderer set up with the mesh (deformed), volume and transfer
/// function, the camera, the converged reference, and the world box the resampling grid covers.
struct CrossCase {
    std::string name;
    Camera cam;
    Image ref;
    std::string refHow;
    glm::vec3 bmin{0.0f}, bmax{0.0f};
    float h = 1.0f;          ///< grid spacing (world mm per volume voxel: the volume's resolution)
    double volumeMb = 0.0, meshMb = 0.0;
    std::size_t tets = 0;
};

void crossoverRows(Renderer& r, const CrossCase& c, int frames, std::ostream& out, std::ostringstream& csv) {
    out << "\n### " << c.name << " (" << c.tets << " tets, " << c.cam.width << "x" << c.cam.height << "; reference: " << c.refHow << ")\n";
    out << "| path | option | step (voxel) | ms/frame | dB | memory MB |\n|---|---|---|---|---|---|\n";
    struct Row { std::string path, option; float step; double ms, db; };
    std::vector<Row> resampled, tet;
    // Resampling: rasterise the deformed mesh into a grid at the volume's resolution, then cast it.
    const GridGeometry g = gridOver(c.bmin, c.bmax, c.h);
    const double gridMb = double(g.dims.x) * g.dims.y * g.dims.z * 4.0 / 1048576.0;
    for (float step : {1.0f, 0.5f}) {
        Params p = studyParams(Mode::Fvr, step);
        p.rounding = Rounding::Floor;
        const Renderer::StraightSetup s = gridCast(g, c.bmin, c.bmax, step * g.h);
        std::vector<double> ms;
        Image img;
        for (int i = 0; i < std::max(1, frames); ++i) {
            const double rs = r.resampleGrid(g);
            r.renderStraight(s, c.cam, p, img);
            ms.push_back(rs + img.milliseconds);
        }
        std::sort(ms.begin(), ms.end());
        const Row row{"resample", std::to_string(g.dims.x) + "x" + std::to_string(g.dims.y) + "x" + std::to_string(g.dims.z) + " grid", step, ms[ms.size() / 2],
                      psnr(img, c.ref)};
        resampled.push_back(row);
        out << "| resample + cast | " << row.option << " | " << step << " | " << fmt("%.2f", row.ms) << " | " << fmt("%.1f", row.db)
            << " | " << fmt("%.0f", gridMb + c.volumeMb) << " |\n";
        csv << c.name << ",resample," << row.option << "," << step << "," << row.ms << "," << row.db << "\n";
    }
    struct Opt { const char* name; int skip; float adaptive; };
    const Opt opts[] = {{"floor", 0, 1.0f}, {"floor + empty-space skipping", 1, 1.0f}, {"floor + skipping + adaptive <=2x", 1, 2.0f},
                        {"floor + skipping + adaptive <=4x", 1, 4.0f}, {"ceil (the reference's choice)", 0, 1.0f}};
    for (const Opt& o : opts)
        for (float step : {3.0f, 2.0f, 1.5f, 1.0f, 0.75f, 0.5f, 0.35f}) {
            Params p = studyParams(Mode::Fvr, step);
            p.rounding = std::string(o.name).rfind("ceil", 0) == 0 ? Rounding::Ceil : Rounding::Floor;
            p.emptySkip = o.skip;
            p.adaptiveMaxScale = o.adaptive;
            const Timing t = timeFrames(r, c.cam, p, frames, &c.ref);
            tet.push_back({"tetray", o.name, step, t.ms, t.db});
            out << "| inverse ray deformation | " << o.name << " | " << step << " | " << fmt("%.2f", t.ms) << " | " << fmt("%.1f", t.db)
                << " | " << fmt("%.0f", c.meshMb + c.volumeMb) << " |\n";
            csv << c.name << ",tetray," << o.name << "," << step << "," << t.ms << "," << t.db << "\n";
            out.flush();
        }
    for (const Row& rs : resampled) {
        const Row* best = nullptr;
        for (const Row& t : tet)
            if (t.db >= rs.db - 0.5 && (!best || t.ms < best->ms)) best = &t;
        if (!best) {
            out << "# crossover " << c.name << ": resampling at step " << rs.step << " (" << fmt("%.1f dB", rs.db) << ", "
                << fmt("%.2f ms", rs.ms) << "): no ray-caster row reaches its error within 0.5 dB\n";
            continue;
        }
        out << "# crossover " << c.name << ": resampling at step " << rs.step << " " << fmt("%.2f ms", rs.ms) << " at "
            << fmt("%.1f dB", rs.db) << "; ray caster " << best->option << " step " << best->step << " " << fmt("%.2f ms", best->ms)
            << " at " << fmt("%.1f dB", best->db) << ": ray caster " << fmt("%.2fx", rs.ms / best->ms) << " faster\n";
    }
}

} // namespace

int runTetrayCrossover(const CrossoverOptions& o, std::ostream& out) {
    std::unique_ptr<Renderer> r = o.cpu ? nullptr : makeCudaRenderer();
    const std::string device = r ? cudaRendererDevice() : "CPU";
    if (!r) r = makeCpuRenderer();
    out << "# Ray caster vs resampling at equal error: backend " << r->name() << ", device " << device << "; FVR, "
        << o.frames << " timed frames (median) after a warm-up; resampling time = rasterise the deformed mesh into the grid + cast it\n";
    std::ostringstream csv;
    csv << "case,path,option,step,ms,psnr\n";
    // The real case first (what the trainee sees), then the phantoms.
    if (!o.scene.empty()) {
        const BrainBenchScene sc = loadBrainBenchScene(o.scene);
        r->setVolume(sc.mri, sc.mriDims);
        r->setTransferFunction(mrBrainTransfer()); // the session's (BrainLayer)
        r->setMesh(prepareMesh(sc.brain));
        // A 6 mm push at the opening, as a trainee's tool makes it (σ 12 mm).
        GaussianPush push;
        push.centre = glm::vec3(sc.surface);
        push.offset = -6.0f * glm::vec3(sc.outward);
        push.sigma = 12.0f;
        std::vector<glm::vec3> pos(sc.brain.positions.size());
        for (std::size_t i = 0; i < pos.size(); ++i) pos[i] = push.apply(sc.brain.positions[i]);
        r->setPositions(pos);
        CrossCase c;
        c.name = "default brain + Colin27 MRI, 6 mm push, the session's camera";
        c.cam = lookAt(sc.eye, sc.focal, sc.up, sc.fovYDeg, sc.width, sc.height);
        c.tets = sc.brain.tetCount();
        // The converged image of the same deformed model: the ray caster itself at 0.05 voxel
        // (no analytic inverse exists for a registered mesh).
        Params rp = studyParams(Mode::Fvr, 0.05f);
        rp.rounding = Rounding::Floor;
        r->render(c.cam, rp, c.ref);
        c.refHow = "the ray caster at 0.05 voxel, floor rounding";
        boundsOf(pos, c.bmin, c.bmax);
        // The MRI's voxel size in the mesh's world: the mean |∂world/∂volume| over the tets.
        double scale = 0.0;
        for (std::size_t t = 0; t < sc.brain.tetCount(); ++t) {
            const glm::ivec4 v = sc.brain.tets[t];
            const glm::vec3 w = sc.brain.positions[std::size_t(v.y)] - sc.brain.positions[std::size_t(v.x)];
            const glm::vec3 q = sc.brain.volumeCoords[std::size_t(v.y)] - sc.brain.volumeCoords[std::size_t(v.x)];
            if (glm::length(q) > 1e-6f) scale += glm::length(w) / glm::length(q);
        }
        c.h = float(scale / double(sc.brain.tetCount()));
        c.volumeMb = double(sc.mri.size()) * 4.0 / 1048576.0;
        c.meshMb = (double(sc.brain.vertexCount()) * 72 + double(sc.brain.tetCount()) * 108) / 1048576.0;
        crossoverRows(*r, c, o.frames, out, csv);
    }
    for (int n : o.volumes) {
        const study::Phantom ph = study::makePhantom(n);
        const GaussianPush push = study::defaultPush(n);
        r->setVolume(ph.voxels, ph.dims);
        r->setTransferFunction(study::phantomTransfer());
        TetMesh mesh = study::makeCubeMesh(study::cubesForTets(o.tets), n, glm::vec3(0.0f), glm::vec3(float(n - 1)));
        const std::vector<glm::vec3> pos = study::deformed(mesh, push);
        r->setMesh(prepareMesh(mesh));
        r->setPositions(pos);
        CrossCase c;
        c.name = "phantom " + std::to_string(n) + "^3, pushed";
        c.cam = study::studyCamera(n, o.width, o.height);
        c.tets = mesh.tetCount();
        const float refStep = n > 300 ? 0.1f : 0.05f;
        Params rp = studyParams(Mode::Fvr, refStep);
        r->renderStraight(study::straightPushed(n, push, refStep), c.cam, rp, c.ref);
        c.refHow = "straight rays at " + fmt("%.2f", refStep) + " voxel, exact inverse of the push";
        boundsOf(pos, c.bmin, c.bmax);
        c.volumeMb = double(ph.voxels.size()) * 4.0 / 1048576.0;
        c.meshMb = (double(mesh.vertexCount()) * 72 + double(mesh.tetCount()) * 108) / 1048576.0;
        crossoverRows(*r, c, o.frames, out, csv);
    }
    if (!o.csv.empty()) writeTextAtomically(o.csv, csv.str());
    return 0;
}

} // namespace trephine::bench
