// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/simulation.h"
#include "app/skull_view.h"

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

plan::Bounds caseBounds(const PatientCase& c) {
    const auto [lo, hi] = c.ct().geometry().patientBounds();
    plan::Bounds b;
    b.lo = lo - glm::dvec3(1.0);
    b.hi = hi + glm::dvec3(1.0);
    return b;
}

CraniotomySetup makeCraniotomySetup(const Image& ct, const std::string& caseDir, const plan::Trajectory* t, bool hadPlan,
                                    session::SliceReconstruction slices) {
    std::optional<Image> brainMask, cavity;
    if (!caseDir.empty()) {
        const PatientCase c = PatientCase::open(caseDir);
        if (c.hasBrainModel()) {
            brainMask = readImage(c.brainMaskCtPath()).image;
            cavity = readImage(c.cavityPath()).image;
        }
    }
    std::optional<session::PlannedTrajectory> planned;
    if (t && t->complete() && t->lengthMm() > 0) planned = session::PlannedTrajectory{*t->entry, *t->target, t->craniotomyRadiusMm};
    try {
        session::RefinedImages r = session::refineCaseImages(ct, std::move(brainMask), std::move(cavity), slices);
        CraniotomySetup s = session::makeCraniotomySetup(std::move(r.ct), std::move(r.brainMask), std::move(r.cavity), planned, hadPlan, caseDir);
        s.scanned = ct.geometry();
        s.sliceFactor = r.factor;
        s.reconstruction = r.factor > 1 ? slices : session::SliceReconstruction::AsScanned;
        return s;
    } catch (const Error& e) {
        throw Error(caseDir + ": " + e.what());
    }
}

CraniotomySetup loadCraniotomySetup(const std::string& caseDir, const std::string& planPath, session::SliceReconstruction slices) {
    const PatientCase c = PatientCase::open(caseDir);
    std::string path = planPath;
    if (path.empty() && fs::exists(c.planPath())) path = c.planPath();
    const plan::Trajectory* t = nullptr;
    plan::Plan p;
    if (!path.empty()) {
        p = plan::loadPlan(path, caseBounds(c));
        t = p.current();
        if (!t || !t->complete())
            for (const plan::Trajectory& x : p.trajectories)
                if (x.complete()) t = &x;
    }
    return makeCraniotomySetup(c.ct(), caseDir, t, !path.empty(), slices);
}

session::BrainLoader caseBrainLoader(const std::string& caseDir) {
    if (caseDir.empty() || !PatientCase::open(caseDir).hasBrainModel()) return {};
    return [caseDir] {
        const PatientCase c = PatientCase::open(caseDir);
        session::BrainModel m;
        m.mesh = brain::readVtu(c.brainMeshPath());
        if (c.hasMri()) m.mri = c.mri();
        return m;
    };
}

std::unique_ptr<session::SimulationSession> makeCaseSession(const CraniotomySetup& s, const session::SessionOptions& o) {
    return std::make_unique<session::SimulationSession>(s, o, o.brain ? caseBrainLoader(s.caseDir) : session::BrainLoader{});
}

int runSimReplay(const ReplayOptions& o) {
    const drill::BurrSpec& burr = drill::standardBurr(o.burr);
    CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath, o.slices);
    if (!s.note.empty()) std::fprintf(stderr, "sim replay: %s\n", s.note.c_str());
    if (const std::string n = s.reconstructionNote(); !n.empty()) std::printf("sim replay: the CT's %s\n", n.c_str());
    // A recording cut short (a session killed mid-write, its journal) replays to its last whole line.
    drill::RecordingEnd end;
    const drill::Trajectory traj = drill::readRecordingCsv(o.trajectory, end);
    if (end.truncated)
        std::printf("sim replay: %s was cut short: it ends at %.3f s (the partial last line '%s' is left out)\n", o.trajectory.c_str(),
                    end.endsAtS, end.droppedText.c_str());
    session::SessionOptions so;
    so.burr = o.burr;
    so.brain = o.brain;
    so.brainParams.regionRadiusMm = o.femRadiusMm;
    so.brainParams.preferGpu = o.gpu;
    so.log = [](const std::string& m) { std::printf("brain: %s\n", m.c_str()); };
    const auto session = makeCaseSession(s, so);
    if (o.brain && !session->hasBrainModel()) std::fprintf(stderr, "sim replay: the case has no brain model: the brain stays still\n");
    // Frames: the drilled skull, and once the flap is off the brain through the opening, drawn
    // by the tetrahedral ray caster from the FEM's positions.
    std::unique_ptr<SkullView> view;
    if (!o.frames.empty()) {
        if (!viewer::haveOffscreenGL()) throw Error("sim replay --frames: " + viewer::noOffscreenGLReason());
        fs::create_directories(o.frames);
        view = std::make_unique<SkullView>(session->drilledCt(), s, o.frameSize, burr);
    }
    std::unique_ptr<viewer::BrainLayer> brainLayer;
    double nextFrame = 0;
    int frame = 0;
    auto shoot = [&](double t, const drill::ToolPose& proxy) {
        const drill::VoxelBox box = session->takeBoneChanges();
        if (!box.empty()) view->scene->updateVoxels(session->drilledCt(), box.lo, box.hi);
        if (session->brainActive()) {
            if (!brainLayer && session->brainModel()->mri) {
                brainLayer = std::make_unique<viewer::BrainLayer>();
                brainLayer->setBrain(session->brainModel()->mesh, *session->brainModel()->mri);
                brainLayer->attach(view->renderer);
            }
            if (brainLayer) brainLayer->setPositions(session->brainPositionsNow());
        }
        view->scene->setDrill(burr, toolMatrix(proxy));
        view->render();
        char name[64];
        std::snprintf(name, sizeof name, "frame_%03d_%06.2fs.png", frame++, t);
        viewer::writePng(viewer::capture(view->window), (fs::path(o.frames) / name).string());
    };
    if (view) shoot(0.0, session->drill().proxy());
    std::vector<drill::FlapResult> flaps;
    drill::SessionReport r = session->replay(traj,
                                             [&](double t, const drill::TickResult& tick) {
                                                 if (view && t + 1e-9 >= nextFrame + o.frameEvery) {
                                                     nextFrame += o.frameEvery;
                                                     if (t + 1e-9 < o.frameStart) return;
                                                     shoot(t, tick.proxy);
                                                 }
                                             },
                                             &flaps);
    for (const drill::FlapResult& f : flaps) std::printf("lift flap: %s\n", f.message.c_str());
    if (view) shoot(traj.duration(), session->drill().proxy());
    if (brainLayer) brainLayer->detach();
    if (!o.saveCt.empty()) {
        session->takeBoneChanges();
        writeImage(session->drilledCt(), o.saveCt);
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
        std::string summary;
        try {
            t = session::flapTrajectory(s, drill::standardBurr(o.burr), o.seconds, o.touch, &summary);
        } catch (const Error& e) {
            throw Error(std::string("sim demo-trajectory ") + (o.touch ? "--flap --touch" : "--flap") + ": " + e.what());
        }
        std::printf("%s", summary.c_str());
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
    session::SessionOptions so;
    so.brain = false; // drilling only: no FEM while drilling
    so.durationS = o.seconds;
    so.pinHapticCore = o.pin;
    session::SimulationSession ses(s, so);
    const drill::BurrSpec& burr = ses.burr();
    const double radius = 0.5 * s.flap.radiusMm;
    devices::ScriptedDevice dev(drill::makeCraniotomyTrajectory(s.entry, s.outward, radius, 3.0, o.seconds, 1000.0, 1));
    std::unique_ptr<SkullView> view;
    bool keptOff = false;
    if (o.render) {
        if (!viewer::haveOffscreenGL()) throw Error("bench haptics renders meanwhile (or pass --no-render): " + viewer::noOffscreenGLReason());
        // Software OpenGL takes every core it is given; leave one to the haptic thread.
        if (!std::getenv("LP_NUM_THREADS")) setenv("LP_NUM_THREADS", "1", 1);
        // And keep this thread and the renderer's off the core the haptic loop takes.
        keptOff = o.pin && haptics::keepOffHapticCore();
        view = std::make_unique<SkullView>(ses.drilledCt(), s, o.size, burr, 2.0);
        view->render();
    }
    std::printf("Haptics benchmark: a %.0f s scripted craniotomy on the case's CT (%s), 1 kHz loop, %s\n", o.seconds,
                burr.name.c_str(), o.render ? "rendering the skull meanwhile" : "no rendering");
    const auto t0 = std::chrono::steady_clock::now();
    ses.start(dev, std::nullopt, dev.trajectory().samples.front().pose());
    int frames = 0;
    long long applied = 0;
    std::vector<double> frameMs;
    while (ses.running()) {
        if (!view) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            continue;
        }
        // Apply the bone changes the haptic thread handed over, then draw.
        const session::SessionUpdate u = ses.update();
        applied += u.boneDeltas;
        if (!u.bone.empty()) view->scene->updateVoxels(ses.drilledCt(), u.bone.lo, u.bone.hi);
        if (u.tick) view->scene->setDrill(burr, toolMatrix(u.tick->tick.proxy));
        const auto f0 = std::chrono::steady_clock::now();
        view->render();
        view->window->WaitForCompletion();
        frameMs.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - f0).count());
        ++frames;
    }
    ses.stop();
    haptics::HapticLoop& loop = *ses.loop();
    const drill::DrillSimulator& sim = ses.drill();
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
namespace {
/// Resident memory of this process (MB) from /proc/self/statm.
double residentMb() {
    std::FILE* f = std::fopen("/proc/self/statm", "r");
    if (!f) return 0.0;
    long pages = 0, resident = 0;
    const int n = std::fscanf(f, "%ld %ld", &pages, &resident);
    std::fclose(f);
    return n == 2 ? double(resident) * double(sysconf(_SC_PAGESIZE)) / 1e6 : 0.0;
}

/// The tool from `a` to `b` with the drill off: up `liftMm` along `out`, across, down (a hand
/// moving between tasks, never through bone).
void appendMove(drill::Trajectory& t, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& out, const glm::dquat& q, double seconds) {
    const glm::dvec3 pts[4] = {a, a + out * 15.0, b + out * 15.0, b};
    const int per = std::max(2, int(seconds * 1000.0 / 3.0));
    double time = t.samples.empty() ? 0.0 : t.samples.back().t;
    for (int leg = 0; leg < 3; ++leg)
        for (int i = 1; i <= per; ++i) {
            drill::TrajectorySample s;
            time += 1e-3;
            s.t = time;
            s.tip = glm::mix(pts[leg], pts[leg + 1], double(i) / per);
            s.orientation = q;
            s.buttons = 0;
            t.samples.push_back(s);
        }
}

/// `seg`'s samples appended after `t`'s end, 1 ms on, keeping their spacing (a segment may be
/// keyframes seconds apart that the scripted device interpolates).
void appendSegment(drill::Trajectory& t, const std::vector<drill::TrajectorySample>& seg) {
    if (seg.empty()) return;
    const double shift = (t.samples.empty() ? 0.0 : t.samples.back().t + 1e-3) - seg.front().t;
    for (drill::TrajectorySample s : seg) {
        s.t += shift;
        t.samples.push_back(s);
    }
}

struct SoakRow {
    int minute = 0;
    double rssMb = 0, hapticHz = 0, periodP99Us = 0, costP99Us = 0, femRtf = -1, frameMs = 0, removedMm3 = 0;
    long long nonFinite = 0, guards = 0, rollbacks = 0, tightenings = 0, droppedDeltas = 0, journalDropped = 0;
    int frames = 0;
    std::string phase;
};

std::string soakSvg(const std::vector<SoakRow>& rows, const std::string& title) {
    // Four panels over minutes: resident memory, haptic rate, p99 period, FEM × real time.
    struct Panel {
        const char* name;
        std::function<double(const SoakRow&)> get;
    };
    const Panel panels[4] = {{"resident memory (MB)", [](const SoakRow& r) { return r.rssMb; }},
                             {"haptic rate (Hz)", [](const SoakRow& r) { return r.hapticHz; }},
                             {"p99 tick period (us)", [](const SoakRow& r) { return r.periodP99Us; }},
                             {"FEM x real time", [](const SoakRow& r) { return r.femRtf; }}};
    const int W = 900, H = 720, ph = 150, left = 80, right = 20, top = 40;
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n<text x='" << left << "' y='22' font-size='15'>" << title << "</text>\n";
    const double maxMin = rows.empty() ? 1.0 : std::max(1.0, double(rows.back().minute));
    for (int p = 0; p < 4; ++p) {
        const int y0 = top + p * (ph + 20);
        double lo = 1e30, hi = -1e30;
        for (const SoakRow& r : rows) {
            const double v = panels[p].get(r);
            if (v < 0) continue;
            lo = std::min(lo, v), hi = std::max(hi, v);
        }
        if (lo > hi) lo = 0, hi = 1;
        const double pad = std::max(1e-6, 0.1 * (hi - lo) + 1e-3 * std::abs(hi));
        lo -= pad, hi += pad;
        auto X = [&](double m) { return left + (W - left - right) * (m / maxMin); };
        auto Y = [&](double v) { return y0 + ph - ph * (v - lo) / (hi - lo); };
        s << "<rect x='" << left << "' y='" << y0 << "' width='" << (W - left - right) << "' height='" << ph
          << "' fill='none' stroke='#999'/>\n<text x='" << left + 6 << "' y='" << y0 + 14 << "'>" << panels[p].name << "</text>\n";
        char b[64];
        for (double v : {lo + pad, hi - pad}) {
            std::snprintf(b, sizeof b, "%.4g", v);
            s << "<text x='" << left - 6 << "' y='" << Y(v) + 4 << "' text-anchor='end'>" << b << "</text>\n";
        }
        s << "<polyline fill='none' stroke='#1565c0' stroke-width='1.5' points='";
        for (const SoakRow& r : rows) {
            const double v = panels[p].get(r);
            if (v >= 0) s << X(r.minute) << "," << Y(v) << " ";
        }
        s << "'/>\n";
    }
    s << "<text x='" << (W / 2) << "' y='" << (H - 8) << "' text-anchor='middle'>minutes</text>\n</svg>\n";
    return s.str();
}
} // namespace

int runSoakBench(const SoakBenchOptions& o) {
    using clock = std::chrono::steady_clock;
    CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    const drill::BurrSpec& burr = drill::standardBurr(drill::kDefaultBurr);
    // The script: the whole craniotomy with a press on the brain, then laps along the groove
    // and presses in turn, with the hand moving between them, until the time is up.
    const drill::Trajectory cut = session::flapTrajectory(s, burr, 20.0, false);
    const drill::Trajectory whole = session::flapTrajectory(s, burr, 20.0, true);
    const std::vector<drill::TrajectorySample> touch(whole.samples.begin() + std::ptrdiff_t(cut.samples.size()), whole.samples.end());
    const std::size_t n = cut.samples.size();
    const std::vector<drill::TrajectorySample> lap(cut.samples.begin() + std::ptrdiff_t(n * 45 / 100), cut.samples.begin() + std::ptrdiff_t(n * 60 / 100));
    if (touch.size() < 5 || lap.size() < 100) throw Error("bench soak: the case's craniotomy gives no brain press or no lap to repeat");
    drill::Trajectory script = whole;
    const glm::dquat q = cut.samples.front().orientation;
    int cycles = 0;
    while (script.duration() < 60.0 * o.minutes + 5.0) {
        appendMove(script, script.samples.back().tip, lap.front().tip, s.outward, q, 1.5);
        appendSegment(script, lap);
        appendMove(script, script.samples.back().tip, touch.front().tip, s.outward, q, 1.5);
        appendSegment(script, touch);
        ++cycles;
    }
    session::SessionOptions so;
    so.durationS = 60.0 * o.minutes;
    so.brainParams.regionRadiusMm = o.femRadiusMm;
    // The recording to a journal file, as the GUI keeps it (in memory it would grow 4 MB a minute).
    const std::string journal = (std::filesystem::temp_directory_path() / ("trephine-soak-" + std::to_string(::getpid()) + ".csv")).string();
    so.journalPath = journal;
    const auto ses = makeCaseSession(s, so);
    devices::ScriptedDevice dev(script);
    std::unique_ptr<SkullView> view;
    if (o.render) {
        if (!viewer::haveOffscreenGL()) throw Error("bench soak renders meanwhile (or pass --no-render): " + viewer::noOffscreenGLReason());
        if (!std::getenv("LP_NUM_THREADS")) setenv("LP_NUM_THREADS", "1", 1);
        view = std::make_unique<SkullView>(ses->drilledCt(), s, o.size, burr, 2.0);
        view->render();
    }
    std::printf("Soak: %.0f min in real time on %s: the craniotomy (cut %.0f s, flap, a press on the brain), then %d laps and presses in turn; "
                "FEM region %.0f mm; %s\n",
                o.minutes, o.caseDir.c_str(), cut.duration(), cycles, o.femRadiusMm, o.render ? "the skull rendered meanwhile" : "no rendering");
    std::printf("| min | phase | RSS MB | haptic Hz | p99 period us | p99 tick cost us | FEM x RT | frame ms (median) | frames | bone removed mm3 | non-finite | guards | rollbacks | dropped |\n"
                "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    std::fflush(stdout);
    std::vector<SoakRow> rows;
    const auto t0 = clock::now();
    ses->start(dev, std::nullopt, script.samples.front().pose());
    haptics::TickHistogram lastPeriod, lastCost;
    long long lastTicks = 0, nonFinite = 0;
    double lastSim = 0.0;
    auto minuteStart = clock::now();
    std::vector<float> frameMs;
    double removed = 0.0;
    while (ses->running()) {
        const session::SessionUpdate u = ses->update();
        if (u.tick) removed = u.tick->removedMm3;
        if (u.flap) {
            std::printf("  at %.1f s: %s\n", ses->loop()->sessionTime(), u.flap->lifted ? "the flap is lifted" : "the flap does not come away yet");
            std::fflush(stdout);
        }
        if (u.brainOpened) {
            std::printf("  at %.1f s: %s\n", ses->loop()->sessionTime(), ses->brainMessage().c_str());
            std::fflush(stdout);
        }
        if (u.brainMoved)
            for (const glm::vec3& p : ses->brainPositions())
                if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) ++nonFinite;
        if (view) {
            if (!u.bone.empty()) view->scene->updateVoxels(ses->drilledCt(), u.bone.lo, u.bone.hi);
            if (u.tick) view->scene->setDrill(burr, toolMatrix(u.tick->tick.proxy));
            const auto f0 = clock::now();
            view->render();
            view->window->WaitForCompletion();
            frameMs.push_back(float(std::chrono::duration<double, std::milli>(clock::now() - f0).count()));
        } else
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        const auto now = clock::now();
        const double since = std::chrono::duration<double>(now - minuteStart).count();
        if (since >= 60.0 || !ses->running()) {
            haptics::HapticLoop& loop = *ses->loop();
            const haptics::TickHistogram per = loop.periodHistogram(), cost = loop.costHistogram();
            const long long ticks = loop.ticks();
            SoakRow r;
            r.minute = int(rows.size()) + 1;
            r.rssMb = residentMb();
            r.hapticHz = double(ticks - lastTicks) / since;
            r.periodP99Us = per.minus(lastPeriod).quantileUs(0.99);
            r.costP99Us = cost.minus(lastCost).quantileUs(0.99);
            if (brainsim::BrainThread* bt = ses->brainThread()) {
                r.femRtf = (bt->simulatedTime() - lastSim) / since;
                lastSim = bt->simulatedTime();
                r.guards = bt->guards();
                r.rollbacks = bt->guardRollbacks();
                r.tightenings = bt->guardTightenings();
            }
            r.frames = int(frameMs.size());
            r.frameMs = frameMs.empty() ? 0.0 : drill::percentile(frameMs, 50);
            r.removedMm3 = removed;
            r.nonFinite = nonFinite;
            r.droppedDeltas = loop.droppedDeltas();
            r.journalDropped = ses->journal() ? ses->journal()->dropped() : 0;
            r.phase = ses->brainActive() ? "brain open" : "drilling";
            if (!ses->running() && since < 59.0) r.phase += " (last, partial)";
            char femCol[32];
            if (r.femRtf >= 0) std::snprintf(femCol, sizeof femCol, "%.2f", r.femRtf);
            else std::snprintf(femCol, sizeof femCol, "-");
            std::printf("| %d | %s | %.0f | %.1f | %.0f | %.0f | %s | %.0f | %d | %.0f | %lld | %lld | %lld | %lld |\n", r.minute, r.phase.c_str(),
                        r.rssMb, r.hapticHz, r.periodP99Us, r.costP99Us, femCol, r.frameMs, r.frames, r.removedMm3, r.nonFinite, r.guards,
                        r.rollbacks, r.droppedDeltas + r.journalDropped);
            std::fflush(stdout);
            rows.push_back(r);
            lastPeriod = per, lastCost = cost, lastTicks = ticks;
            minuteStart = now;
            frameMs.clear();
        }
    }
    ses->stop();
    const double wall = std::chrono::duration<double>(clock::now() - t0).count();
    std::error_code ec;
    std::filesystem::remove(journal, ec);
    // Growth after the first five minutes (the brain's FEM and the caches are built by then).
    double ref = 0, peak = 0, minHz = 1e9, maxHzDev = 0;
    long long worstRollbacks = 0;
    const int refMinute = std::min<int>(5, int(rows.size()));
    for (const SoakRow& r : rows) {
        if (r.minute == refMinute) ref = r.rssMb;
        if (r.minute >= refMinute) peak = std::max(peak, r.rssMb);
        if (r.minute < int(rows.size()) || rows.size() == 1) { // the last, partial minute is not a whole one
            minHz = std::min(minHz, r.hapticHz);
            maxHzDev = std::max(maxHzDev, std::abs(r.hapticHz - 1000.0) / 10.0);
        }
        worstRollbacks = std::max(worstRollbacks, r.rollbacks);
    }
    const double growth = ref > 0 ? 100.0 * (peak - ref) / ref : 0.0;
    std::printf("soak: %.1f min (%.0f s wall), memory growth after minute %d: %+.2f %% (%.0f -> %.0f MB peak), haptic rate %.1f Hz at worst "
                "(%.2f %% off 1 kHz), non-finite brain positions %lld, FEM guard rollbacks %lld, bone removed %.0f mm3\n",
                ses->report().durationS / 60.0, wall, refMinute, growth, ref, peak, minHz, maxHzDev, nonFinite, worstRollbacks, removed);
    if (!o.csv.empty()) {
        std::string t = "minute,phase,rss_mb,haptic_hz,period_p99_us,cost_p99_us,fem_rtf,frame_ms,frames,removed_mm3,non_finite,guards,rollbacks,tightenings,dropped\n";
        char line[320];
        for (const SoakRow& r : rows) {
            std::snprintf(line, sizeof line, "%d,%s,%.1f,%.2f,%.0f,%.0f,%.3f,%.1f,%d,%.1f,%lld,%lld,%lld,%lld,%lld\n", r.minute, r.phase.c_str(),
                          r.rssMb, r.hapticHz, r.periodP99Us, r.costP99Us, r.femRtf, r.frameMs, r.frames, r.removedMm3, r.nonFinite, r.guards,
                          r.rollbacks, r.tightenings, r.droppedDeltas + r.journalDropped);
            t += line;
        }
        writeTextAtomically(o.csv, t);
    }
    if (!o.svg.empty()) {
        // The last window is cut short where the session stopped: its rate is not a minute's.
        std::vector<SoakRow> whole = rows;
        if (whole.size() > 1 && whole.back().phase.find("partial") != std::string::npos) whole.pop_back();
        writeTextAtomically(o.svg, soakSvg(whole, "Soak: " + std::to_string(int(o.minutes)) + " min in real time, per minute"));
    }
    return nonFinite == 0 ? 0 : 1;
}

} // namespace trephine::app
