// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/cli.h"
#include "app/glx_probe.h"
#include "app/quality_calibration.h"
#include "app/simulation.h"
#include "app/training_report.h"

#include <chrono>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include "planning/brain/brain_model.h"
#include "planning/brain/risk_structures.h"
#include "planning/risk/risk.h"
#include "simulation/common/atomic_file.h"
#include "simulation/image/ray_march.h"
#include "planning/plan/plan.h"
#include "stylefx/io/library_io.h"
#include "stylefx/render/styled_render.h"
#include "viewer/tetray/straight_kernels.h"
#include "planning/brain/surface.h"
#include "planning/case/patient_case.h"
#include "simulation/mesh/mesh_io.h"
#include "simulation/fem/tled.h"
#include "viewer/core/gl_context.h"
#include "viewer/core/offscreen.h"

namespace trephine::app {
namespace fs = std::filesystem;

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

namespace {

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

std::vector<viewer::TrajectoryOverlay> overlaysOf(const plan::Plan& p) {
    std::vector<viewer::TrajectoryOverlay> out;
    for (std::size_t i = 0; i < p.trajectories.size(); ++i) {
        const plan::Trajectory& t = p.trajectories[i];
        out.push_back({t.entry, t.target, t.craniotomyRadiusMm, int(i) == p.selected});
    }
    return out;
}

std::pair<int, int> parseSize(const std::string& s) {
    int w = 0, h = 0;
    char x = 0, extra = 0;
    if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 1 || h < 1)
        throw Error("--size '" + s + "': expected WIDTHxHEIGHT, e.g. 800x600");
    return {w, h};
}

namespace {

// ---- One handler per verb family: each adds its subcommands, whose callbacks run the verb and
// set the exit code. Families above app/ (the benchmarks) register themselves (VerbRegistration).

std::vector<std::pair<std::string, VerbFamily>>& registry() {
    static std::vector<std::pair<std::string, VerbFamily>> r;
    return r;
}

void addCaseVerbs(CLI::App& app, int& rc) {
    CLI::App* caseCmd = app.add_subcommand("case", "Patient cases");
    caseCmd->require_subcommand(1);
    struct Build {
        bool useDefault = false, force = false, noBrain = false, noReference = false;
        CaseBuildOptions opts;
        std::string out;
        int tets = 50000;
    };
    auto b = std::make_shared<Build>();
    CLI::App* build = caseCmd->add_subcommand("build", "Build a case folder (case.json + NRRD volumes) from scans");
    auto* optDefault = build->add_flag("--default", b->useDefault,
                                       "The default case from the packaged scans (Cranium.inv3 CT, Colin27 MRI, ch2bet mask)");
    auto* optCt = build->add_option("--ct", b->opts.ct, "CT: .inv3, NIfTI, NRRD, MetaImage or a DICOM folder");
    build->add_option("--mri", b->opts.mri, "MRI (any supported format)");
    build->add_option("--brain-mask", b->opts.brainMask, "Brain mask on the MRI grid (voxels > 0 are brain)");
    build->add_option("--name", b->opts.name, "Case name");
    build->add_flag("--force", b->force, "Rebuild even if an up-to-date case exists");
    build->add_option("--out", b->out, "Case folder to write")->required();
    optDefault->excludes(optCt);
    build->add_flag("--no-brain", b->noBrain, "Skip the brain model (registration and mesh)");
    build->add_flag("--no-reference", b->noReference, "With --default: skip the scripted reference session");
    build->add_option("--tets", b->tets, "Brain mesh size (tets)");
    build->callback([b, &rc] {
        CaseBuildOptions opts = b->opts;
        if (!b->useDefault && opts.ct.empty()) throw Error("case build: give --default or --ct FILE");
        if (b->useDefault) {
            if (!opts.mri.empty() || !opts.brainMask.empty()) throw Error("case build: --default takes no --mri/--brain-mask");
            const std::string name = opts.name;
            opts = defaultCaseOptions();
            if (name != "case") opts.name = name;
        }
        opts.force = b->force;
        CaseBuildResult r = buildCase(opts, b->out, stderrProgress());
        std::printf("%s case %s\n", r.reused ? "reused up-to-date" : "built", r.folder.c_str());
        const bool haveBrain = PatientCase::open(r.folder).hasBrainModel();
        if (!b->noBrain && !opts.mri.empty() && !opts.brainMask.empty() && (!r.reused || !haveBrain)) {
            brain::BrainModelOptions bo;
            bo.targetTets = b->tets;
            const brain::BrainModelReport rep = brain::buildBrainModel(r.folder, bo, stderrProgress());
            std::printf("%s", rep.text().c_str());
        }
        // The default case ships a reference performance: the scripted flap craniotomy.
        if (b->useDefault && !b->noReference && (!r.reused || !training::readReference(r.folder)))
            std::printf("%s", writeScriptedReference(r.folder).c_str());
        rc = 0;
    });

    struct Register {
        std::string caseDir;
        brain::BrainModelOptions bmo;
    };
    auto g = std::make_shared<Register>();
    CLI::App* reg = caseCmd->add_subcommand("register", "Register the MRI into the CT and mesh the brain (prints the fit)");
    reg->add_option("--case", g->caseDir, "Case folder")->required();
    reg->add_option("--tets", g->bmo.targetTets, "Brain mesh size (tets)");
    reg->add_flag("--same-patient", g->bmo.registration.samePatient, "CT and MRI of the same patient: rigid + mutual information");
    reg->callback([g, &rc] {
        const brain::BrainModelReport rep = brain::buildBrainModel(g->caseDir, g->bmo, stderrProgress());
        std::printf("%s", rep.text().c_str());
        rc = 0;
    });

    struct Risk {
        std::string caseDir, name, mask;
    };
    auto r = std::make_shared<Risk>();
    CLI::App* riskCmd = caseCmd->add_subcommand(
        "risk", "Find the structures at risk in the registered MRI (ventricles, sulcal CSF) and save their distance maps");
    riskCmd->add_option("--case", r->caseDir, "Case folder (with a brain model)")->required();
    riskCmd->callback([r, &rc] {
        const brain::RiskSegmentationReport rep = brain::segmentRiskStructures(r->caseDir, stderrProgress());
        std::printf("%s", rep.text().c_str());
        rc = 0;
    });
    CLI::App* addMask = caseCmd->add_subcommand("add-mask", "Add a label mask on the CT's grid as a structure at risk (NRRD, NIfTI, .seg.nrrd)");
    addMask->add_option("--case", r->caseDir, "Case folder")->required();
    addMask->add_option("--name", r->name, "Structure name (e.g. vessels); a Slicer segmentation's segments keep their own");
    addMask->add_option("--mask", r->mask, "Mask file: non-zero voxels are inside")->required();
    addMask->callback([r, &rc] {
        brain::addRiskMask(r->caseDir, r->name, r->mask);
        const std::string what = r->name.empty() ? std::string("the segmentation's segments") : "'" + r->name + "'";
        std::printf("%s: added %s as structures at risk\n", r->caseDir.c_str(), what.c_str());
        rc = 0;
    });
}

namespace {
/// Clearance and warnings of each trajectory of a plan on a case (plan show / suggest).
std::string describeRisk(const PatientCase& c, const plan::Plan& p, const std::vector<risk::Structure>& s, double toolMm,
                         double marginMm, const std::string& csvPath) {
    std::string out;
    std::optional<Image> brainMask, cavity;
    if (c.hasBrainModel()) brainMask = readImage(c.brainMaskCtPath()).image, cavity = readImage(c.cavityPath()).image;
    for (const plan::Trajectory& t : p.trajectories) {
        if (!t.complete()) continue;
        for (const std::string& w : risk::checkTrajectory(*t.entry, *t.target, c.ct(), brainMask ? &*brainMask : nullptr, s,
                                                          cavity ? &*cavity : nullptr))
            out += t.name + ": warning: " + w + "\n";
        if (s.empty()) continue;
        const risk::ClearanceProfile prof = risk::clearanceProfile(*t.entry, *t.target, s, 0.5 * toolMm);
        char b[160];
        std::snprintf(b, sizeof b, "%s: clearance (a %.1f mm tool; margin %.1f mm)\n", t.name.c_str(), toolMm, marginMm);
        out += b;
        std::string lines = prof.text(marginMm);
        for (std::size_t at = 0; at < lines.size();) {
            const std::size_t e = lines.find('\n', at);
            out += "  " + lines.substr(at, e - at + 1);
            at = e + 1;
        }
        if (!csvPath.empty() && &t == p.current()) writeTextAtomically(csvPath, prof.csv());
    }
    if (s.empty()) out += "no structures at risk in the case (run 'trephine case risk --case " + c.folder() + "')\n";
    return out;
}
} // namespace

void addMeshVerbs(CLI::App& app, int& rc) {
    struct Args {
        std::string mask, out, infoFile;
        int tets = 50000;
    };
    auto a = std::make_shared<Args>();
    CLI::App* meshCmd = app.add_subcommand("mesh", "Tetrahedral meshes: mesh a mask, or describe a mesh");
    meshCmd->add_option("--mask", a->mask, "Mask volume (voxels > 0 are inside)");
    meshCmd->add_option("--tets", a->tets, "Element count to aim for");
    meshCmd->add_option("--out", a->out, "Mesh to write (.vtu, or a TetGen base name ending in .node)");
    CLI::App* meshInfo = meshCmd->add_subcommand("info", "Quality report of a mesh file");
    meshInfo->add_option("FILE", a->infoFile, "Mesh (.vtu or TetGen .node)")->required();
    meshInfo->callback([a, &rc] {
        const std::string& f = a->infoFile;
        const bool tetgen = f.size() > 5 && f.substr(f.size() - 5) == ".node";
        const TetMesh m = tetgen ? readTetgenMesh(f.substr(0, f.size() - 5)) : brain::readVtu(f);
        std::printf("file:              %s\n%s", f.c_str(), meshQuality(m).text().c_str());
        rc = 0;
    });
    meshCmd->callback([a, meshInfo, &rc] {
        if (*meshInfo) return; // 'mesh info FILE' ran
        if (a->mask.empty() || a->out.empty()) throw Error("mesh: give --mask FILE --out FILE (or 'mesh info FILE')");
        LoadedImage li = readImage(a->mask);
        Image mask(li.image.geometry(), PixelType::UInt8, Modality::Mask);
        std::visit([&](const auto& v) {
            auto px = mask.pixels<std::uint8_t>();
            for (std::size_t i = 0; i < v.size(); ++i) px[i] = v[i] > 0;
        }, li.image.buffer());
        const ImageGeometry g = mask.geometry();
        int components = 0;
        const TetMesh m = brain::meshMask(mask, a->tets, [&](const glm::dvec3& p) { return g.patientToIndex(p); }, &components,
                                          stderrProgress());
        if (components > 1) std::printf("the mask has %d components: meshed the largest\n", components);
        const std::string& out = a->out;
        if (out.size() > 5 && out.substr(out.size() - 5) == ".node") writeTetgenMesh(m, out.substr(0, out.size() - 5));
        else brain::writeVtu(m, out);
        std::printf("wrote %s\n%s", out.c_str(), meshQuality(m).text().c_str());
        rc = 0;
    });
}

/// `info --gl`: what this machine renders with: the OpenGL context VTK gets (vendor, renderer,
/// version: llvmpipe means software) and the CUDA device the cores use.
void printGraphicsInfo() {
    if (!viewer::haveOffscreenGL()) {
        std::printf("OpenGL:      none: %s\n", viewer::offscreenBackendNote().c_str());
    } else {
        std::printf("OpenGL via:  %s: %s\n", viewer::toString(viewer::offscreenBackend()),
                    viewer::offscreenBackendNote().c_str());
        auto w = viewer::newOffscreenWindow(8, 8);
        auto r = vtkSmartPointer<vtkRenderer>::New();
        w->AddRenderer(r);
        w->Render();
        const char* caps = w->ReportCapabilities();
        std::istringstream in(caps ? caps : "");
        std::string line;
        for (const char* key : {"OpenGL vendor string:", "OpenGL renderer string:", "OpenGL version string:"}) {
            in.clear();
            in.seekg(0);
            while (std::getline(in, line)) {
                if (line.rfind(key, 0) != 0) continue;
                std::string v = line.substr(std::strlen(key));
                v.erase(0, v.find_first_not_of(' '));
                const std::string k(key);
                std::printf("%-12s %s\n", (k.substr(7, k.find(" string") - 7) + ":").c_str(), v.c_str());
            }
        }
    }
    std::printf("CUDA:        %s\n", fem::cudaDeviceName().c_str());
}

void addInfoVerb(CLI::App& app, int& rc) {
    auto file = std::make_shared<std::string>();
    auto gl = std::make_shared<bool>(false), probe = std::make_shared<bool>(false);
    CLI::App* info = app.add_subcommand("info", "Print a scan's geometry, value range and modality (--gl: this machine's OpenGL and CUDA)");
    info->add_option("FILE", *file, "Scan file or DICOM folder");
    info->add_flag("--gl", *gl, "Also print the OpenGL context VTK renders with (vendor, renderer, version) and the CUDA device");
    info->add_flag("--glx-probe", *probe,
                   "Only probe the X server's GLX step by step (vendors, framebuffer configs, VTK's attributes one by one, a context): "
                   "for a machine where VTK finds no config");
    info->callback([file, gl, probe, &rc] {
        if (*probe) {
            rc = probeGlx();
            return;
        }
        if (file->empty() && !*gl) throw CLI::RequiredError("FILE");
        if (!file->empty()) printInfo(*file);
        if (*gl) printGraphicsInfo();
        rc = 0;
    });
}

stylefx::StyleLibrary libraryNamed(const std::string& f) { return f == "default" ? stylefx::defaultLibrary() : stylefx::loadLibrary(f); }

struct RenderArgs {
    std::string renderCase, view = "3d", size = "512x512", renderOut, preset = "CT-Bone";
    std::vector<double> window;
    std::string renderPlan;
    double alongMm = -1.0;
    double riskMapMm = 0.0; ///< 3D: the clearance map within this radius of the entry
    bool renderBrain = false, brainVolume = false, smoothGradients = false, smoothRay = false, noSkull = false;
    std::string brainMode = "fvr";
    double pushMm = 0.0;
    std::string skullMode = "fvr", shadows = "soft";
    std::optional<double> sampleDistance, jitter;
    std::optional<std::size_t> drill;
    bool noRefine = false;
    std::string renderStyles;
    std::optional<double> budgetMs; ///< 3D: the quality governor chooses the skull's knobs for this frame time
};

/// `render --budget-ms`: the governor's choice for the 3D pane's skull at this size, from this
/// machine's trade tables (calibrated now when there are none or they are unreadable); prints it.
void chooseRenderQuality(const PatientCase& c, double budgetMs, viewer::RenderOptions& ro) {
    const MachineKey key = currentMachine();
    const LoadedTables t = loadTables(key, configFolder(), [&] {
        std::fprintf(stderr, "calibrating the quality tables of this machine (once; trephine calibrate)\n");
        CalibrationOptions o;
        o.progress = stderrProgress();
        return calibrateSkull(c.ct(), viewer::builtinPreset("CT-Bone"), o);
    });
    if (!t.message.empty()) std::fprintf(stderr, "quality: %s\n", t.message.c_str());
    session::QualityGovernor g;
    g.setTables(t.tables);
    const char* comp = skullComponent(ro.volumeMode);
    const session::GovernorChoice ch = g.chooseFor({{comp, double(ro.width) * ro.height, 1.0}}, budgetMs);
    std::printf("quality: %s [tables: %s]\n", ch.summary(g.tables()).c_str(), t.origin.c_str());
    if (ch.point.empty() || ch.point[0] < 0) return;
    for (const auto& [k, v] : g.table(comp)->points[std::size_t(ch.point[0])].knobs) {
        if (k == "sample_mm") ro.sampleDistance = v;
        else if (k == "jitter") ro.jitter = v;
        else if (k == "refine") ro.refine = v != 0;
        else if (k == "substep_vox") ro.subStepVoxels = v;
        else if (k == "whole_ray") ro.wholeRay = v != 0;
        else if (k == "image_sample") ro.imageSampleDistance = v;
    }
}

int runRender(const RenderArgs& a) {
    PatientCase c = PatientCase::open(a.renderCase);
    viewer::RenderOptions ro;
    std::tie(ro.width, ro.height) = parseSize(a.size);
    ro.preset = a.preset;
    ro.volumeMode = a.skullMode == "iso" ? viewer::VolumeMode::Isosurface : viewer::VolumeMode::Composite;
    ro.sampleDistance = a.sampleDistance;
    ro.refine = !a.noRefine;
    ro.jitter = a.jitter;
    ro.drill = a.drill;
    ro.shadows = a.shadows == "off" ? viewer::RigidVolumeMapper::ShadowsOff
                 : a.shadows == "hard" ? viewer::RigidVolumeMapper::ShadowsHard
                                     : viewer::RigidVolumeMapper::ShadowsSoft;
    if (a.window.size() == 2) {
        ro.level = a.window[0];
        ro.width_ = a.window[1];
    }
    std::optional<Image> brainMask;
    std::optional<TetMesh> brainMesh;
    std::optional<Image> mri;
    std::vector<glm::vec3> pushed;
    std::string report;
    bool renderBrain = a.renderBrain || a.brainVolume;
    if (renderBrain) {
        brainMask = readImage(c.brainMaskCtPath()).image; // throws naming what to run without a brain model
        brainMesh = brain::readVtu(c.brainMeshPath());
        ro.outline = &*brainMask;
        ro.mesh = &*brainMesh;
        if (a.brainVolume) {
            if (!c.hasMri()) throw Error(a.renderCase + ": the case has no MRI for the brain volume");
            mri = c.mri();
            ro.brainMri = &*mri;
            tetray::Params p;
            p.mode = a.brainMode == "iso" ? tetray::Mode::Isosurface : tetray::Mode::Fvr;
            p.smoothGradient = a.smoothGradients;
            p.smoothRay = a.smoothRay;
            p.step = 0.5f;
            p.isovalue = 95.0f;
            p.isoColour = glm::vec3(0.93f, 0.72f, 0.68f);
            p.jitter = 1.0f;
            ro.brainParams = p;
            ro.skull = !a.noSkull;
            ro.report = &report;
            if (a.pushMm != 0.0) {
                // Gaussian push (σ 20 mm) down at the vertex, right of the midline: a
                // tool pressing through a craniotomy, seen on the silhouette.
                std::size_t top = 0;
                for (std::size_t i = 0; i < brainMesh->positions.size(); ++i) {
                    const glm::vec3& q = brainMesh->positions[i];
                    if (q.x < -15.0f && q.z > brainMesh->positions[top].z) top = i;
                }
                tetray::GaussianPush g;
                g.centre = brainMesh->positions[top];
                g.offset = glm::vec3(0.0f, 0.0f, -float(a.pushMm));
                g.sigma = 20.0f;
                pushed.resize(brainMesh->positions.size());
                for (std::size_t i = 0; i < pushed.size(); ++i) pushed[i] = g.apply(brainMesh->positions[i]);
                ro.brainPositions = &pushed;
            }
        }
    }
    if (!a.renderPlan.empty()) {
        const plan::Plan p = plan::loadPlan(a.renderPlan, caseBounds(c));
        ro.trajectories = overlaysOf(p);
        // Red where a path comes within 3 mm (a 2 mm tool) of a structure at risk of the case.
        const std::vector<risk::Structure> s = brain::loadRiskStructures(c);
        if (!s.empty())
            for (viewer::TrajectoryOverlay& o : ro.trajectories)
                if (o.entry && o.target && glm::length(*o.target - *o.entry) > 0)
                    o.nearRuns = risk::clearanceProfile(*o.entry, *o.target, s, risk::kToolRadiusMm).within(risk::kMarginMm);
        const plan::Trajectory* cur = p.current();
        if (a.riskMapMm > 0) {
            if (s.empty()) throw Error(a.renderCase + ": no structures at risk for --risk-map (run 'trephine case risk --case " + a.renderCase + "')");
            if (!cur || !cur->complete()) throw Error(a.renderPlan + ": --risk-map needs a selected trajectory with an entry and a target");
            // On the bone's outer surface (what the 3D view shows), every 1 mm within the radius.
            const Image& ct = c.ct();
            const risk::RiskGrid g = risk::riskGridAround(*cur->entry, *cur->target, s, risk::kToolRadiusMm, a.riskMapMm, 1.0,
                                                          [&](const glm::dvec3& q) { return ct.samplePatient(q, hu::kAir) >= hu::kBone; });
            std::size_t nValid = 0;
            for (std::uint8_t v : g.valid) nValid += v;
            std::fprintf(stderr, "risk map: %zu entries within %.0f mm scored in %.2f s\n", nValid, a.riskMapMm, g.seconds);
            // Lifted 1.5 mm off the bone along each path so the volume's surface does not hide it.
            std::vector<glm::dvec3> lifted = g.points;
            for (std::size_t i = 0; i < lifted.size(); ++i)
                if (g.valid[i]) lifted[i] += 1.5 * glm::normalize(lifted[i] - *cur->target);
            ro.clearanceMap = {lifted, g.valid, 2 * g.n + 1, g.clearanceMm, risk::kMarginMm};
        }
    }
    ro.alongMm = a.alongMm;
    if (a.budgetMs) {
        if (a.view != "3d") throw Error("--budget-ms: only the 3d view has quality knobs");
        if (a.sampleDistance || a.jitter || a.noRefine) throw Error("--budget-ms chooses the sample distance, jitter and refinement: give either it or them");
        chooseRenderQuality(c, *a.budgetMs, ro);
    }
    if (!a.renderStyles.empty()) {
        if (a.view != "3d") throw Error("--styles: only the 3d view is rendered with styles");
        stylefx::StyledRenderOptions so;
        std::tie(so.width, so.height) = parseSize(a.size);
        const viewer::RgbImage img = stylefx::renderStyledCt(c.ct(), libraryNamed(a.renderStyles), so);
        viewer::writePng(img, a.renderOut);
        std::printf("%s\n", a.renderOut.c_str());
        return 0;
    }
    const viewer::RgbImage img = viewer::renderView(c.ct(), viewer::viewKindFromString(a.view), ro);
    viewer::writePng(img, a.renderOut);
    if (!report.empty()) std::printf("%s\n", report.c_str());
    std::printf("%s\n", a.renderOut.c_str());
    return 0;
}

void addRenderVerb(CLI::App& app, int& rc) {
    auto a = std::make_shared<RenderArgs>();
    CLI::App* render = app.add_subcommand("render", "Render a view of a case headless to PNG");
    render->add_option("--case", a->renderCase, "Case folder")->required();
    render->add_option("--view", a->view, "3d | axial | sagittal | coronal | trajectory (perpendicular to the plan's trajectory)")
        ->check(CLI::IsMember({"3d", "axial", "sagittal", "coronal", "trajectory"}));
    render->add_option("--plan", a->renderPlan, "Draw this plan's trajectories and craniotomies (slices centred on the target)");
    render->add_option("--along", a->alongMm, "Trajectory view: distance from the entry in mm (default: half way)");
    render->add_option("--risk-map", a->riskMapMm, "3D with --plan: colour the head by the clearance of the path from each entry within this radius (mm)");
    render->add_option("--size", a->size, "WIDTHxHEIGHT in pixels (default 512x512)");
    render->add_option("--preset", a->preset, "3D transfer-function preset (CT-Bone, CT-Skin)");
    render->add_option("--window", a->window, "Slice window LEVEL WIDTH in HU")->expected(2);
    render->add_option("--out", a->renderOut, "PNG to write")->required();
    render->add_flag("--brain", a->renderBrain, "Show the brain model: its outline on slices, its mesh in 3D (skull cut away)");
    render->add_flag("--brain-volume", a->brainVolume,
                     "3D: draw the brain volumetrically (tetrahedral ray caster over the MRI) instead of its mesh; implies --brain");
    render->add_option("--mode", a->brainMode, "Brain rendering: fvr | iso")->check(CLI::IsMember({"fvr", "iso"}));
    render->add_flag("--smooth-gradients", a->smoothGradients, "Brain: per-vertex illumination correction (reference 4.4.3)");
    render->add_flag("--smooth-ray", a->smoothRay, "Brain: G1 Hermite rays (reference 4.4.2)");
    render->add_option("--push", a->pushMm, "Brain: a synthetic push (mm) down into the top of its right hemisphere");
    render->add_flag("--no-skull", a->noSkull, "Brain: hide the skull");
    render->add_option("--skull-mode", a->skullMode, "3D CT: fvr (transfer function) | iso (the preset's refined isosurfaces)")
        ->check(CLI::IsMember({"fvr", "iso"}));
    render->add_option("--sample-distance", a->sampleDistance, "3D CT: ray step in mm (default 0.5)");
    render->add_flag("--no-refine", a->noRefine, "3D CT isosurfaces: no intersection refinement (VTK's stock isosurface)");
    render->add_option("--jitter", a->jitter, "3D CT: ray-start jitter in steps, 0..1 (default 1 for fvr, 0 for iso)");
    render->add_option("--drill", a->drill, "3D: show burr N (0 = the smallest) 4 mm outside the plan's entry, casting its shadow");
    render->add_option("--shadows", a->shadows, "3D: the drill's shadow: off | hard | soft")->check(CLI::IsMember({"off", "hard", "soft"}));
    render->add_option("--budget-ms", a->budgetMs,
                       "3D CT: let the quality governor choose the sample distance, jitter and refinement that fit this frame time "
                       "(ms, from this machine's trade tables: trephine calibrate) and print them")
        ->check(CLI::PositiveNumber);
    render->add_option("--styles", a->renderStyles, "3D: render the CT with this style library ('default': the built-in one)");
    render->callback([a, &rc] { rc = runRender(*a); });
}

void addPlanVerbs(CLI::App& app, int& rc) {
    struct Args {
        std::string planFile, markupsFile, planOut, planCase, planName = "Trajectory 1", entryText, targetText, csvOut;
        double planRadius = 15.0, toolMm = 2.0, marginMm = 3.0, withinMm = 15.0;
    };
    auto a = std::make_shared<Args>();
    CLI::App* planCmd = app.add_subcommand("plan", "Surgical plans: show, create, export to and import from 3D Slicer markups");
    planCmd->require_subcommand(1);
    CLI::App* planShow = planCmd->add_subcommand("show", "Print the trajectories, lengths and angles of a plan");
    planShow->add_option("--plan", a->planFile, "Plan file (.json)")->required();
    planShow->add_option("--case", a->planCase, "Case folder: also the clearance to its structures at risk and the warnings");
    planShow->add_option("--tool-mm", a->toolMm, "Tool diameter for the clearance (mm, default 2)");
    planShow->add_option("--margin-mm", a->marginMm, "Clearance below this is flagged (mm, default 3)");
    planShow->add_option("--csv", a->csvOut, "Write the selected trajectory's clearance profile (depth, per structure) as CSV");
    planShow->callback([a, &rc] {
        const plan::Plan p = plan::loadPlan(a->planFile);
        std::printf("%s", plan::describe(p).c_str());
        if (!a->planCase.empty()) {
            const PatientCase c = PatientCase::open(a->planCase);
            std::printf("%s", describeRisk(c, p, brain::loadRiskStructures(c), a->toolMm, a->marginMm, a->csvOut).c_str());
        }
        rc = 0;
    });
    CLI::App* planSuggest = planCmd->add_subcommand("suggest", "The entry of greatest clearance near the selected trajectory's entry");
    planSuggest->add_option("--case", a->planCase, "Case folder (with structures at risk)")->required();
    planSuggest->add_option("--plan", a->planFile, "Plan file (.json)")->required();
    planSuggest->add_option("--within-mm", a->withinMm, "Search radius about the current entry (mm, default 15)");
    planSuggest->add_option("--tool-mm", a->toolMm, "Tool diameter (mm, default 2)");
    planSuggest->add_option("--out", a->planOut, "Write the plan with the suggested entry here (default: only print it)");
    planSuggest->callback([a, &rc] {
        const PatientCase c = PatientCase::open(a->planCase);
        plan::Plan p = plan::loadPlan(a->planFile, caseBounds(c));
        plan::Trajectory* t = p.current();
        if (!t || !t->complete()) throw Error(a->planFile + ": no selected trajectory with an entry and a target");
        const std::vector<risk::Structure> s = brain::loadRiskStructures(c);
        if (s.empty()) throw Error(a->planCase + ": no structures at risk (run 'trephine case risk --case " + a->planCase + "')");
        // The candidates sit on the surface the current entry sits on: the skin, or the bone.
        const Image& ct = c.ct();
        bool onBone = false;
        const auto surface = risk::surfaceOfEntry(ct, *t->entry, &onBone);
        const auto t0 = std::chrono::steady_clock::now();
        const auto sug = risk::suggestEntry(*t->entry, *t->target, s, 0.5 * a->toolMm, a->withinMm, surface);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!sug) throw Error("suggest: no candidate entry found");
        std::printf("%s: current entry %.1f, %.1f, %.1f: clearance %.1f mm (%s at %.1f mm depth)\n", t->name.c_str(), t->entry->x,
                    t->entry->y, t->entry->z, sug->current.clearanceMm, sug->current.structure.c_str(), sug->current.depthMm);
        std::printf("suggested entry %.1f, %.1f, %.1f (%.1f mm away, on the %s): clearance %.1f mm (%s at %.1f mm depth); "
                    "%zu candidates within %.0f mm in %.2f s\n",
                    sug->entry.x, sug->entry.y, sug->entry.z, sug->movedMm, onBone ? "bone" : "skin", sug->clearance.clearanceMm,
                    sug->clearance.structure.c_str(), sug->clearance.depthMm, sug->candidates, a->withinMm, secs);
        if (!a->planOut.empty()) {
            t->entry = sug->entry;
            plan::savePlan(p, a->planOut);
            std::printf("wrote %s\n", a->planOut.c_str());
        }
        rc = 0;
    });
    CLI::App* planNew = planCmd->add_subcommand("new", "Write a plan with one trajectory");
    planNew->add_option("--case", a->planCase, "Case folder (points are checked against its CT)")->required();
    planNew->add_option("--entry", a->entryText, "Entry point x,y,z (LPS mm)")->required();
    planNew->add_option("--target", a->targetText, "Target point x,y,z (LPS mm)")->required();
    planNew->add_option("--name", a->planName, "Trajectory name");
    planNew->add_option("--radius", a->planRadius, "Craniotomy radius (mm, default 15)");
    planNew->add_option("--out", a->planOut, "Plan file to write")->required();
    planNew->callback([a, &rc] {
        PatientCase c = PatientCase::open(a->planCase);
        plan::Plan p;
        p.caseName = c.name();
        plan::Trajectory t;
        t.name = a->planName;
        t.entry = parsePoint(a->entryText, "--entry");
        t.target = parsePoint(a->targetText, "--target");
        t.craniotomyRadiusMm = a->planRadius;
        p.trajectories.push_back(t);
        p.selected = 0;
        plan::validate(p, caseBounds(c), a->planOut);
        plan::savePlan(p, a->planOut);
        std::printf("%s", plan::describe(p).c_str());
        rc = 0;
    });
    CLI::App* planExport = planCmd->add_subcommand("export", "Export a plan as 3D Slicer markups (.mrk.json, LPS)");
    planExport->add_option("--plan", a->planFile, "Plan file (.json)")->required();
    planExport->add_option("--markups", a->markupsFile, "Markups file to write (.mrk.json)")->required();
    planExport->callback([a, &rc] {
        plan::exportMarkups(plan::loadPlan(a->planFile), a->markupsFile);
        std::printf("wrote %s\n", a->markupsFile.c_str());
        rc = 0;
    });
    CLI::App* planImport = planCmd->add_subcommand("import", "Import 3D Slicer markups (Line markups, LPS) as a plan");
    planImport->add_option("--markups", a->markupsFile, "Markups file (.mrk.json)")->required();
    planImport->add_option("--out", a->planOut, "Plan file to write")->required();
    planImport->add_option("--case", a->planCase, "Case folder: check the points against its CT");
    planImport->callback([a, &rc] {
        plan::Plan p = plan::importMarkups(a->markupsFile);
        if (!a->planCase.empty()) {
            PatientCase c = PatientCase::open(a->planCase);
            p.caseName = c.name();
            plan::validate(p, caseBounds(c), a->markupsFile);
        }
        plan::savePlan(p, a->planOut);
        std::printf("%s", plan::describe(p).c_str());
        rc = 0;
    });
}

void addStyleVerbs(CLI::App& app, int& rc) {
    struct Args {
        std::string lib = "default", name, out, light, dir;
        int size = 256;
    };
    auto a = std::make_shared<Args>();
    CLI::App* styleCmd = app.add_subcommand("style", "Lit-sphere style libraries: render a style's sphere map, export all as PNG");
    styleCmd->require_subcommand(1);
    CLI::App* styleRender = styleCmd->add_subcommand("render", "Render one style's sphere map to PNG");
    styleRender->add_option("--library", a->lib, "Style library (.json), or 'default' for the built-in one");
    styleRender->add_option("--style", a->name, "Style name")->required();
    styleRender->add_option("--light", a->light, "Light direction x,y,z in eye space (default: the library's)");
    styleRender->add_option("--size", a->size, "Sphere map size in pixels (default 256)");
    styleRender->add_option("--out", a->out, "PNG to write")->required();
    styleRender->callback([a, &rc] {
        stylefx::StyleLibrary lib = libraryNamed(a->lib);
        const int i = lib.indexOf(a->name);
        if (i < 0) throw Error(a->lib + ": no style named '" + a->name + "'");
        glm::vec3 light = lib.light;
        if (!a->light.empty()) {
            const glm::dvec3 l = parsePoint(a->light, "--light");
            if (!(glm::length(l) > 0.0)) throw Error("--light: the direction must not be zero");
            light = glm::normalize(glm::vec3(l));
        }
        stylefx::writeSphereMapPng(stylefx::synthesize(lib.styles[std::size_t(i)], light, a->size), a->out);
        std::printf("%s\n", a->out.c_str());
        rc = 0;
    });
    CLI::App* styleExport = styleCmd->add_subcommand("export", "Export every style's sphere map as a MatCap PNG");
    styleExport->add_option("--library", a->lib, "Style library (.json), or 'default'");
    styleExport->add_option("--dir", a->dir, "Folder to write into")->required();
    styleExport->add_option("--size", a->size, "Sphere map size in pixels (default 256)");
    styleExport->callback([a, &rc] {
        const stylefx::StyleLibrary lib = libraryNamed(a->lib);
        fs::create_directories(a->dir);
        for (const stylefx::Style& st : lib.styles) {
            std::string base = st.name;
            for (char& ch : base)
                if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') ch = '_';
            const std::string f = (fs::path(a->dir) / (base + ".png")).string();
            stylefx::writeSphereMapPng(stylefx::synthesize(st, lib.light, a->size), f);
            std::printf("%s\n", f.c_str());
        }
        rc = 0;
    });
}

void addSimVerbs(CLI::App& app, int& rc) {
    CLI::App* simCmd = app.add_subcommand("sim", "The craniotomy simulation without the GUI");
    simCmd->require_subcommand(1);
    struct Replay {
        ReplayOptions o;
        bool noBrain = false, cpu = false;
        std::string slices = "as-scanned";
    };
    auto r = std::make_shared<Replay>();
    CLI::App* simReplay = simCmd->add_subcommand("replay", "Run a recorded drilling trajectory headless and write the session report");
    simReplay->add_option("--case", r->o.caseDir, "Case folder")->required();
    simReplay->add_option("--trajectory", r->o.trajectory, "Trajectory CSV (t,x,y,z,qw,qx,qy,qz,buttons)")->required();
    simReplay->add_option("--report", r->o.report, "Write the session report (JSON) here");
    simReplay->add_option("--plan", r->o.planPath, "Plan (default: the case's plan.json when there is one)");
    simReplay->add_option("--burr", r->o.burr, "Burr index (0 = Round 2 mm; default 3 = Round 6 mm)");
    simReplay->add_option("--frames", r->o.frames, "Write PNG frames of the drilled skull into this folder");
    simReplay->add_option("--frame-every", r->o.frameEvery, "Seconds of session time between frames (default 1)");
    simReplay->add_option("--frame-size", r->o.frameSize, "Frame width in pixels (default 640)");
    simReplay->add_option("--frame-start", r->o.frameStart, "No frames before this session time (s)");
    simReplay->add_option("--save-ct", r->o.saveCt, "Write the drilled CT (the session's bone at the end) to this file (.nrrd, .mha, .nii.gz)");
    simReplay->add_flag("--no-brain", r->noBrain, "Keep the brain still after the flap is lifted (no FEM)");
    simReplay->add_option("--fem-radius", r->o.femRadiusMm, "The brain's dynamic region: elements within this of the opening (mm, default 35; 0: all)");
    simReplay->add_flag("--cpu", r->cpu, "The brain's FEM on the CPU even where there is a GPU");
    simReplay->add_option("--slices", r->slices,
                          "The CT across thick slices: as-scanned (default), bspline, catmull-rom, shape-based (experimental)");
    simReplay->callback([r, &rc] {
        ReplayOptions o = r->o;
        o.slices = session::sliceReconstructionFromString(r->slices);
        o.brain = !r->noBrain;
        o.gpu = !r->cpu;
        if (!(o.femRadiusMm >= 0) || !std::isfinite(o.femRadiusMm))
            throw Error("--fem-radius " + std::to_string(o.femRadiusMm) + ": must be 0 (all) or a positive radius in mm");
        rc = runSimReplay(o);
    });
    auto demo = std::make_shared<DemoTrajectoryOptions>();
    CLI::App* simDemo = simCmd->add_subcommand("demo-trajectory", "Write a scripted craniotomy around the plan's entry as a trajectory CSV");
    simDemo->add_option("--case", demo->caseDir, "Case folder")->required();
    simDemo->add_option("--plan", demo->planPath, "Plan (default: the case's plan.json)");
    simDemo->add_option("--out", demo->out, "CSV to write")->required();
    simDemo->add_option("--seconds", demo->seconds, "Duration (default 20); with --flap, seconds per turn");
    simDemo->add_flag("--flap", demo->flap, "The whole craniotomy: cut the outline through the skull, then lift the bone flap");
    simDemo->add_option("--burr", demo->burr, "With --flap: the burr to lay the cut out for (default 3 = Round 6 mm)");
    simDemo->add_flag("--touch", demo->touch, "With --flap: then press the brain 6 mm through the opening and let go");
    simDemo->callback([demo, &rc] {
        if (demo->touch && !demo->flap) throw Error("--touch needs --flap (the brain is reached through the opening)");
        rc = runSimDemoTrajectory(*demo);
    });

    // Training: reports, the history, the reference (app/training_report.h).
    struct Report {
        SimReportOptions o;
        bool noSnapshots = false;
    };
    auto rep = std::make_shared<Report>();
    CLI::App* simReport = simCmd->add_subcommand("report", "A session's training report (scores, the cut's map, the timeline, snapshots) as HTML");
    simReport->add_option("--case", rep->o.caseDir, "Case folder")->required();
    simReport->add_option("--session", rep->o.session, "A session of the case's history (default: the newest)");
    simReport->add_option("--recording", rep->o.recording, "Or a recording (CSV) of this case");
    simReport->add_option("--burr", rep->o.burr, "With --recording: the burr it started with (default 3 = Round 6 mm)");
    simReport->add_option("--plan", rep->o.planPath, "Plan (default: the case's plan.json when there is one)");
    simReport->add_option("--out", rep->o.out, "The page to write (.html)")->required();
    simReport->add_flag("--no-snapshots", rep->noSnapshots, "No snapshots (they need an X display)");
    simReport->callback([rep, &rc] {
        SimReportOptions o = rep->o;
        o.snapshots = !rep->noSnapshots;
        if (!o.session.empty() && !o.recording.empty()) throw Error("sim report: give --session or --recording, not both");
        rc = runSimReport(o);
    });
    auto hist = std::make_shared<SimHistoryOptions>();
    CLI::App* simHistory = simCmd->add_subcommand("history", "A case's sessions with their scores (and as a page, or two compared)");
    simHistory->add_option("--case", hist->caseDir, "Case folder")->required();
    simHistory->add_option("--html", hist->html, "Write the history page here");
    simHistory->add_option("--compare", hist->compareA, "Compare two sessions: --compare A --with B (compare.html beside --html)");
    simHistory->add_option("--with", hist->compareB, "The second session of --compare");
    simHistory->callback([hist, &rc] { rc = runSimHistory(*hist); });
    auto refo = std::make_shared<SimReferenceOptions>();
    CLI::App* simRef = simCmd->add_subcommand("reference", "Set the case's reference performance: a session of its history, or the scripted craniotomy");
    simRef->add_option("--case", refo->caseDir, "Case folder")->required();
    simRef->add_option("--session", refo->session, "The session to mark as the reference");
    simRef->add_option("--label", refo->label, "Its label (default: session ID)");
    simRef->add_flag("--scripted", refo->scripted, "The scripted flap craniotomy (labelled as scripted)");
    simRef->callback([refo, &rc] { rc = runSimReference(*refo); });
}

} // namespace

VerbRegistration::VerbRegistration(const char* name, VerbFamily add) { registry().emplace_back(name, add); }

int runCli(int argc, char** argv, GuiRequest& gui) {
    CLI::App app{"Trephine: neurosurgery planning and simulation.\n"
                 "Without a verb, opens the GUI."};
    app.set_version_flag("--version", std::string(TREPHINE_VERSION));
    app.require_subcommand(0, 1);
    app.add_option("--case", gui.caseFolder, "GUI: open this case folder");
    app.add_option("--screenshot", gui.screenshot, "GUI: save a screenshot of the window once shown, then quit");
    app.add_option("--screenshot-after", gui.screenshotAfterS, "GUI with --screenshot: seconds after the window shows (default 1.5)")
        ->check(CLI::Range(0.1, 3600.0));
    app.add_flag("--simulate", gui.simulate, "GUI: start the simulation on the case plan's selected trajectory");
    app.add_option("--script", gui.script, "GUI with --simulate: a recording (CSV) that drives the tool first");
    app.add_flag("--print-session-clock", gui.printSessionClock, "GUI: print the session time on stdout each frame");
    app.add_flag("--print-frame-times", gui.printFrameTimes,
                 "GUI: print each rendered simulation frame on stdout: the time since the last one, VTK's render (the skull) and the brain layer's parts (ms)");
    app.add_option("--fem-radius", gui.femRadiusMm,
                   "GUI: the brain's FEM region (mm; 0: the whole brain); default: measured when the brain opens "
                   "(the whole brain where this machine steps it at twice real time, else the largest region that does)")
        ->check(CLI::Range(0.0, 1000.0));
    app.add_option("--unfinished", gui.unfinished, "GUI: a session on the case that did not end: ask (default), resume, set-aside")
        ->check(CLI::IsMember({"ask", "resume", "set-aside"}));
    int rc = -1; // no verb: the GUI
    for (VerbFamily add : {addCaseVerbs, addMeshVerbs, addInfoVerb, addRenderVerb, addPlanVerbs, addStyleVerbs, addSimVerbs, addQualityVerbs}) add(app, rc);
    for (const auto& [name, add] : registry()) add(app, rc);
    try {
        app.parse(argc, argv); // the chosen verb's callback runs in here
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "trephine: error: %s\n", e.what());
        return 1;
    }
    return rc;
}

} // namespace trephine::app
