// SPDX-License-Identifier: GPL-2.0-or-later
// bench_governor_core SCENE_DIR [--cpu] [--budgets 8,11,16,33] [--frames N] [--size WxH]
//
// The quality governor on the core parts (no VTK; the GPU machine): the brain's tetrahedral ray
// caster through the opening of an exported integrated scene (bench integrated --export). A
// calibration measures each setting (step, empty-space skipping, adaptive steps) for frame time
// and PSNR against the converged reference (step 0.05 voxel); then, per budget, the governor runs
// a stretch of frames (feedback on the measured times) and its achieved time and error are set
// beside the best fixed setting that meets the same budget. Prints a table and a summary line.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "app/session/quality_governor.h"
#include "bench/integrated_core.h"
#include "simulation/common/error.h"
#include "viewer/tetray/tetray.h"

using namespace trephine;

namespace {

struct Setting {
    std::string label;
    float step;
    int emptySkip;
    float adaptive;
};

std::vector<double> parseList(const std::string& s) {
    std::vector<double> v;
    std::stringstream ss(s);
    std::string x;
    while (std::getline(ss, x, ',')) v.push_back(std::atof(x.c_str()));
    return v;
}

double msOf(tetray::Renderer& r, const tetray::Camera& cam, tetray::Params p, const std::vector<float>* depth, tetray::Image& img, int n) {
    std::vector<double> t;
    for (int i = 0; i < n; ++i) {
        ++p.frame;
        const auto t0 = std::chrono::steady_clock::now();
        r.render(cam, p, img, depth);
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

} // namespace

int main(int argc, char** argv) {
    try {
        if (argc < 2) {
            std::cerr << "usage: bench_governor_core SCENE_DIR [--cpu] [--budgets 8,11,16,33] [--frames N] [--size WxH]\n";
            return 2;
        }
        const std::string dir = argv[1];
        bool cpu = false;
        std::vector<double> budgets{8, 11, 16, 33};
        int frames = 40, width = 0, height = 0;
        for (int i = 2; i < argc; ++i) {
            const std::string a = argv[i];
            const auto next = [&] {
                if (i + 1 >= argc) throw Error(a + ": needs a value");
                return std::string(argv[++i]);
            };
            if (a == "--cpu") cpu = true;
            else if (a == "--budgets") budgets = parseList(next());
            else if (a == "--frames") frames = std::atoi(next().c_str());
            else if (a == "--size") {
                const std::string s = next();
                if (std::sscanf(s.c_str(), "%dx%d", &width, &height) != 2) throw Error("--size " + s + ": expected WxH");
            } else throw Error("unknown option " + a);
        }
        bench::BrainBenchScene scene = bench::loadBrainBenchScene(dir);
        // A smaller viewport (CPU checks): the scene's camera, its depth map subsampled.
        if (width > 0 && (width != scene.width || height != scene.height)) {
            std::vector<float> d(std::size_t(width) * height);
            for (int y = 0; y < height; ++y)
                for (int x = 0; x < width; ++x)
                    d[std::size_t(y) * width + x] = scene.opaqueDepth[std::size_t(y * scene.height / height) * scene.width + x * scene.width / width];
            scene.opaqueDepth = std::move(d);
            scene.width = width;
            scene.height = height;
        }
        std::unique_ptr<tetray::Renderer> r = cpu ? nullptr : tetray::makeCudaRenderer();
        if (!r) r = tetray::makeCpuRenderer();
        r->setMesh(tetray::prepareMesh(scene.brain));
        r->setVolume(scene.mri, scene.mriDims);
        r->setTransferFunction(tetray::mrBrainTransfer());
        const tetray::Camera cam = tetray::lookAt(scene.eye, scene.focal, scene.up, scene.fovYDeg, scene.width, scene.height);
        tetray::Params base;
        base.mode = tetray::Mode::Fvr;
        base.illumination = tetray::Illumination::GradientCorrection;
        base.headlight = 1;
        const std::vector<float>* depth = &scene.opaqueDepth;
        std::printf("Quality governor on the brain's tetrahedral ray caster (%s), %dx%d through the opening, %zu tets\n", r->name(),
                    scene.width, scene.height, scene.brain.tets.size());

        // Calibration: every setting against the converged reference.
        tetray::Image ref, img;
        tetray::Params rp = base;
        rp.step = 0.05f;
        const double refMs = msOf(*r, cam, rp, depth, ref, 1);
        std::vector<Setting> settings;
        for (float s : {0.25f, 0.5f, 1.0f, 1.5f, 2.0f, 3.0f}) {
            char b[96];
            std::snprintf(b, sizeof b, "step %.2f vox", s);
            settings.push_back({b, s, 0, 1.0f});
            std::snprintf(b, sizeof b, "step %.2f vox, empty skip", s);
            settings.push_back({b, s, 1, 1.0f});
            std::snprintf(b, sizeof b, "step %.2f vox, empty skip, adaptive 4x", s);
            settings.push_back({b, s, 1, 4.0f});
        }
        session::TradeTable table;
        table.component = "brain";
        table.pixels = double(scene.width) * scene.height;
        table.source = std::string("calibrated on ") + r->name();
        std::printf("\nsetting                                   ms/frame     dB\n");
        for (const Setting& s : settings) {
            tetray::Params p = base;
            p.step = s.step;
            p.emptySkip = s.emptySkip;
            p.adaptiveMaxScale = s.adaptive;
            msOf(*r, cam, p, depth, img, 1); // warm-up
            const double ms = msOf(*r, cam, p, depth, img, cpu ? 1 : 9);
            const double db = tetray::psnr(img, ref);
            table.points.push_back({s.label, {{"step", s.step}, {"empty_skip", double(s.emptySkip)}, {"adaptive", s.adaptive}}, ms, db});
            std::printf("%-40s %9.2f %7.1f\n", s.label.c_str(), ms, db);
        }
        table.points.push_back({"step 0.05 vox (converged reference)", {{"step", 0.05}, {"empty_skip", 0}, {"adaptive", 1}}, refMs,
                                std::numeric_limits<double>::infinity()});
        std::printf("%-40s %9.2f     ref\n", "step 0.05 vox (converged reference)", refMs);

        session::QualityGovernor g;
        std::printf("\nbudget ms | governor: setting, achieved ms (2nd half), dB | best fixed meeting it: setting, ms, dB | governor − fixed dB\n");
        bool ge = true;
        for (double budget : budgets) {
            g.setTables({table});
            g.setBudgetMs(budget);
            std::vector<double> ms;
            session::GovernorChoice c;
            for (int f = 0; f < frames; ++f) {
                g.interacted(); // the tool moves every frame: the budget holds
                c = g.next({{"brain", table.pixels, 1.0}});
                const auto& k = table.points[std::size_t(c.point[0])].knobs;
                tetray::Params p = base;
                p.step = float(k.at("step"));
                p.emptySkip = int(k.at("empty_skip"));
                p.adaptiveMaxScale = float(k.at("adaptive"));
                p.frame = unsigned(f);
                const auto t0 = std::chrono::steady_clock::now();
                r->render(cam, p, img, depth);
                const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                ms.push_back(t);
                g.observeFrame(c, t);
            }
            double achieved = 0;
            for (std::size_t i = ms.size() / 2; i < ms.size(); ++i) achieved += ms[i] / double(ms.size() - ms.size() / 2);
            // Errors capped at the table's converged dB (an exact match is not "more" accurate).
            const double govDb = std::min(tetray::psnr(img, ref), table.convergedDb);
            const auto capped = [&](std::size_t i) { return std::min(table.points[i].errorDb, table.convergedDb); };
            int best = -1;
            for (std::size_t i = 0; i < table.points.size(); ++i)
                if (table.points[i].costMs <= budget &&
                    (best < 0 || capped(i) > capped(std::size_t(best)) ||
                     (capped(i) == capped(std::size_t(best)) && table.points[i].costMs < table.points[std::size_t(best)].costMs)))
                    best = int(i);
            const std::string gl = table.points[std::size_t(c.point[0])].label;
            if (best >= 0) {
                const auto& b = table.points[std::size_t(best)];
                const double bDb = capped(std::size_t(best));
                std::printf("%9.1f | %-40s %7.2f %6.1f | %-40s %7.2f %6.1f | %+5.1f\n", budget, gl.c_str(), achieved, govDb, b.label.c_str(), b.costMs,
                            bDb, govDb - bDb);
                if (govDb + 0.05 < bDb) ge = false;
            } else {
                std::printf("%9.1f | %-40s %7.2f %6.1f | (no fixed setting meets it) |\n", budget, gl.c_str(), achieved, govDb);
            }
        }
        std::printf("summary: governor at least as accurate as the best fixed setting at every budget: %s (%s)\n", ge ? "yes" : "no",
                    r->name());
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_governor_core: %s\n", e.what());
        return 1;
    }
}
