// SPDX-License-Identifier: GPL-2.0-or-later
// `trephine bench …`: the benchmarks' verb family, registered from bench/ (app/ never includes
// bench/). Linked into the trephine executable as an object library so that its registration runs.
#include <tuple>
#include <chrono>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "app/cli.h"
#include "app/simulation.h"
#include "bench/fem_bench.h"
#include "bench/governor_bench.h"
#include "bench/integrated_desktop.h"
#include "bench/rigid_bench.h"
#include "bench/style_bench.h"
#include "bench/risk_bench.h"
#include "bench/tetray_bench.h"
#include "planning/brain/risk_structures.h"
#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "simulation/drill/burrs.h"
#include "simulation/drill/plunge.h"
#include "simulation/image/ray_march.h"
#include "viewer/core/offscreen.h"

namespace trephine::bench {
namespace {

void addBenchVerbs(CLI::App& app, int& rc) {
    CLI::App* benchCmd = app.add_subcommand("bench", "Benchmarks (print a table and a summary line)");
    benchCmd->require_subcommand(1);

    struct Fem {
        FemBenchOptions o;
        bool quick = false;
    };
    auto fem = std::make_shared<Fem>();
    CLI::App* benchFem = benchCmd->add_subcommand("fem", "TLED FEM: us/step, bandwidth, bytes per element, CPU vs CUDA");
    benchFem->add_flag("--quick", fem->quick, "Only 12k and 53k tets");
    benchFem->add_flag("--validate", fem->o.validate, "Also the fine-mesh cantilever (GPU)");
    benchFem->add_option("--svg", fem->o.svg, "Write a plot of us/step vs tets");
    benchFem->add_option("--cpu-max", fem->o.cpuMaxTets, "Largest mesh measured on the CPU");
    benchFem->callback([fem, &rc] {
        FemBenchOptions o = fem->o;
        if (fem->quick) o.sizes = {12000, 53000};
        rc = runFemBench(o, std::cout);
    });

    auto gov = std::make_shared<GovernorBenchOptions>();
    auto govSizeP = std::make_shared<std::string>("640x480");
    CLI::App* benchGov = benchCmd->add_subcommand(
        "governor", "Quality governor vs the best fixed setting vs VTK's AutoAdjustSampleDistances per frame budget (3D pane, case CT)");
    benchGov->add_option("--case", gov->caseFolder, "Case folder")->required();
    benchGov->add_option("--size", *govSizeP, "WIDTHxHEIGHT (default 640x480)");
    benchGov->add_option("--budgets", gov->budgetsMs, "Frame budgets in ms (default 250 500 1000)");
    benchGov->add_option("--frames", gov->frames, "Frames of the camera path per budget (default 12)");
    benchGov->add_flag("--iso", gov->iso, "The refined isosurface instead of FVR");
    benchGov->add_flag("--quick-calibration", gov->quickCalibration, "Calibrate with fewer settings");
    benchGov->add_option("--tables", gov->tablesJson, "Trade tables from trephine calibrate --out (default: calibrate now)");
    benchGov->add_option("--svg", gov->svg, "Write a plot of error vs achieved frame time");
    benchGov->callback([gov, govSizeP, &rc] {
        std::tie(gov->width, gov->height) = app::parseSize(*govSizeP);
        rc = runGovernorBench(*gov, std::cout);
    });

    struct Tetray {
        TetrayStudyOptions o;
        bool quick = false;
    };
    auto tr = std::make_shared<Tetray>();
    CLI::App* benchTetray = benchCmd->add_subcommand("tetray", "Tetrahedral ray caster study: FPS and error per mesh size and option");
    benchTetray->add_flag("--quick", tr->quick, "Small: 192x192, 64^3 phantom, 1.7k and 11k tets");
    benchTetray->add_flag("--cpu", tr->o.cpu, "Force the CPU backend");
    benchTetray->add_option("--size", tr->o.size, "Viewport edge in pixels (default 1000)");
    benchTetray->add_option("--frames", tr->o.frames, "Timed frames per configuration");
    benchTetray->add_option("--svg", tr->o.svg, "Write a plot of FPS and error vs mesh size");
    benchTetray->callback([tr, &rc] {
        TetrayStudyOptions o = tr->o;
        if (tr->quick) {
            const int size = o.size;
            o.size = 192, o.volume = 64, o.tets = {1700, 11000}, o.sweepTets = 11000, o.frames = 2, o.referenceStep = 0.1f;
            if (size != 1000) o.size = size;
        }
        rc = runTetrayStudy(o, std::cout);
    });

    auto ib = std::make_shared<IntegratedBenchOptions>();
    CLI::App* benchIntegrated = benchCmd->add_subcommand(
        "integrated", "Integrated simulator: skull + brain frame, brain FEM alone (region vs whole), ray caster alone, haptics with the FEM thread");
    benchIntegrated->add_option("--case", ib->caseDir, "Case folder (with a brain model)")->required();
    benchIntegrated->add_option("--plan", ib->planPath, "Plan (default: the case's plan.json)");
    benchIntegrated->add_option("--width", ib->width, "Viewport width (default 1920)");
    benchIntegrated->add_option("--height", ib->height, "Viewport height (default 1080)");
    benchIntegrated->add_option("--seconds", ib->seconds, "Each timed part (default 4)");
    benchIntegrated->add_option("--fem-radius", ib->femRadiusMm, "The brain's dynamic region in the session rows (mm, default 35)");
    benchIntegrated->add_option("--export", ib->exportDir, "Also write the scene for bench_integrated_core (a machine without VTK)");
    benchIntegrated->add_flag("--quick", ib->quick, "640x360, 1.5 s parts (smoke run)");
    benchIntegrated->add_flag("--export-only", ib->exportOnly, "With --export: write the scene and stop (for the GPU machine)");
    benchIntegrated->callback([ib, &rc] { rc = runIntegratedBench(*ib); });

    struct Haptics {
        app::HapticsBenchOptions o;
        bool noRender = false;
    };
    auto hb = std::make_shared<Haptics>();
    CLI::App* benchHaptics = benchCmd->add_subcommand("haptics", "Haptic loop: rate, period jitter and tick cost while drilling the case's CT");
    benchHaptics->add_option("--case", hb->o.caseDir, "Case folder")->required();
    benchHaptics->add_option("--plan", hb->o.planPath, "Plan (default: the case's plan.json)");
    benchHaptics->add_option("--seconds", hb->o.seconds, "Session length (default 10)");
    benchHaptics->add_flag("--no-render", hb->noRender, "Do not render meanwhile");
    benchHaptics->add_flag("--pin", hb->o.pin, "Pin the haptic thread to the last core and keep the renderer off it (for comparison)");
    benchHaptics->callback([hb, &rc] {
        app::HapticsBenchOptions o = hb->o;
        o.render = !hb->noRender;
        rc = app::runHapticsBench(o);
    });

    struct Rigid {
        RigidStudyOptions o;
        bool quick = false, noAnalytic = false;
    };
    auto rg = std::make_shared<Rigid>();
    CLI::App* benchRigid = benchCmd->add_subcommand(
        "rigid", "Rigid rendering study: stock vs refined isosurfaces, FVR with and without jitter, shadows, sub-box upload");
    benchRigid->add_option("--case", rg->o.caseDir, "Case folder whose CT to use (the default case)");
    benchRigid->add_flag("--quick", rg->quick, "Small: 256x256, one frame, reference at 0.1 mm");
    benchRigid->add_flag("--no-analytic", rg->noAnalytic, "Only the CT (no sphere, no Menger sponge)");
    benchRigid->add_option("--size", rg->o.size, "Viewport edge in pixels (default 1000)");
    benchRigid->add_option("--frames", rg->o.frames, "Timed frames per configuration (median)");
    benchRigid->add_option("--reference", rg->o.referenceStep, "Stock VTK's and FVR's reference step, mm (default 0.05)");
    benchRigid->add_option("--iso-reference", rg->o.isoReferenceStep,
                           "Our converged isosurface's reference step, mm (default 0.2: llvmpipe ends finer per-step rays early)");
    benchRigid->add_option("--svg", rg->o.svg, "Write a plot of PSNR vs sample distance");
    benchRigid->add_option("--csv", rg->o.csv, "Write the rows as CSV");
    benchRigid->add_option("--images", rg->o.images, "Write the 2 mm isosurfaces and the drill's shadow as PNGs here");
    benchRigid->callback([rg, &rc] {
        if (!viewer::haveOffscreenGL()) throw Error("bench rigid: " + viewer::noOffscreenGLReason());
        RigidStudyOptions o = rg->o;
        if (rg->quick) {
            const int size = o.size;
            o.size = 256, o.frames = 1, o.referenceStep = 0.1;
            if (size != 1000) o.size = size;
        }
        o.analytic = !rg->noAnalytic;
        rc = runRigidStudy(o, std::cout);
    });

    auto st = std::make_shared<StyleStudyOptions>();
    CLI::App* benchStyles = benchCmd->add_subcommand(
        "styles", "Lit-sphere styles through the VTK path: frame time against VTK's shading, agreement with the CPU, the designer's drag");
    benchStyles->add_option("--case", st->caseDir, "Case folder whose CT to draw")->required();
    benchStyles->add_option("--sizes", st->sizes, "Viewport edges (default 512 1000)");
    benchStyles->add_option("--step", st->stepMm, "FVR sample distance, mm (default 0.5)");
    benchStyles->add_option("--iso-step", st->isoStepMm, "Isosurface sample distance, mm (default 2)");
    benchStyles->add_option("--frames", st->frames, "Timed frames per configuration (median)");
    benchStyles->add_option("--csv", st->csv, "Write the rows as CSV");
    benchStyles->callback([st, &rc] {
        if (!viewer::haveOffscreenGL()) throw Error("bench styles: " + viewer::noOffscreenGLReason());
        rc = runStyleStudy(*st, std::cout);
    });

    struct BurrHole {
        std::string caseDir, svg, csv;
        std::vector<double> entry = {-40, -45, 62}, target = {-18, 0, 12}; // README's example plan (right frontal)
        std::size_t burr = 3;                                              // Round 6 mm
        double speed = 0.5;
    };
    auto bh = std::make_shared<BurrHole>();
    CLI::App* benchBurr = benchCmd->add_subcommand(
        "burr-hole", "A straight burr hole through both tables of the case's CT: time, force over depth, bone removed");
    benchBurr->add_option("--case", bh->caseDir, "Case folder")->required();
    benchBurr->add_option("--entry", bh->entry, "Entry x y z (LPS mm; default the README's example plan)")->expected(3);
    benchBurr->add_option("--target", bh->target, "Target x y z (LPS mm)")->expected(3);
    benchBurr->add_option("--burr", bh->burr, "Index in the burr catalogue (default 3: Round 6 mm)");
    benchBurr->add_option("--speed", bh->speed, "Hand speed along the line, mm/s (default 0.5)");
    benchBurr->add_option("--svg", bh->svg, "Write the force over depth as SVG");
    benchBurr->add_option("--csv", bh->csv, "Write t, hand depth, tip depth, force, hardness per 10 ticks");
    benchBurr->callback([bh, &rc] {
        const PatientCase c = PatientCase::open(bh->caseDir);
        drill::BoneField bone(c.ct());
        const drill::BurrSpec& spec = drill::standardBurr(bh->burr);
        drill::PlungeOptions o;
        o.entry = {bh->entry[0], bh->entry[1], bh->entry[2]};
        o.target = {bh->target[0], bh->target[1], bh->target[2]};
        o.speedMmS = bh->speed;
        // On until the head is through, not only its tip: the force falls as the last of the
        // inner table goes (the break-through a surgeon feels for).
        o.pastInnerMm = 0.5 * spec.diameterMm + 0.5;
        const drill::PlungeResult r = drill::plungeBurr(bone, spec.geometry(), o);
        const glm::ivec3 d = bone.dims();
        const glm::dvec3 sp = bone.geometry().spacing;
        std::printf("burr hole with %s at %.2f mm/s on %dx%dx%d voxels of %.3fx%.3fx%.3f mm: skull %.1f mm along the line\n",
                    spec.name.c_str(), bh->speed, d.x, d.y, d.z, sp.x, sp.y, sp.z, r.innerMm - r.outerMm);
        std::printf("burr-hole: %s\n", r.summary().c_str());
        if (!bh->csv.empty()) {
            std::string t = "t_s,hand_mm,tip_mm,force_n,hardness\n";
            char line[112];
            for (const drill::PlungeSample& p : r.samples) {
                std::snprintf(line, sizeof line, "%.3f,%.3f,%.3f,%.4f,%.3f\n", p.t, p.handMm, p.tipMm, p.forceN, p.hardness);
                t += line;
            }
            writeTextAtomically(bh->csv, t);
        }
        if (!bh->svg.empty())
            writeTextAtomically(bh->svg, drill::plungeSvg(r, "Burr hole, " + spec.name + " at " + std::to_string(bh->speed).substr(0, 4) +
                                                               " mm/s, default CT: force over depth"));
        rc = r.through ? 0 : 1;
    });

    struct Soak {
        app::SoakBenchOptions o;
        bool noRender = false;
    };
    auto soak = std::make_shared<Soak>();
    CLI::App* benchSoak = benchCmd->add_subcommand(
        "soak", "A long session in real time (craniotomy, flap, laps and presses on the brain): a row a minute of memory, haptics, FEM, frames");
    benchSoak->add_option("--case", soak->o.caseDir, "Case folder (with a brain model)")->required();
    benchSoak->add_option("--plan", soak->o.planPath, "Plan (default: the case's plan.json)");
    benchSoak->add_option("--minutes", soak->o.minutes, "Length (default 60)");
    benchSoak->add_option("--fem-radius", soak->o.femRadiusMm, "The brain's FEM region radius, mm (default 35)");
    benchSoak->add_option("--csv", soak->o.csv, "Write the per-minute rows as CSV");
    benchSoak->add_option("--svg", soak->o.svg, "Write the per-minute plot as SVG");
    benchSoak->add_flag("--no-render", soak->noRender, "Do not render meanwhile");
    benchSoak->callback([soak, &rc] {
        soak->o.render = !soak->noRender;
        rc = app::runSoakBench(soak->o);
    });

    struct RiskMap {
        std::string caseDir, exportDir;
        std::vector<double> entry = {-40, -45, 62}, target = {-18, 0, 12}; // README's example plan
        std::vector<double> within = {15, 40};
    };
    auto rm = std::make_shared<RiskMap>();
    CLI::App* benchRisk = benchCmd->add_subcommand(
        "risk-map", "The risk map on the case's skull: entries placed and scored per radius, on the CPU (or CUDA) path");
    benchRisk->add_option("--case", rm->caseDir, "Case folder (with structures at risk: trephine case risk)")->required();
    benchRisk->add_option("--entry", rm->entry, "Entry x y z (LPS mm; default the README's example plan)")->expected(3);
    benchRisk->add_option("--target", rm->target, "Target x y z (LPS mm)")->expected(3);
    benchRisk->add_option("--within", rm->within, "Radii about the entry, mm (default 15 40)");
    benchRisk->add_option("--export", rm->exportDir, "Write the largest radius's scene for bench_risk_map (GPU machine)");
    benchRisk->callback([rm, &rc] {
        using clock = std::chrono::steady_clock;
        const PatientCase c = PatientCase::open(rm->caseDir);
        const std::vector<risk::Structure> s = brain::loadRiskStructures(c);
        if (s.empty()) throw Error(rm->caseDir + ": no structures at risk (run 'trephine case risk --case " + rm->caseDir + "')");
        const Image ct = c.ct();
        const glm::dvec3 entry(rm->entry[0], rm->entry[1], rm->entry[2]), target(rm->target[0], rm->target[1], rm->target[2]);
        // On the bone's outer surface, as the 3D view shows it, every 1 mm.
        auto onBone = [&](const glm::dvec3& q) { return ct.samplePatient(q, hu::kAir) >= hu::kBone; };
        const risk::RiskMapper mapper(s);
        std::printf("# risk map on %s: %zu structures, scored on %s\n", c.name().c_str(), s.size(), mapper.backendName().c_str());
        std::printf("| within mm | entries | placing on the bone s | scoring s | clearance mm: least / median / best | clear by >= 3 mm |\n"
                    "|---:|---:|---:|---:|---:|---:|\n");
        std::vector<glm::dvec3> last;
        double lastScore = 0;
        for (double r : rm->within) {
            const auto t0 = clock::now();
            std::vector<glm::dvec3> e = risk::candidateEntries(entry, target, r, 1.0, onBone);
            const auto t1 = clock::now();
            const std::vector<float> v = mapper.map(e, target, risk::kToolRadiusMm);
            const auto t2 = clock::now();
            lastScore = std::chrono::duration<double>(t2 - t1).count();
            std::vector<float> sorted = v;
            std::sort(sorted.begin(), sorted.end());
            const std::size_t clear = std::size_t(sorted.end() - std::lower_bound(sorted.begin(), sorted.end(), float(risk::kMarginMm)));
            if (sorted.empty()) sorted.push_back(0.0f);
            std::printf("| %.0f | %zu | %.3f | %.3f | %.2f / %.2f / %.2f | %.0f %% |\n", r, e.size(), std::chrono::duration<double>(t1 - t0).count(),
                        lastScore, double(sorted.front()), double(sorted[sorted.size() / 2]), double(sorted.back()),
                        100.0 * double(clear) / double(std::max<std::size_t>(1, e.size())));
            last = std::move(e);
        }
        std::printf("risk-map: %zu entries scored in %.3f s on %s\n", last.size(), lastScore, mapper.backendName().c_str());
        if (!rm->exportDir.empty()) {
            RiskBenchScene sc = cropToPaths(s, last, target);
            char label[200];
            std::snprintf(label, sizeof label, "%s, %zu entries on the bone within %.0f mm of (%.0f, %.0f, %.0f)", c.name().c_str(), last.size(),
                          rm->within.back(), entry.x, entry.y, entry.z);
            sc.label = label;
            // The cut maps give the same map (the same samples, shifted by whole voxels).
            const std::vector<float> full = mapper.map(last, target, risk::kToolRadiusMm);
            const std::vector<float> cut = risk::RiskMapper(sc.structures).map(last, target, risk::kToolRadiusMm);
            double diff = 0;
            for (std::size_t i = 0; i < full.size(); ++i) diff = std::max(diff, std::abs(double(full[i]) - double(cut[i])));
            std::printf("cropped maps score the same paths to %.2g mm\n", diff);
            if (diff > 1e-3) throw Error("bench risk-map: the cropped maps disagree with the case's by " + std::to_string(diff) + " mm");
            saveRiskBenchScene(sc, rm->exportDir);
            std::printf("exported %s (structures cropped to the paths' box)\n", rm->exportDir.c_str());
        }
        rc = 0;
    });
}

const app::VerbRegistration kBenchVerbs("bench", addBenchVerbs);

} // namespace
} // namespace trephine::bench
