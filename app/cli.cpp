// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/cli.h"
#include "app/simulation.h"

#include <cmath>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include "bench/fem_bench.h"
#include "bench/rigid_bench.h"
#include "bench/tetray_bench.h"
#include "planning/brain/brain_model.h"
#include "planning/plan/plan.h"
#include "stylefx/io/library_io.h"
#include "stylefx/render/styled_render.h"
#include "viewer/tetray/straight_kernels.h"
#include "planning/brain/surface.h"
#include "planning/case/patient_case.h"
#include "simulation/mesh/mesh_io.h"
#include "viewer/core/offscreen.h"

namespace trephine::app {
namespace fs = std::filesystem;

namespace {

/// Progress on stderr: a rewritten line on a terminal, whole-percent lines otherwise.
ProgressFn stderrProgress() {
    const bool tty = ::isatty(2);
    auto last = std::make_shared<int>(-1);
    auto lastStage = std::make_shared<std::string>();
    return [tty, last, lastStage](double f, const std::string& text) {
        const int pct = int(std::floor(f * 100.0));
        // The stage is the text before any ':' (iteration counters follow it).
        const std::string stage = text.substr(0, text.find(':'));
        if (pct == *last && stage == *lastStage) return;
        if (!tty && stage == *lastStage && pct / 10 == *last / 10 && pct != 100) return;
        *last = pct;
        *lastStage = stage;
        std::fprintf(stderr, tty ? "\r[%3d%%] %-70.70s" : "[%3d%%] %s\n", pct, text.c_str());
        if (tty && pct >= 100) std::fprintf(stderr, "\n");
        std::fflush(stderr);
    };
}

void printInfo(const std::string& path) {
    LoadedImage li = readImage(path);
    const Image& im = li.image;
    const ImageGeometry& g = im.geometry();
    auto [lo, hi] = im.valueRange();
    auto [blo, bhi] = g.patientBounds();
    std::printf("file:        %s\n", path.c_str());
    std::printf("format:      %s\n", li.meta.format.c_str());
    if (!li.meta.description.empty()) std::printf("description: %s\n", li.meta.description.c_str());
    std::printf("modality:    %s\n", toString(im.modality()));
    std::printf("dimensions:  %d x %d x %d voxels\n", g.dims.x, g.dims.y, g.dims.z);
    std::printf("spacing:     %.6g x %.6g x %.6g mm\n", g.spacing.x, g.spacing.y, g.spacing.z);
    std::printf("origin:      (%.3f, %.3f, %.3f) mm, LPS\n", g.origin.x, g.origin.y, g.origin.z);
    const char* axes[3] = {"i", "j", "k"};
    for (int c = 0; c < 3; ++c) {
        const glm::dvec3 d = g.direction[c];
        std::printf("direction %s: (%+.4f, %+.4f, %+.4f) toward %c\n", axes[c], d.x, d.y, d.z, orientationLetter(d));
    }
    std::printf("extent:      x %.1f..%.1f, y %.1f..%.1f, z %.1f..%.1f mm (voxel centres, LPS)\n", blo.x, bhi.x,
                blo.y, bhi.y, blo.z, bhi.z);
    std::printf("pixel type:  %s\n", toString(im.pixelType()));
    std::printf("value range: %g .. %g (voxels)\n", lo, hi);
    if (li.meta.statedRange)
        std::printf("stated range: %g .. %g (as the file's header states it)\n", li.meta.statedRange->first,
                    li.meta.statedRange->second);
    if (li.meta.windowLevel && li.meta.windowWidth)
        std::printf("window:      level %g, width %g\n", *li.meta.windowLevel, *li.meta.windowWidth);
    if (!li.meta.seriesUid.empty()) std::printf("series UID:  %s\n", li.meta.seriesUid.c_str());
}

glm::dvec3 parsePoint(const std::string& s, const std::string& what) {
    glm::dvec3 p;
    char tail = 0;
    if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &p.x, &p.y, &p.z, &tail) != 3)
        throw Error(what + " '" + s + "': expected x,y,z in mm (LPS), e.g. 35,-60,70");
    return p;
}

} // namespace

plan::Bounds caseBounds(const PatientCase& c) {
    const auto [lo, hi] = c.ct().geometry().patientBounds();
    plan::Bounds b;
    b.lo = lo - glm::dvec3(1.0);
    b.hi = hi + glm::dvec3(1.0);
    return b;
}

std::vector<viewer::TrajectoryOverlay> overlaysOf(const plan::Plan& p) {
    std::vector<viewer::TrajectoryOverlay> out;
    for (std::size_t i = 0; i < p.trajectories.size(); ++i) {
        const plan::Trajectory& t = p.trajectories[i];
        out.push_back({t.entry, t.target, t.craniotomyRadiusMm, int(i) == p.selected});
    }
    return out;
}

namespace {

std::pair<int, int> parseSize(const std::string& s) {
    int w = 0, h = 0;
    char x = 0, extra = 0;
    if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
        throw Error("--size '" + s + "': expected WIDTHxHEIGHT, e.g. 800x600");
    return {w, h};
}

} // namespace

int runCli(int argc, char** argv, GuiRequest& gui) {
    CLI::App app{"Trephine: neurosurgery planning and simulation.\n"
                 "Without a verb, opens the GUI."};
    app.set_version_flag("--version", std::string(TREPHINE_VERSION));
    app.require_subcommand(0, 1);
    app.add_option("--case", gui.caseFolder, "GUI: open this case folder");
    app.add_option("--screenshot", gui.screenshot, "GUI: save a screenshot of the window once shown, then quit");

    CLI::App* caseCmd = app.add_subcommand("case", "Patient cases");
    caseCmd->require_subcommand(1);
    CLI::App* build = caseCmd->add_subcommand("build", "Build a case folder (case.json + NRRD volumes) from scans");
    bool useDefault = false, force = false;
    CaseBuildOptions opts;
    std::string out;
    auto* optDefault = build->add_flag("--default", useDefault,
                                       "The default case from the packaged scans (Cranium.inv3 CT, Colin27 MRI, ch2bet mask)");
    auto* optCt = build->add_option("--ct", opts.ct, "CT: .inv3, NIfTI, NRRD, MetaImage or a DICOM folder");
    build->add_option("--mri", opts.mri, "MRI (any supported format)");
    build->add_option("--brain-mask", opts.brainMask, "Brain mask on the MRI grid (voxels > 0 are brain)");
    build->add_option("--name", opts.name, "Case name");
    build->add_flag("--force", force, "Rebuild even if an up-to-date case exists");
    build->add_option("--out", out, "Case folder to write")->required();
    optDefault->excludes(optCt);
    bool noBrain = false;
    int buildTets = 50000;
    build->add_flag("--no-brain", noBrain, "Skip the brain model (registration and mesh)");
    build->add_option("--tets", buildTets, "Brain mesh size (tets)");

    CLI::App* reg = caseCmd->add_subcommand("register", "Register the MRI into the CT and mesh the brain (prints the fit)");
    std::string regCase;
    brain::BrainModelOptions bmo;
    reg->add_option("--case", regCase, "Case folder")->required();
    reg->add_option("--tets", bmo.targetTets, "Brain mesh size (tets)");
    reg->add_flag("--same-patient", bmo.registration.samePatient, "CT and MRI of the same patient: rigid + mutual information");

    CLI::App* meshCmd = app.add_subcommand("mesh", "Tetrahedral meshes: mesh a mask, or describe a mesh");
    std::string meshMaskFile, meshOut;
    int meshTets = 50000;
    meshCmd->add_option("--mask", meshMaskFile, "Mask volume (voxels > 0 are inside)");
    meshCmd->add_option("--tets", meshTets, "Element count to aim for");
    meshCmd->add_option("--out", meshOut, "Mesh to write (.vtu, or a TetGen base name ending in .node)");
    CLI::App* meshInfo = meshCmd->add_subcommand("info", "Quality report of a mesh file");
    std::string meshInfoFile;
    meshInfo->add_option("FILE", meshInfoFile, "Mesh (.vtu or TetGen .node)")->required();

    CLI::App* info = app.add_subcommand("info", "Print a scan's geometry, value range and modality");
    std::string infoFile;
    info->add_option("FILE", infoFile, "Scan file or DICOM folder")->required();

    CLI::App* render = app.add_subcommand("render", "Render a view of a case headless to PNG");
    std::string renderCase, view = "3d", size = "512x512", renderOut, preset = "CT-Bone";
    std::vector<double> window;
    render->add_option("--case", renderCase, "Case folder")->required();
    render->add_option("--view", view, "3d | axial | sagittal | coronal | trajectory (perpendicular to the plan's trajectory)")
        ->check(CLI::IsMember({"3d", "axial", "sagittal", "coronal", "trajectory"}));
    std::string renderPlan;
    double alongMm = -1.0;
    render->add_option("--plan", renderPlan, "Draw this plan's trajectories and craniotomies (slices centred on the target)");
    render->add_option("--along", alongMm, "Trajectory view: distance from the entry in mm (default: half way)");
    render->add_option("--size", size, "WIDTHxHEIGHT in pixels (default 512x512)");
    render->add_option("--preset", preset, "3D transfer-function preset (CT-Bone, CT-Skin)");
    render->add_option("--window", window, "Slice window LEVEL WIDTH in HU")->expected(2);
    render->add_option("--out", renderOut, "PNG to write")->required();
    bool renderBrain = false;
    render->add_flag("--brain", renderBrain, "Show the brain model: its outline on slices, its mesh in 3D (skull cut away)");
    bool brainVolume = false, smoothGradients = false, smoothRay = false, noSkull = false;
    std::string brainMode = "fvr";
    double pushMm = 0.0;
    render->add_flag("--brain-volume", brainVolume,
                     "3D: draw the brain volumetrically (tetrahedral ray caster over the MRI) instead of its mesh; implies --brain");
    render->add_option("--mode", brainMode, "Brain rendering: fvr | iso")->check(CLI::IsMember({"fvr", "iso"}));
    render->add_flag("--smooth-gradients", smoothGradients, "Brain: per-vertex illumination correction (reference 4.4.3)");
    render->add_flag("--smooth-ray", smoothRay, "Brain: G1 Hermite rays (reference 4.4.2)");
    render->add_option("--push", pushMm, "Brain: a synthetic push (mm) down into the top of its right hemisphere");
    render->add_flag("--no-skull", noSkull, "Brain: hide the skull");
    std::string skullMode = "fvr", shadows = "soft";
    std::optional<double> sampleDistance, jitter;
    std::optional<std::size_t> drill;
    bool noRefine = false;
    render->add_option("--skull-mode", skullMode, "3D CT: fvr (transfer function) | iso (the preset's refined isosurfaces)")
        ->check(CLI::IsMember({"fvr", "iso"}));
    render->add_option("--sample-distance", sampleDistance, "3D CT: ray step in mm (default 0.5)");
    render->add_flag("--no-refine", noRefine, "3D CT isosurfaces: no intersection refinement (VTK's stock isosurface)");
    render->add_option("--jitter", jitter, "3D CT: ray-start jitter in steps, 0..1 (default 1 for fvr, 0 for iso)");
    render->add_option("--drill", drill, "3D: show burr N (0 = the smallest) 4 mm outside the plan's entry, casting its shadow");
    render->add_option("--shadows", shadows, "3D: the drill's shadow: off | hard | soft")->check(CLI::IsMember({"off", "hard", "soft"}));
    std::string renderStyles;
    render->add_option("--styles", renderStyles, "3D: render the CT with this style library ('default': the built-in one)");

    CLI::App* planCmd = app.add_subcommand("plan", "Surgical plans: show, create, export to and import from 3D Slicer markups");
    planCmd->require_subcommand(1);
    std::string planFile, markupsFile, planOut, planCase, planName = "Trajectory 1", entryText, targetText;
    double planRadius = 15.0;
    CLI::App* planShow = planCmd->add_subcommand("show", "Print the trajectories, lengths and angles of a plan");
    planShow->add_option("--plan", planFile, "Plan file (.json)")->required();
    CLI::App* planNew = planCmd->add_subcommand("new", "Write a plan with one trajectory");
    planNew->add_option("--case", planCase, "Case folder (points are checked against its CT)")->required();
    planNew->add_option("--entry", entryText, "Entry point x,y,z (LPS mm)")->required();
    planNew->add_option("--target", targetText, "Target point x,y,z (LPS mm)")->required();
    planNew->add_option("--name", planName, "Trajectory name");
    planNew->add_option("--radius", planRadius, "Craniotomy radius (mm, default 15)");
    planNew->add_option("--out", planOut, "Plan file to write")->required();
    CLI::App* planExport = planCmd->add_subcommand("export", "Export a plan as 3D Slicer markups (.mrk.json, LPS)");
    planExport->add_option("--plan", planFile, "Plan file (.json)")->required();
    planExport->add_option("--markups", markupsFile, "Markups file to write (.mrk.json)")->required();
    CLI::App* planImport = planCmd->add_subcommand("import", "Import 3D Slicer markups (Line markups, LPS) as a plan");
    planImport->add_option("--markups", markupsFile, "Markups file (.mrk.json)")->required();
    planImport->add_option("--out", planOut, "Plan file to write")->required();
    planImport->add_option("--case", planCase, "Case folder: check the points against its CT");

    CLI::App* styleCmd = app.add_subcommand("style", "Lit-sphere style libraries: render a style's sphere map, export all as PNG");
    styleCmd->require_subcommand(1);
    std::string styleLib = "default", styleName, styleOut, styleLight, styleDir;
    int styleSize = 256;
    CLI::App* styleRender = styleCmd->add_subcommand("render", "Render one style's sphere map to PNG");
    styleRender->add_option("--library", styleLib, "Style library (.json), or 'default' for the built-in one");
    styleRender->add_option("--style", styleName, "Style name")->required();
    styleRender->add_option("--light", styleLight, "Light direction x,y,z in eye space (default: the library's)");
    styleRender->add_option("--size", styleSize, "Sphere map size in pixels (default 256)");
    styleRender->add_option("--out", styleOut, "PNG to write")->required();
    CLI::App* styleExport = styleCmd->add_subcommand("export", "Export every style's sphere map as a MatCap PNG");
    styleExport->add_option("--library", styleLib, "Style library (.json), or 'default'");
    styleExport->add_option("--dir", styleDir, "Folder to write into")->required();
    styleExport->add_option("--size", styleSize, "Sphere map size in pixels (default 256)");

    CLI::App* benchCmd = app.add_subcommand("bench", "Benchmarks (print a table and a summary line)");
    benchCmd->require_subcommand(1);
    CLI::App* benchFem = benchCmd->add_subcommand("fem", "TLED FEM: us/step, bandwidth, bytes per element, CPU vs CUDA");
    bench::FemBenchOptions femOpt;
    bool femQuick = false;
    benchFem->add_flag("--quick", femQuick, "Only 12k and 53k tets");
    benchFem->add_flag("--validate", femOpt.validate, "Also the fine-mesh cantilever (GPU)");
    benchFem->add_option("--svg", femOpt.svg, "Write a plot of us/step vs tets");
    benchFem->add_option("--cpu-max", femOpt.cpuMaxTets, "Largest mesh measured on the CPU");
    CLI::App* benchTetray = benchCmd->add_subcommand("tetray", "Tetrahedral ray caster study: FPS and error per mesh size and option");
    bench::TetrayStudyOptions trOpt;
    bool trQuick = false;
    benchTetray->add_flag("--quick", trQuick, "Small: 192x192, 64^3 phantom, 1.7k and 11k tets");
    benchTetray->add_flag("--cpu", trOpt.cpu, "Force the CPU backend");
    benchTetray->add_option("--size", trOpt.size, "Viewport edge in pixels (default 1000)");
    benchTetray->add_option("--frames", trOpt.frames, "Timed frames per configuration");
    benchTetray->add_option("--svg", trOpt.svg, "Write a plot of FPS and error vs mesh size");

    CLI::App* simCmd = app.add_subcommand("sim", "The craniotomy simulation without the GUI");
    simCmd->require_subcommand(1);
    ReplayOptions rep;
    CLI::App* simReplay = simCmd->add_subcommand("replay", "Run a recorded drilling trajectory headless and write the session report");
    simReplay->add_option("--case", rep.caseDir, "Case folder")->required();
    simReplay->add_option("--trajectory", rep.trajectory, "Trajectory CSV (t,x,y,z,qw,qx,qy,qz,buttons)")->required();
    simReplay->add_option("--report", rep.report, "Write the session report (JSON) here");
    simReplay->add_option("--plan", rep.planPath, "Plan (default: the case's plan.json when there is one)");
    simReplay->add_option("--burr", rep.burr, "Burr index (0 = Round 2 mm; default 3 = Round 6 mm)");
    simReplay->add_option("--frames", rep.frames, "Write PNG frames of the drilled skull into this folder");
    simReplay->add_option("--frame-every", rep.frameEvery, "Seconds of session time between frames (default 1)");
    simReplay->add_option("--frame-size", rep.frameSize, "Frame width in pixels (default 640)");
    simReplay->add_option("--frame-start", rep.frameStart, "No frames before this session time (s)");
    simReplay->add_option("--save-ct", rep.saveCt, "Write the drilled CT (the session's bone at the end) to this file (.nrrd, .mha, .nii.gz)");
    bool repNoBrain = false, repCpu = false;
    simReplay->add_flag("--no-brain", repNoBrain, "Keep the brain still after the flap is lifted (no FEM)");
    simReplay->add_option("--fem-radius", rep.femRadiusMm, "The brain's dynamic region: elements within this of the opening (mm, default 35; 0: all)");
    simReplay->add_flag("--cpu", repCpu, "The brain's FEM on the CPU even where there is a GPU");
    DemoTrajectoryOptions demo;
    CLI::App* simDemo = simCmd->add_subcommand("demo-trajectory", "Write a scripted craniotomy around the plan's entry as a trajectory CSV");
    simDemo->add_option("--case", demo.caseDir, "Case folder")->required();
    simDemo->add_option("--plan", demo.planPath, "Plan (default: the case's plan.json)");
    simDemo->add_option("--out", demo.out, "CSV to write")->required();
    simDemo->add_option("--seconds", demo.seconds, "Duration (default 20); with --flap, seconds per turn");
    simDemo->add_flag("--flap", demo.flap, "The whole craniotomy: cut the outline through the skull, then lift the bone flap");
    simDemo->add_option("--burr", demo.burr, "With --flap: the burr to lay the cut out for (default 3 = Round 6 mm)");
    simDemo->add_flag("--touch", demo.touch, "With --flap: then press the brain 6 mm through the opening and let go");
    IntegratedBenchOptions ib;
    CLI::App* benchIntegrated = benchCmd->add_subcommand(
        "integrated", "Integrated simulator: skull + brain frame, brain FEM alone (region vs whole), ray caster alone, haptics with the FEM thread");
    benchIntegrated->add_option("--case", ib.caseDir, "Case folder (with a brain model)")->required();
    benchIntegrated->add_option("--plan", ib.planPath, "Plan (default: the case's plan.json)");
    benchIntegrated->add_option("--width", ib.width, "Viewport width (default 1920)");
    benchIntegrated->add_option("--height", ib.height, "Viewport height (default 1080)");
    benchIntegrated->add_option("--seconds", ib.seconds, "Each timed part (default 4)");
    benchIntegrated->add_option("--fem-radius", ib.femRadiusMm, "The brain's dynamic region in the session rows (mm, default 35)");
    benchIntegrated->add_option("--export", ib.exportDir, "Also write the scene for bench_integrated_core (a machine without VTK)");
    benchIntegrated->add_flag("--quick", ib.quick, "640x360, 1.5 s parts (smoke run)");
    HapticsBenchOptions hb;
    bool hbNoRender = false;
    CLI::App* benchHaptics = benchCmd->add_subcommand("haptics", "Haptic loop: rate, period jitter and tick cost while drilling the case's CT");
    benchHaptics->add_option("--case", hb.caseDir, "Case folder")->required();
    benchHaptics->add_option("--plan", hb.planPath, "Plan (default: the case's plan.json)");
    benchHaptics->add_option("--seconds", hb.seconds, "Session length (default 10)");
    benchHaptics->add_flag("--no-render", hbNoRender, "Do not render meanwhile");
    benchHaptics->add_flag("--pin", hb.pin, "Pin the haptic thread to the last core and keep the renderer off it (for comparison)");
    CLI::App* benchRigid = benchCmd->add_subcommand(
        "rigid", "Rigid rendering study: stock vs refined isosurfaces, FVR with and without jitter, shadows, sub-box upload");
    bench::RigidStudyOptions rgOpt;
    bool rgQuick = false, rgNoAnalytic = false;
    benchRigid->add_option("--case", rgOpt.caseDir, "Case folder whose CT to use (the default case)");
    benchRigid->add_flag("--quick", rgQuick, "Small: 256x256, one frame, reference at 0.1 mm");
    benchRigid->add_flag("--no-analytic", rgNoAnalytic, "Only the CT (no sphere, no Menger sponge)");
    benchRigid->add_option("--size", rgOpt.size, "Viewport edge in pixels (default 1000)");
    benchRigid->add_option("--frames", rgOpt.frames, "Timed frames per configuration (median)");
    benchRigid->add_option("--svg", rgOpt.svg, "Write a plot of PSNR vs sample distance");
    benchRigid->add_option("--csv", rgOpt.csv, "Write the rows as CSV");
    benchRigid->add_option("--images", rgOpt.images, "Write the 2 mm isosurfaces and the drill's shadow as PNGs here");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }

    try {
        if (*build) {
            if (!useDefault && opts.ct.empty()) throw Error("case build: give --default or --ct FILE");
            if (useDefault) {
                const std::string name = opts.name;
                CaseBuildOptions d = defaultCaseOptions();
                if (!opts.mri.empty() || !opts.brainMask.empty())
                    throw Error("case build: --default takes no --mri/--brain-mask");
                opts = d;
                if (name != "case") opts.name = name;
            }
            opts.force = force;
            CaseBuildResult r = buildCase(opts, out, stderrProgress());
            std::printf("%s case %s\n", r.reused ? "reused up-to-date" : "built", r.folder.c_str());
            const bool haveBrain = PatientCase::open(r.folder).hasBrainModel();
            if (!noBrain && !opts.mri.empty() && !opts.brainMask.empty() && (!r.reused || !haveBrain)) {
                brain::BrainModelOptions b;
                b.targetTets = buildTets;
                const brain::BrainModelReport rep = brain::buildBrainModel(r.folder, b, stderrProgress());
                std::printf("%s", rep.text().c_str());
            }
            return 0;
        }
        if (*info) {
            printInfo(infoFile);
            return 0;
        }
        if (*reg) {
            const brain::BrainModelReport rep = brain::buildBrainModel(regCase, bmo, stderrProgress());
            std::printf("%s", rep.text().c_str());
            return 0;
        }
        if (*meshInfo) {
            const bool tetgen = meshInfoFile.size() > 5 && meshInfoFile.substr(meshInfoFile.size() - 5) == ".node";
            const TetMesh m = tetgen ? readTetgenMesh(meshInfoFile.substr(0, meshInfoFile.size() - 5)) : brain::readVtu(meshInfoFile);
            std::printf("file:              %s\n%s", meshInfoFile.c_str(), meshQuality(m).text().c_str());
            return 0;
        }
        if (*meshCmd) {
            if (meshMaskFile.empty() || meshOut.empty()) throw Error("mesh: give --mask FILE --out FILE (or 'mesh info FILE')");
            LoadedImage li = readImage(meshMaskFile);
            Image mask(li.image.geometry(), PixelType::UInt8, Modality::Mask);
            std::visit([&](const auto& v) {
                auto px = mask.pixels<std::uint8_t>();
                for (std::size_t i = 0; i < v.size(); ++i) px[i] = v[i] > 0;
            }, li.image.buffer());
            const ImageGeometry g = mask.geometry();
            int components = 0;
            const TetMesh m = brain::meshMask(mask, meshTets, [&](const glm::dvec3& p) { return g.patientToIndex(p); }, &components,
                                              stderrProgress());
            if (components > 1) std::printf("the mask has %d components: meshed the largest\n", components);
            if (meshOut.size() > 5 && meshOut.substr(meshOut.size() - 5) == ".node") writeTetgenMesh(m, meshOut.substr(0, meshOut.size() - 5));
            else brain::writeVtu(m, meshOut);
            std::printf("wrote %s\n%s", meshOut.c_str(), meshQuality(m).text().c_str());
            return 0;
        }
        if (*benchFem) {
            if (femQuick) femOpt.sizes = {12000, 53000};
            return bench::runFemBench(femOpt, std::cout);
        }
        auto library = [](const std::string& f) { return f == "default" ? stylefx::defaultLibrary() : stylefx::loadLibrary(f); };
        if (*styleRender) {
            stylefx::StyleLibrary lib = library(styleLib);
            const int i = lib.indexOf(styleName);
            if (i < 0) throw Error(styleLib + ": no style named '" + styleName + "'");
            glm::vec3 light = lib.light;
            if (!styleLight.empty()) {
                const glm::dvec3 l = parsePoint(styleLight, "--light");
                if (!(glm::length(l) > 0.0)) throw Error("--light: the direction must not be zero");
                light = glm::normalize(glm::vec3(l));
            }
            stylefx::writeSphereMapPng(stylefx::synthesize(lib.styles[std::size_t(i)], light, styleSize), styleOut);
            std::printf("%s\n", styleOut.c_str());
            return 0;
        }
        if (*styleExport) {
            const stylefx::StyleLibrary lib = library(styleLib);
            fs::create_directories(styleDir);
            for (const stylefx::Style& st : lib.styles) {
                std::string base = st.name;
                for (char& ch : base)
                    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') ch = '_';
                const std::string f = (fs::path(styleDir) / (base + ".png")).string();
                stylefx::writeSphereMapPng(stylefx::synthesize(st, lib.light, styleSize), f);
                std::printf("%s\n", f.c_str());
            }
            return 0;
        }
        if (*planShow) {
            std::printf("%s", plan::describe(plan::loadPlan(planFile)).c_str());
            return 0;
        }
        if (*planNew) {
            PatientCase c = PatientCase::open(planCase);
            plan::Plan p;
            p.caseName = c.name();
            plan::Trajectory t;
            t.name = planName;
            t.entry = parsePoint(entryText, "--entry");
            t.target = parsePoint(targetText, "--target");
            t.craniotomyRadiusMm = planRadius;
            p.trajectories.push_back(t);
            p.selected = 0;
            plan::validate(p, caseBounds(c), planOut);
            plan::savePlan(p, planOut);
            std::printf("%s", plan::describe(p).c_str());
            return 0;
        }
        if (*planExport) {
            plan::exportMarkups(plan::loadPlan(planFile), markupsFile);
            std::printf("wrote %s\n", markupsFile.c_str());
            return 0;
        }
        if (*planImport) {
            plan::Plan p = plan::importMarkups(markupsFile);
            if (!planCase.empty()) {
                PatientCase c = PatientCase::open(planCase);
                p.caseName = c.name();
                plan::validate(p, caseBounds(c), markupsFile);
            }
            plan::savePlan(p, planOut);
            std::printf("%s", plan::describe(p).c_str());
            return 0;
        }
        if (*simReplay) {
            rep.brain = !repNoBrain;
            rep.gpu = !repCpu;
            if (!(rep.femRadiusMm >= 0) || !std::isfinite(rep.femRadiusMm))
                throw Error("--fem-radius " + std::to_string(rep.femRadiusMm) + ": must be 0 (all) or a positive radius in mm");
            return runSimReplay(rep);
        }
        if (*simDemo && demo.touch && !demo.flap) throw Error("--touch needs --flap (the brain is reached through the opening)");
        if (*simDemo) return runSimDemoTrajectory(demo);
        if (*benchHaptics) {
            hb.render = !hbNoRender;
            return runHapticsBench(hb);
        }
        if (*benchIntegrated) {
            return runIntegratedBench(ib);
        }
        if (*benchRigid) {
            if (!viewer::haveDisplay()) throw Error("bench rigid needs an X display for OpenGL (run under xvfb-run -a)");
            if (rgQuick) {
                const int size = rgOpt.size;
                rgOpt.size = 256, rgOpt.frames = 1, rgOpt.referenceStep = 0.1;
                if (size != 1000) rgOpt.size = size;
            }
            rgOpt.analytic = !rgNoAnalytic;
            return bench::runRigidStudy(rgOpt, std::cout);
        }
        if (*benchTetray) {
            if (trQuick) {
                const int size = trOpt.size;
                trOpt.size = 192, trOpt.volume = 64, trOpt.tets = {1700, 11000}, trOpt.sweepTets = 11000, trOpt.frames = 2,
                trOpt.referenceStep = 0.1f;
                if (size != 1000) trOpt.size = size;
            }
            return bench::runTetrayStudy(trOpt, std::cout);
        }
        if (*render) {
            PatientCase c = PatientCase::open(renderCase);
            viewer::RenderOptions ro;
            std::tie(ro.width, ro.height) = parseSize(size);
            ro.preset = preset;
            ro.volumeMode = skullMode == "iso" ? viewer::VolumeMode::Isosurface : viewer::VolumeMode::Composite;
            ro.sampleDistance = sampleDistance;
            ro.refine = !noRefine;
            ro.jitter = jitter;
            ro.drill = drill;
            ro.shadows = shadows == "off" ? viewer::RigidVolumeMapper::ShadowsOff
                         : shadows == "hard" ? viewer::RigidVolumeMapper::ShadowsHard
                                             : viewer::RigidVolumeMapper::ShadowsSoft;
            if (window.size() == 2) {
                ro.level = window[0];
                ro.width_ = window[1];
            }
            std::optional<Image> brainMask;
            std::optional<TetMesh> brainMesh;
            std::optional<Image> mri;
            std::vector<glm::vec3> pushed;
            std::string report;
            if (brainVolume) renderBrain = true;
            if (renderBrain) {
                brainMask = readImage(c.brainMaskCtPath()).image; // throws naming what to run without a brain model
                brainMesh = brain::readVtu(c.brainMeshPath());
                ro.outline = &*brainMask;
                ro.mesh = &*brainMesh;
                if (brainVolume) {
                    if (!c.hasMri()) throw Error(renderCase + ": the case has no MRI for the brain volume");
                    mri = c.mri();
                    ro.brainMri = &*mri;
                    tetray::Params p;
                    p.mode = brainMode == "iso" ? tetray::Mode::Isosurface : tetray::Mode::Fvr;
                    p.smoothGradient = smoothGradients;
                    p.smoothRay = smoothRay;
                    p.step = 0.5f;
                    p.isovalue = 95.0f;
                    p.isoColour = glm::vec3(0.93f, 0.72f, 0.68f);
                    p.jitter = 1.0f;
                    ro.brainParams = p;
                    ro.skull = !noSkull;
                    ro.report = &report;
                    if (pushMm != 0.0) {
                        // Gaussian push (σ 20 mm) down at the vertex, right of the midline: a
                        // tool pressing through a craniotomy, seen on the silhouette.
                        std::size_t top = 0;
                        for (std::size_t i = 0; i < brainMesh->positions.size(); ++i) {
                            const glm::vec3& q = brainMesh->positions[i];
                            if (q.x < -15.0f && q.z > brainMesh->positions[top].z) top = i;
                        }
                        tetray::GaussianPush g;
                        g.centre = brainMesh->positions[top];
                        g.offset = glm::vec3(0.0f, 0.0f, -float(pushMm));
                        g.sigma = 20.0f;
                        pushed.resize(brainMesh->positions.size());
                        for (std::size_t i = 0; i < pushed.size(); ++i) pushed[i] = g.apply(brainMesh->positions[i]);
                        ro.brainPositions = &pushed;
                    }
                }
            }
            if (!renderPlan.empty()) {
                const plan::Plan p = plan::loadPlan(renderPlan, caseBounds(c));
                ro.trajectories = overlaysOf(p);
            }
            ro.alongMm = alongMm;
            if (!renderStyles.empty()) {
                if (view != "3d") throw Error("--styles: only the 3d view is rendered with styles");
                stylefx::StyledRenderOptions so;
                std::tie(so.width, so.height) = parseSize(size);
                const viewer::RgbImage img = stylefx::renderStyledCt(c.ct(), library(renderStyles), so);
                viewer::writePng(img, renderOut);
                std::printf("%s\n", renderOut.c_str());
                return 0;
            }
            const viewer::RgbImage img = viewer::renderView(c.ct(), viewer::viewKindFromString(view), ro);
            viewer::writePng(img, renderOut);
            if (!report.empty()) std::printf("%s\n", report.c_str());
            std::printf("%s\n", renderOut.c_str());
            return 0;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "trephine: error: %s\n", e.what());
        return 1;
    }
    return -1; // no verb: the GUI
}

} // namespace trephine::app
