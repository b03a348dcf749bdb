// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <sstream>
#include <thread>
#include <unistd.h>

#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "app/cli.h"
#include "bench/integrated_core.h"
#include "planning/brain/mesh_vtu.h"
#include "planning/case/image_io.h"
#include "planning/plan/plan.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "simulation/devices/input_device.h"
#include "simulation/drill/session.h"
#include "simulation/haptics/haptic_loop.h"
#include "viewer/core/brain_layer.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/scenes.h"

namespace trephine::app {
namespace fs = std::filesystem;

drill::BurrGeometry burrGeometry(const viewer::BurrSpec& b) {
    drill::BurrGeometry g;
    g.radius = 0.5 * b.diameterMm;
    g.kind = b.shape == viewer::BurrShape::Round    ? drill::BurrKind::Round
             : b.shape == viewer::BurrShape::Acorn ? drill::BurrKind::Acorn
                                                   : drill::BurrKind::Cylinder;
    return g;
}

CraniotomySetup makeCraniotomySetup(const Image& ct, const std::string& caseDir, const plan::Trajectory* t, bool hadPlan) {
    CraniotomySetup s;
    s.ct = ct;
    s.caseDir = caseDir;
    if (!caseDir.empty())
        for (const auto& [file, slot] : {std::pair{"brain_mask_ct.nrrd", &s.brainMask}, std::pair{"cavity.nrrd", &s.cavity}}) {
            const fs::path p = fs::path(caseDir) / file;
            if (!fs::exists(p)) continue;
            Image m = readImage(p.string()).image;
            if (m.geometry().dims != s.ct.geometry().dims)
                throw Error(p.string() + ": not on the CT's grid (rebuild the case's brain model)");
            *slot = std::move(m);
        }
    if (t && t->complete() && t->lengthMm() > 0) {
        s.outward = -t->direction();
        s.craniotomy = drill::Craniotomy{*t->entry, s.outward, t->craniotomyRadiusMm};
        s.flap = *s.craniotomy;
        // The plan's entry is on the skin: drilling starts where the trajectory meets the bone.
        s.entry = *t->entry;
        for (double d = -20.0; d < t->lengthMm(); d += 0.25) {
            const glm::dvec3 p = *t->entry - s.outward * d;
            if (s.ct.samplePatient(p, -1000.0) >= 400.0) {
                s.entry = p;
                break;
            }
        }
    } else {
        s.entry = viewer::topOfHead(s.ct);
        s.outward = {0, 0, 1};
        s.note = hadPlan ? "the plan has no complete trajectory: starting at the top of the head"
                         : "no plan: starting at the top of the head (drilling outside a craniotomy is not assessed)";
        s.flap = drill::Craniotomy{s.entry, s.outward, 15.0};
    }
    return s;
}

void configureSimulator(drill::DrillSimulator& sim, const CraniotomySetup& s, const viewer::BurrSpec& burr) {
    sim.setBurr(burrGeometry(burr));
    sim.setWatch(s.brainMask ? &*s.brainMask : nullptr, s.cavity ? &*s.cavity : nullptr);
    sim.setCraniotomy(s.craniotomy);
    sim.setFlapOutline(s.flap);
}

double skullThicknessMm(const CraniotomySetup& s) {
    double bone = -1, soft = 0;
    for (double d = 0; d < 40.0; d += 0.1) {
        const bool isBone = s.ct.samplePatient(s.entry - s.outward * d, -1000.0) >= 400.0;
        if (isBone) {
            bone = d;
            soft = 0;
        } else if (bone >= 0 && (soft += 0.1) >= 2.0) {
            break;
        } else if (bone < 0 && d > 3.0) {
            return 0.0;
        }
    }
    return std::max(0.0, bone);
}

CraniotomySetup loadCraniotomySetup(const std::string& caseDir, const std::string& planPath) {
    const PatientCase c = PatientCase::open(caseDir);
    std::string path = planPath;
    if (path.empty() && fs::exists(fs::path(caseDir) / "plan.json")) path = (fs::path(caseDir) / "plan.json").string();
    const plan::Trajectory* t = nullptr;
    plan::Plan p;
    if (!path.empty()) {
        p = plan::loadPlan(path, caseBounds(c));
        t = p.current();
        if (!t || !t->complete())
            for (const plan::Trajectory& x : p.trajectories)
                if (x.complete()) t = &x;
    }
    return makeCraniotomySetup(c.ct(), caseDir, t, !path.empty());
}

std::optional<glm::dvec3> brainSurfaceUnderFlap(const CraniotomySetup& s) {
    if (!s.brainMask) return std::nullopt;
    for (double d = -10.0; d < 80.0; d += 0.25) {
        const glm::dvec3 p = s.flap.centre - s.flap.normal * d;
        if (s.brainMask->samplePatient(p, 0.0) >= 0.5) return p;
    }
    return std::nullopt;
}

std::unique_ptr<brainsim::BrainSimulator> makeBrainSimulator(const std::string& caseDir, const CraniotomySetup& s,
                                                             const brainsim::BrainParams& p) {
    const fs::path f = fs::path(caseDir) / "brain.vtu";
    if (!fs::exists(f)) throw Error(f.string() + ": the case has no brain model (run 'trephine case register --case " + caseDir + "')");
    return makeBrainSimulator(brain::readVtu(f.string()), s, p);
}

std::unique_ptr<brainsim::BrainSimulator> makeBrainSimulator(const TetMesh& mesh, const CraniotomySetup& s,
                                                             const brainsim::BrainParams& p) {
    // The region's centre: the brain's surface under the flap, else the mesh vertex nearest it.
    glm::dvec3 c = s.flap.centre;
    if (const auto surf = brainSurfaceUnderFlap(s)) c = *surf;
    else {
        double best = 1e300;
        for (const glm::vec3& v : mesh.positions)
            if (const double d = glm::length(glm::dvec3(v) - s.flap.centre); d < best) best = d, c = glm::dvec3(v);
    }
    return std::make_unique<brainsim::BrainSimulator>(mesh, c, p);
}

glm::dmat4 toolMatrix(const drill::ToolPose& p) {
    const glm::dvec3 z = glm::normalize(p.axis);
    const glm::dvec3 ref = std::abs(z.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
    const glm::dvec3 x = glm::normalize(glm::cross(ref, z)), y = glm::cross(z, x);
    glm::dmat4 m(1.0);
    m[0] = glm::dvec4(x, 0);
    m[1] = glm::dvec4(y, 0);
    m[2] = glm::dvec4(z, 0);
    m[3] = glm::dvec4(p.tip, 1);
    return m;
}

namespace {

/// An off-screen view of the drilled skull: refined bone isosurface, the drill with its shadow.
struct SkullView {
    vtkSmartPointer<vtkRenderWindow> window;
    vtkSmartPointer<vtkRenderer> renderer = vtkSmartPointer<vtkRenderer>::New();
    std::unique_ptr<viewer::VolumeScene> scene;
    SkullView(const Image& ct, const CraniotomySetup& s, int size, const viewer::BurrSpec& burr, double stepMm = 1.0)
        : window(viewer::newOffscreenWindow(size, size * 3 / 4)) {
        window->AddRenderer(renderer);
        scene = std::make_unique<viewer::VolumeScene>(renderer);
        scene->setImage(ct, viewer::builtinPreset("CT-Bone"));
        scene->setMode(viewer::VolumeMode::Isosurface);
        scene->setSampleDistance(stepMm);
        if (s.craniotomy) {
            viewer::TrajectoryOverlay o;
            o.entry = s.craniotomy->centre;
            o.target = s.craniotomy->centre - s.craniotomy->normal * 60.0;
            o.craniotomyRadiusMm = s.craniotomy->radiusMm;
            scene->setTrajectories({o});
        }
        vtkCamera* cam = renderer->GetActiveCamera();
        const glm::dvec3 ref = std::abs(s.outward.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
        const glm::dvec3 eye = s.entry + glm::normalize(s.outward * 1.0 + glm::normalize(glm::cross(s.outward, glm::cross(ref, s.outward))) * 0.45) * 170.0;
        cam->SetFocalPoint(s.entry.x, s.entry.y, s.entry.z);
        cam->SetPosition(eye.x, eye.y, eye.z);
        cam->SetViewUp(ref.x, ref.y, ref.z);
        cam->SetViewAngle(30);
        renderer->ResetCameraClippingRange();
        scene->setDrill(burr, toolMatrix({s.entry + s.outward * 10.0, s.outward}));
    }
    void render() {
        renderer->ResetCameraClippingRange();
        window->Render();
    }
};

} // namespace

int runSimReplay(const ReplayOptions& o) {
    const auto burrs = viewer::standardBurrs();
    if (o.burr >= burrs.size()) throw Error("--burr " + std::to_string(o.burr) + ": there are " + std::to_string(burrs.size()) + " burrs");
    CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    if (!s.note.empty()) std::fprintf(stderr, "sim replay: %s\n", s.note.c_str());
    const drill::Trajectory traj = drill::readTrajectoryCsv(o.trajectory);
    drill::BoneField bone(s.ct);
    drill::DrillSimulator sim(bone);
    configureSimulator(sim, s, burrs[o.burr]);
    std::unique_ptr<SkullView> view;
    Image work = s.ct;
    if (!o.frames.empty()) {
        if (!viewer::haveDisplay()) throw Error("sim replay --frames needs an X display for OpenGL (run under xvfb-run -a)");
        fs::create_directories(o.frames);
        view = std::make_unique<SkullView>(work, s, o.frameSize, burrs[o.burr]);
    }
    double nextFrame = 0;
    int frame = 0;
    // The brain: once the flap is lifted its FEM runs inside the ticks (deterministic), and the
    // frames show it through the opening, drawn by the tetrahedral ray caster.
    std::unique_ptr<brainsim::BrainSync> brain;
    std::unique_ptr<viewer::BrainLayer> brainLayer;
    std::optional<Image> mri;
    const bool caseHasBrain = fs::exists(fs::path(o.caseDir) / "brain.vtu");
    if (o.brain && !caseHasBrain) std::fprintf(stderr, "sim replay: the case has no brain model: the brain stays still\n");
    auto onFlap = [&](const drill::FlapResult& f) {
        if (!f.lifted || brain || !o.brain || !caseHasBrain) return;
        brainsim::BrainParams bp;
        bp.regionRadiusMm = o.femRadiusMm;
        bp.preferGpu = o.gpu;
        const TetMesh mesh = brain::readVtu((fs::path(o.caseDir) / "brain.vtu").string());
        brain = std::make_unique<brainsim::BrainSync>(makeBrainSimulator(mesh, s, bp));
        sim.setBrain(brain.get());
        std::printf("brain: FEM on %d of %d elements (within %.0f mm of the opening), %s, time step %.3g ms\n",
                    brain->simulator().dynamicElements(), brain->simulator().brainElements(), o.femRadiusMm,
                    brain->simulator().solver().backendName(), brain->simulator().timeStep() * 1e3);
        if (view) {
            if (!mri) mri = PatientCase::open(o.caseDir).mri();
            brainLayer = std::make_unique<viewer::BrainLayer>();
            brainLayer->setBrain(mesh, *mri);
            brainLayer->attach(view->renderer);
        }
    };
    auto shoot = [&](double t, const drill::ToolPose& proxy) {
        const drill::VoxelBox box = bone.takeChanged();
        if (!box.empty()) {
            bone.writeInto(work, s.ct, box);
            view->scene->updateVoxels(work, box.lo, box.hi);
        }
        if (brainLayer && brain) {
            std::vector<glm::vec3> pos;
            brain->simulator().positions(pos);
            brainLayer->setPositions(pos);
        }
        view->scene->setDrill(burrs[o.burr], toolMatrix(proxy));
        view->render();
        char name[64];
        std::snprintf(name, sizeof name, "frame_%03d_%06.2fs.png", frame++, t);
        viewer::writePng(viewer::capture(view->window), (fs::path(o.frames) / name).string());
    };
    if (view) shoot(0.0, sim.proxy());
    std::vector<drill::FlapResult> flaps;
    drill::SessionReport r = drill::replaySession(sim, traj, 1000.0, s.craniotomy.has_value(), burrs[o.burr].name,
                                                  [&](double t, const drill::TickResult& tick) {
                                                      if (view && t + 1e-9 >= nextFrame + o.frameEvery) {
                                                          nextFrame += o.frameEvery;
                                                          if (t + 1e-9 < o.frameStart) return;
                                                          shoot(t, tick.proxy);
                                                      }
                                                  },
                                                  &flaps, onFlap);
    for (const drill::FlapResult& f : flaps) std::printf("lift flap: %s\n", f.message.c_str());
    if (!s.note.empty()) r.warnings = s.note + "; " + r.warnings;
    if (view) shoot(traj.duration(), sim.proxy());
    if (brainLayer) brainLayer->detach();
    if (!o.saveCt.empty()) {
        const drill::VoxelBox box = bone.takeChanged();
        if (!box.empty()) bone.writeInto(work, s.ct, box);
        writeImage(work, o.saveCt);
        std::printf("wrote the drilled CT to %s\n", o.saveCt.c_str());
    }
    if (!o.report.empty()) writeTextAtomically(o.report, r.toJson());
    std::printf("%s", r.text().c_str());
    return 0;
}

int runSimDemoTrajectory(const DemoTrajectoryOptions& o) {
    const CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    if (!s.note.empty()) std::fprintf(stderr, "sim demo-trajectory: %s\n", s.note.c_str());
    drill::Trajectory t;
    if (o.flap) {
        const auto burrs = viewer::standardBurrs();
        if (o.burr >= burrs.size()) throw Error("--burr " + std::to_string(o.burr) + ": there are " + std::to_string(burrs.size()) + " burrs");
        const double thick = skullThicknessMm(s);
        if (thick <= 0) throw Error("sim demo-trajectory --flap: no bone under the entry to cut through");
        // The burr's outer edge runs on the outline. Around it the cut goes as deep as the skull's
        // inner surface under each point of the circle (the head curves away from the entry's
        // plane, and its thickness varies) and 1.5 mm more (the proxy lags the hand while it cuts).
        const double radius = std::max(2.0, s.flap.radiusMm - 0.5 * burrs[o.burr].diameterMm);
        glm::dvec3 u, v;
        drill::circleFrame(s.outward, u, v);
        std::vector<double> depth(72);
        for (std::size_t i = 0; i < depth.size(); ++i) {
            const double th = 2.0 * M_PI * double(i) / double(depth.size());
            const glm::dvec3 p0 = s.entry + (u * std::cos(th) + v * std::sin(th)) * radius;
            double inner = thick; // where the bone ends below p0 (mm along −normal from the entry's plane)
            bool inBone = false;
            double soft = 0;
            for (double d = -15.0; d < 40.0; d += 0.1) {
                const bool b = s.ct.samplePatient(p0 - s.outward * d, -1000.0) >= 400.0;
                if (b) {
                    inBone = true;
                    inner = d;
                    soft = 0;
                } else if (inBone && (soft += 0.1) >= 2.0) {
                    break;
                }
            }
            depth[i] = inner + 1.5;
        }
        auto depthAt = [&depth](double th) {
            const double x = std::fmod(th / (2.0 * M_PI) + 1.0, 1.0) * double(depth.size());
            const std::size_t i = std::size_t(x) % depth.size(), j = (i + 1) % depth.size();
            const double f = x - std::floor(x);
            return depth[i] * (1 - f) + depth[j] * f;
        };
        t = drill::makeFlapTrajectory(s.entry, s.outward, radius, depthAt, o.seconds);
        const auto [lo, hi] = std::minmax_element(depth.begin(), depth.end());
        std::printf("skull %.1f mm thick under the entry: cutting a %.1f mm circle %.1f to %.1f mm deep (following the "
                    "skull) in 5 turns and 3 cleaning rounds, then lifting the flap\n", thick, radius, *lo, *hi);
        if (o.touch) {
            const auto surf = brainSurfaceUnderFlap(s);
            if (!surf) throw Error("sim demo-trajectory --touch: the case has no brain mask under the flap (build its brain model)");
            // Through the opening to the brain, press 6 mm in over 2 s, hold, let go.
            const glm::dquat q = drill::orientationOf(s.outward);
            double tt = t.samples.back().t;
            auto key = [&](double dtS, const glm::dvec3& tip) {
                tt += dtS;
                drill::TrajectorySample k;
                k.t = tt;
                k.tip = tip;
                k.orientation = q;
                t.samples.push_back(k);
            };
            key(0.5, t.samples.back().tip);
            key(1.5, *surf + s.outward * 5.0);
            key(1.0, *surf + s.outward * 0.5);
            key(2.0, *surf - s.outward * 6.0);
            key(1.0, *surf - s.outward * 6.0);
            key(1.5, *surf + s.outward * 8.0);
            key(0.5, *surf + s.outward * 8.0);
            std::printf("then pressing the brain (surface %.1f mm under the flap's centre) 6 mm deep and letting go\n",
                        glm::length(*surf - s.flap.centre));
        }
    } else {
        // Press 3 mm into the bone where the outline runs, half the craniotomy's radius.
        t = drill::makeCraniotomyTrajectory(s.entry, s.outward, 0.5 * s.flap.radiusMm, 3.0, o.seconds, 1000.0, 1);
    }
    drill::writeTrajectoryCsv(t, o.out);
    std::printf("wrote %zu samples (%.1f s) to %s\n", t.samples.size(), t.duration(), o.out.c_str());
    return 0;
}

int runHapticsBench(const HapticsBenchOptions& o) {
    CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    const auto burrs = viewer::standardBurrs();
    drill::BoneField bone(s.ct);
    drill::DrillSimulator sim(bone);
    configureSimulator(sim, s, burrs[3]);
    const double radius = 0.5 * s.flap.radiusMm;
    drill::Trajectory traj = drill::makeCraniotomyTrajectory(s.entry, s.outward, radius, 3.0, o.seconds, 1000.0, 1);
    sim.reset(traj.samples.front().pose());
    devices::ScriptedDevice dev(std::move(traj));
    haptics::HapticLoop loop(sim, dev);
    loop.setDuration(o.seconds);
    loop.setPinCore(o.pin);
    std::unique_ptr<SkullView> view;
    Image work = s.ct;
    bool keptOff = false;
    if (o.render) {
        if (!viewer::haveDisplay()) throw Error("bench haptics renders meanwhile: it needs an X display (xvfb-run -a), or pass --no-render");
        // Software OpenGL takes every core it is given; leave one to the haptic thread.
        if (!std::getenv("LP_NUM_THREADS")) setenv("LP_NUM_THREADS", "1", 1);
        // And keep this thread and the renderer's off the core the haptic loop takes.
        keptOff = o.pin && haptics::keepOffHapticCore();
        view = std::make_unique<SkullView>(work, s, o.size, burrs[3], 2.0);
        view->render();
    }
    std::printf("Haptics benchmark: a %.0f s scripted craniotomy on the case's CT (%s), 1 kHz loop, %s\n", o.seconds,
                burrs[3].name.c_str(), o.render ? "rendering the skull meanwhile" : "no rendering");
    const auto t0 = std::chrono::steady_clock::now();
    loop.start();
    int frames = 0;
    long long applied = 0;
    std::vector<double> frameMs;
    while (loop.running()) {
        if (!view) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            continue;
        }
        // Apply the bone changes the haptic thread handed over, then draw.
        drill::BoneField::Delta d;
        drill::VoxelBox box;
        while (loop.boneChanges().pop(d)) {
            bone.writeDelta(work, s.ct, d, box);
            ++applied;
        }
        if (!box.empty()) view->scene->updateVoxels(work, box.lo, box.hi);
        haptics::HapticSnapshot snap;
        if (loop.latest(snap)) view->scene->setDrill(burrs[3], toolMatrix(snap.tick.proxy));
        const auto f0 = std::chrono::steady_clock::now();
        view->render();
        view->window->WaitForCompletion();
        frameMs.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - f0).count());
        ++frames;
    }
    loop.stop();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const haptics::HapticTiming& tm = loop.timing();
    const double p50 = drill::percentile(tm.periodUs, 50), p99 = drill::percentile(tm.periodUs, 99),
                 pmax = drill::percentile(tm.periodUs, 100);
    const double c50 = drill::percentile(tm.costUs, 50), c99 = drill::percentile(tm.costUs, 99),
                 cmax = drill::percentile(tm.costUs, 100);
    double meanPeriod = 0;
    for (float p : tm.periodUs) meanPeriod += p;
    meanPeriod = tm.periodUs.empty() ? 0.0 : meanPeriod / double(tm.periodUs.size());
    const double rate = meanPeriod > 0 ? 1e6 / meanPeriod : 0.0;
    std::printf("ticks %zu, %.1f Hz sustained (mean period), %.2f s wall with start-up and the last frame; %s priority\n",
                tm.costUs.size(), rate, wall, loop.realtime() ? "real-time SCHED_FIFO" : "normal");
    if (std::getenv("LP_NUM_THREADS")) std::printf("(software OpenGL limited to %s thread(s))\n", std::getenv("LP_NUM_THREADS"));
    std::printf("haptic thread %s the last core; renderer %s\n", loop.pinned() ? "pinned to" : "not pinned to",
                keptOff ? "kept off it" : "free to use every core");
    std::printf("period us: p50 %.1f, p99 %.1f, max %.1f\n", p50, p99, pmax);
    std::printf("tick cost us (collision + removal): p50 %.1f, p99 %.1f, max %.1f; headroom at p99 %.1fx\n", c50, c99, cmax,
                1000.0 / std::max(1e-3, c99));
    std::printf("bone removed %.0f mm3; contact ticks %lld; render frames %d (%.1f FPS, median %.0f ms); voxel changes handed over %lld, dropped %lld\n",
                sim.stats().removedMm3, sim.stats().contactTicks, frames, frames / wall,
                frameMs.empty() ? 0.0 : drill::percentile(std::vector<float>(frameMs.begin(), frameMs.end()), 50),
                applied, loop.droppedDeltas());
    std::printf("haptics: %.0f Hz, p99 period %.3f ms, p99 tick cost %.3f ms (%.1fx headroom)\n", rate, p99 / 1000.0,
                c99 / 1000.0, 1000.0 / std::max(1e-3, c99));
    return 0;
}

} // namespace trephine::app

namespace trephine::app {

int runIntegratedBench(const IntegratedBenchOptions& oIn) {
    IntegratedBenchOptions o = oIn;
    if (o.quick) {
        o.width = 640;
        o.height = 360;
        o.seconds = 1.5;
    }
    if (!viewer::haveDisplay()) throw Error("bench integrated needs an X display for OpenGL (run under xvfb-run -a)");
    const auto burrs = viewer::standardBurrs();
    const CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    const auto surf = brainSurfaceUnderFlap(s);
    if (!surf) throw Error(o.caseDir + ": no brain mask under the flap (build the case's brain model)");
    // 1. The craniotomy, drilled by replaying the demo cut (as `sim demo-trajectory --flap`).
    const fs::path tmp = fs::temp_directory_path() / ("trephine-bench-integrated-" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    DemoTrajectoryOptions d;
    d.caseDir = o.caseDir;
    d.planPath = o.planPath;
    d.out = (tmp / "flap.csv").string();
    d.flap = true;
    runSimDemoTrajectory(d);
    drill::BoneField bone(s.ct);
    drill::DrillSimulator sim(bone);
    configureSimulator(sim, s, burrs[3]);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<drill::FlapResult> flaps;
    const drill::SessionReport rep = drill::replaySession(sim, drill::readTrajectoryCsv(d.out), 1000.0, s.craniotomy.has_value(), burrs[3].name, {}, &flaps);
    fs::remove_all(tmp);
    std::printf("craniotomy replayed in %.1f s: %.0f mm³ removed, flap %s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), rep.boneRemovedMm3,
                rep.flapLifted ? "lifted" : "NOT lifted (the brain stays hidden)");
    Image work = s.ct;
    bone.writeInto(work, s.ct, drill::VoxelBox{glm::ivec3(0), s.ct.geometry().dims - 1});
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
    scene.setDrill(burrs[3], toolMatrix({*surf + out * 8.0, out}));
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
    const double skullMs = timeFrames(o.seconds);
    // The scene for the core parts: the skull's depth as ray t, the camera, the brain and MRI.
    bench::BrainBenchScene bs;
    bs.brain = brain::readVtu((fs::path(o.caseDir) / "brain.vtu").string());
    const Image mri = PatientCase::open(o.caseDir).mri();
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
    // Skull + the brain through the opening, composited (the session's frame).
    viewer::BrainLayer layer;
    layer.setBrain(bs.brain, mri);
    layer.attach(renderer);
    const double bothMs = timeFrames(o.seconds);
    viewer::writePng(viewer::capture(window), "bench_integrated_frame.png");
    layer.detach();
    std::printf("\n# Integrated simulator at %dx%d: skull (refined isosurface, VTK) %.0f ms/frame (%.2f FPS); "
                "skull + brain (tetrahedral ray caster, %s) %.0f ms/frame (%.2f FPS); frame in bench_integrated_frame.png\n",
                o.width, o.height, skullMs, 1e3 / skullMs, layer.backendName(), bothMs, 1e3 / bothMs);
    if (!o.exportDir.empty()) {
        fs::create_directories(o.exportDir);
        bench::saveBrainBenchScene(bs, o.exportDir);
        std::printf("scene for bench_integrated_core written to %s\n", o.exportDir.c_str());
    }
    bench::IntegratedCoreOptions co;
    co.seconds = o.seconds;
    co.femRadius = o.femRadiusMm;
    if (o.quick) co.radii = {35.0, 0.0};
    std::ostringstream table;
    bench::runIntegratedCore(bs, co, table);
    std::printf("%s", table.str().c_str());
    return 0;
}

} // namespace trephine::app
