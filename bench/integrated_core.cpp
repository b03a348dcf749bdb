// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/integrated_core.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>
#include <tuple>

#include "app/session/simulation_session.h"
#include "simulation/brain/brain_sim.h"
#include "simulation/brain/region_choice.h"
#include "simulation/common/error.h"
#include "simulation/devices/input_device.h"
#include "simulation/drill/bone_field.h"
#include "simulation/drill/session.h"
#include "simulation/fem/tled.h"
#include "simulation/haptics/haptic_loop.h"

namespace trephine::bench {
namespace {

using clock_t_ = std::chrono::steady_clock;
double since(clock_t_::time_point t0) { return std::chrono::duration<double>(clock_t_::now() - t0).count(); }

template <class T> void writeVec(std::ofstream& f, const std::vector<T>& v) {
    const std::uint64_t n = v.size();
    f.write(reinterpret_cast<const char*>(&n), sizeof n);
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(n * sizeof(T)));
}
template <class T> void readVec(std::ifstream& f, std::vector<T>& v, const std::string& file) {
    std::uint64_t n = 0;
    f.read(reinterpret_cast<char*>(&n), sizeof n);
    if (!f || n > (std::uint64_t(1) << 32)) throw Error(file + ": truncated or not a Trephine bench scene");
    v.resize(std::size_t(n));
    f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(T)));
    if (!f) throw Error(file + ": truncated");
}

/// The scripted push: from 8 mm above the brain's surface to 6 mm into it over 1.5 s, held 1 s,
/// back over 1 s; repeated. Tool axis out of the head.
drill::Trajectory pushTrajectory(const BrainBenchScene& s, double seconds) {
    drill::Trajectory t;
    const glm::dquat q = drill::orientationOf(s.outward);
    double tt = 0;
    auto key = [&](double dt, double height) {
        tt += dt;
        drill::TrajectorySample k;
        k.t = tt;
        k.tip = s.surface + s.outward * height;
        k.orientation = q;
        t.samples.push_back(k);
    };
    key(0.0, 8.0);
    while (tt < seconds) {
        key(1.5, -6.0);
        key(1.0, -6.0);
        key(1.0, 8.0);
    }
    return t;
}

brainsim::BrainParams params(const IntegratedCoreOptions& o, double radius) {
    brainsim::BrainParams p;
    p.regionRadiusMm = radius;
    p.preferGpu = o.gpu;
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    p.threads = o.cpuThreads > 0 ? o.cpuThreads : int(hw <= 4 ? 1 : hw - 2);
    p.batchS = o.batchS;
    p.guardIntervalS = o.guardS;
    p.gpuAssembly = o.gpuAssembly;
    return p;
}

std::unique_ptr<tetray::Renderer> renderer(bool gpu) {
    if (gpu)
        if (auto r = tetray::makeCudaRenderer()) return r;
    return tetray::makeCpuRenderer();
}

struct Timing {
    double p50 = 0, p99 = 0, max = 0, rate = 0, costP99 = 0;
};
Timing timingOf(const haptics::HapticTiming& t) {
    Timing r;
    r.p50 = drill::percentile(t.periodUs, 50);
    r.p99 = drill::percentile(t.periodUs, 99);
    r.max = drill::percentile(t.periodUs, 100);
    r.rate = r.p50 > 0 ? 1e6 / r.p50 : 0;
    r.costP99 = drill::percentile(t.costUs, 99);
    return r;
}

} // namespace

void saveBrainBenchScene(const BrainBenchScene& s, const std::string& dir) {
    {
        std::ofstream f(dir + "/brain.bin", std::ios::binary);
        if (!f) throw Error(dir + "/brain.bin: cannot write");
        writeVec(f, s.brain.positions);
        writeVec(f, s.brain.volumeCoords);
        writeVec(f, s.brain.tets);
    }
    {
        std::ofstream f(dir + "/mri.bin", std::ios::binary);
        std::vector<std::uint8_t> v(s.mri.size());
        for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::uint8_t(std::clamp(std::lround(s.mri[i]), 0L, 255L));
        writeVec(f, v);
    }
    {
        std::ofstream f(dir + "/depth.bin", std::ios::binary);
        writeVec(f, s.opaqueDepth);
    }
    std::ofstream f(dir + "/scene.txt");
    f << std::setprecision(17) << s.mriDims.x << ' ' << s.mriDims.y << ' ' << s.mriDims.z << '\n'
      << s.eye.x << ' ' << s.eye.y << ' ' << s.eye.z << '\n'
      << s.focal.x << ' ' << s.focal.y << ' ' << s.focal.z << '\n'
      << s.up.x << ' ' << s.up.y << ' ' << s.up.z << '\n'
      << s.fovYDeg << ' ' << s.width << ' ' << s.height << '\n'
      << s.surface.x << ' ' << s.surface.y << ' ' << s.surface.z << '\n'
      << s.outward.x << ' ' << s.outward.y << ' ' << s.outward.z << '\n';
    if (!f) throw Error(dir + "/scene.txt: cannot write");
}

BrainBenchScene loadBrainBenchScene(const std::string& dir) {
    BrainBenchScene s;
    std::ifstream t(dir + "/scene.txt");
    t >> s.mriDims.x >> s.mriDims.y >> s.mriDims.z >> s.eye.x >> s.eye.y >> s.eye.z >> s.focal.x >> s.focal.y >> s.focal.z >> s.up.x >>
        s.up.y >> s.up.z >> s.fovYDeg >> s.width >> s.height >> s.surface.x >> s.surface.y >> s.surface.z >> s.outward.x >>
        s.outward.y >> s.outward.z;
    if (!t) throw Error(dir + "/scene.txt: missing or malformed (export it with 'trephine bench integrated --export DIR')");
    {
        std::ifstream f(dir + "/brain.bin", std::ios::binary);
        readVec(f, s.brain.positions, dir + "/brain.bin");
        readVec(f, s.brain.volumeCoords, dir + "/brain.bin");
        readVec(f, s.brain.tets, dir + "/brain.bin");
        s.brain.buildTopology();
    }
    {
        std::ifstream f(dir + "/mri.bin", std::ios::binary);
        std::vector<std::uint8_t> v;
        readVec(f, v, dir + "/mri.bin");
        s.mri.assign(v.begin(), v.end());
    }
    {
        std::ifstream f(dir + "/depth.bin", std::ios::binary);
        readVec(f, s.opaqueDepth, dir + "/depth.bin");
    }
    if (s.opaqueDepth.size() != std::size_t(s.width) * std::size_t(s.height)) throw Error(dir + "/depth.bin: not width × height");
    if (s.mri.size() != std::size_t(s.mriDims.x) * std::size_t(s.mriDims.y) * std::size_t(s.mriDims.z))
        throw Error(dir + "/mri.bin: does not match the dimensions in scene.txt");
    return s;
}

int runIntegratedCore(const BrainBenchScene& sceneIn, const IntegratedCoreOptions& o, std::ostream& out) {
    out << std::fixed;
    // The brain as a session holds it: renumbered for memory locality (SimulationSession does the
    // same to the case's mesh, so the FEM's buffer and the ray caster's mesh share the order).
    BrainBenchScene scene = sceneIn;
    std::vector<int> oldOfNew; // renumbered vertex → the file's
    scene.brain = reorderForLocality(sceneIn.brain, &oldOfNew);
    out << "# brain mesh renumbered for locality: mean tet index span " << std::setprecision(0) << meanTetIndexSpan(sceneIn.brain)
        << " in the file's order, " << meanTetIndexSpan(scene.brain) << " after\n" << std::setprecision(3);
    double autoRadius = o.femRadius;
    // ---- FEM alone: the same push on regions of growing radius, against the whole brain.
    out << "\n## FEM alone: a 3 mm tool pushed 6 mm into the brain over 0.6 s, held 0.4 s (1 s simulated, as fast as it runs); solver guards every " << o.guardS * 1e3 << " ms unless said; errors and force after a further " << o.settleS << " s held (untimed)\n"
        << "| region | dynamic tets | backend | time step ms | FEM steps/s | x real time | ms per 1 ms batch | session us/step | kernel us/step | overhead | near-tool error mm (max, rms) | force N | added mass % (static, dynamic) | guards (tightened, rolled back) |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    double worstOverhead = 0, fullUsPerStep = 0, fullKernelUs = 0;
    std::vector<double> radii = o.radii;
    std::sort(radii.begin(), radii.end(), [](double a, double b) { return (a <= 0) != (b <= 0) ? a <= 0 : a < b; }); // whole first
    std::vector<glm::vec3> reference;
    double fullMsPerBatch = 0, guardedMs = 0;
    // Each region with the session's guards; the session's region also guarded every batch.
    // (radius, guard interval, the mesh in the file's order)
    // (radius, guard interval, the mesh in the file's order, each batch's read-back waited for)
    std::vector<std::tuple<double, double, bool, bool>> rows;
    for (double r : radii) {
        rows.emplace_back(r, o.guardS, false, false);
        if (r <= 0) rows.emplace_back(r, o.guardS, true, false);
        if (r <= 0 && o.gpu && fem::cudaBackendAvailable()) rows.emplace_back(r, o.guardS, false, true); // the lag is a GPU's
        if (std::abs(r - o.femRadius) < 1e-9 && o.guardS > 0) rows.emplace_back(r, 0.0, false, false);
    }
    for (const auto& [r, guard, fileOrder, waitEach] : rows) {
        brainsim::BrainParams bp = params(o, r);
        bp.guardIntervalS = guard;
        if (waitEach) bp.forceOneBatchLate = false;
        brainsim::BrainSimulator sim(fileOrder ? sceneIn.brain : scene.brain, scene.surface, bp);
        const auto t0 = clock_t_::now();
        const int batches = 1000;
        for (int k = 0; k < batches; ++k) {
            const double depth = std::min(6.0, 6.0 * k / 600.0);
            sim.setTool({scene.surface + scene.outward * (3.0 - depth), 3.0, true});
            if (!sim.advance(1e-3)) {
                out << "FEM failed: " << sim.failure() << "\n";
                break;
            }
        }
        if (auto* fb = &sim.solver().backend()) fb->synchronize();
        const double wall = since(t0);
        const long long timedSteps = sim.status().steps;
        for (int k = 0; k < int(std::lround(o.settleS / 1e-3)) && sim.status().ok; ++k) sim.advance(1e-3); // held, untimed
        std::vector<glm::vec3> pos;
        sim.positions(pos);
        double err = 0, sq = 0;
        int near = 0;
        auto compare = [&] { // the nodes within 10 mm of the surface point under the tool
            for (std::size_t v = 0; v < pos.size(); ++v)
                if (glm::length(glm::dvec3(scene.brain.positions[v]) - scene.surface) < 10.0) {
                    const double d = double(glm::length(pos[v] - reference[v]));
                    err = std::max(err, d);
                    sq += d * d;
                    ++near;
                }
        };
        if (fileOrder) {
            // Back in the renumbered order to compare with the reference.
            std::vector<glm::vec3> p2(pos.size());
            for (std::size_t k = 0; k < oldOfNew.size(); ++k) p2[k] = pos[std::size_t(oldOfNew[k])];
            pos.swap(p2);
            compare();
        } else if (r <= 0 && guard == o.guardS && !waitEach) reference = pos;
        else if (!reference.empty()) compare();
        const double rms = near > 0 ? std::sqrt(sq / near) : 0.0;
        char massCol[64];
        std::snprintf(massCol, sizeof massCol, "%.2f, %.2f", 100.0 * sim.solver().model().addedMassFraction,
                      100.0 * sim.solver().dynamicAddedMassFraction());
        const double msPerBatch = 1e3 * wall / batches;
        if (r <= 0 && !fileOrder && !waitEach && guard == o.guardS) fullMsPerBatch = msPerBatch;
        const double sessionUs = 1e6 * wall / std::max(1.0, double(timedSteps));
        // The bare kernels on the same state: steps and nothing else (no contact, guards or
        // read-back), what the session's batch would cost if the host around it were free.
        fem::FemBackend& be = sim.solver().backend();
        const int kernelSteps = std::string(be.name()) == "cpu" ? 50 : 2000;
        be.synchronize();
        const auto k0 = clock_t_::now();
        be.step(kernelSteps, fem::stepCoefficients(float(sim.timeStep()), sim.params().dampingAlpha));
        be.synchronize();
        const double kernelUs = 1e6 * since(k0) / kernelSteps;
        const double overhead = sessionUs / std::max(kernelUs, 1e-9);
        if (guard == o.guardS && !fileOrder && !waitEach) worstOverhead = std::max(worstOverhead, overhead);
        if (r <= 0 && !fileOrder && !waitEach && guard == o.guardS) fullUsPerStep = sessionUs, fullKernelUs = kernelUs;
        if (fileOrder) {
            char row[500];
            std::snprintf(row, sizeof row, "| whole brain, the mesh file's order | %d | %s | %.3f | %.0f | %.2f | %.3f | %.2f | %.2f | %.2fx | %.5f, %.5f | %.3f | %s | %lld (%d, %d) |\n",
                          sim.dynamicElements(), sim.solver().backendName(), sim.timeStep() * 1e3, double(timedSteps) / wall,
                          1e-3 * batches / wall, msPerBatch, sessionUs, kernelUs, overhead, err, rms, glm::length(sim.status().force), massCol,
                          sim.solver().guards(), sim.solver().guardTightenings(), sim.solver().guardRollbacks());
            out << row << "|  | (renumbering: " << std::setprecision(2) << msPerBatch / std::max(fullMsPerBatch, 1e-9) << "x faster a batch, "
                << kernelUs / std::max(fullKernelUs, 1e-9) << "x the kernels) |||||||\n" << std::setprecision(3);
            continue;
        }
        char row[500];
        char errCol[64];
        std::snprintf(errCol, sizeof errCol, "%.3f, %.3f", err, rms);
        std::snprintf(row, sizeof row, "| %s | %d | %s | %.3f | %.0f | %.2f | %.3f | %.2f | %.2f | %.2fx | %s | %.3f | %s | %lld (%d, %d) |\n",
                      ((r <= 0 ? std::string("whole brain") : std::to_string(int(r)) + " mm") + (guard != o.guardS ? ", guarded every batch" : "") +
                       (waitEach ? ", each batch's read-back waited for" : "")).c_str(),
                      sim.dynamicElements(), sim.solver().backendName(),
                      sim.timeStep() * 1e3, double(timedSteps) / wall, 1e-3 * batches / wall, msPerBatch, sessionUs, kernelUs, overhead,
                      r <= 0 && !waitEach ? "(reference)" : errCol, glm::length(sim.status().force), massCol,
                      sim.solver().guards(), sim.solver().guardTightenings(), sim.solver().guardRollbacks());
        out << row;
        if (guard != o.guardS && guardedMs > 0)
            out << "|  | (guards every " << o.guardS * 1e3 << " ms: " << std::setprecision(2) << msPerBatch / guardedMs << "x faster than every batch) |||||||\n" << std::setprecision(3);
        if (r > 0 && std::abs(r - o.femRadius) < 1e-9 && guard == o.guardS) guardedMs = msPerBatch;
        if (waitEach && fullMsPerBatch > 0)
            out << "|  | (the read-back one batch late: " << std::setprecision(2) << msPerBatch / fullMsPerBatch << "x faster a batch) |||||||\n" << std::setprecision(3);
        if (r > 0 && fullMsPerBatch > 0 && guard == o.guardS) out << "|  | (" << std::setprecision(1) << fullMsPerBatch / msPerBatch << "x faster than the whole brain) |||||||\n" << std::setprecision(3);
    }
    out << "# whole brain: " << std::setprecision(2) << fullUsPerStep << " us per step inside the session against " << fullKernelUs
        << " us for the bare kernels (" << fullUsPerStep / std::max(fullKernelUs, 1e-9) << "x); the worst region " << worstOverhead << "x\n"
        << std::setprecision(3);

    // ---- The region a live session chooses: the same code as SimulationSession's start.
    {
        brainsim::RegionChoiceOptions co;
        std::unique_ptr<brainsim::BrainSimulator> chosen;
        const brainsim::RegionChoice c = brainsim::chooseRegion(scene.brain, scene.surface, params(o, o.femRadius), co, chosen);
        out << "\n## The region a live session chooses at start (" << co.batches << " batches of " << o.batchS * 1e3
            << " ms timed per candidate, tool away; chosen at >= " << co.margin << "x real time)\n"
            << "| candidate | dynamic tets | ms per batch | x real time |\n|---|---|---|---|\n";
        for (const brainsim::RegionMeasurement& m : c.measured) {
            char row[200];
            std::snprintf(row, sizeof row, "| %s | %d | %.3f | %.2f |\n", m.radiusMm <= 0 ? "whole brain" : (std::to_string(int(m.radiusMm)) + " mm").c_str(),
                          m.elements, m.msPerBatch, m.realTimeFactor);
            out << row;
        }
        out << "chosen: " << c.summary() << "\n";
        if (o.autoRegion) autoRadius = c.radiusMm;
    }

    // ---- The ray caster alone: the brain through the opening (opaque depth) vs the whole brain.
    auto ren = renderer(o.gpu);
    ren->setMesh(tetray::prepareMesh(scene.brain));
    ren->setVolume(scene.mri, scene.mriDims);
    ren->setTransferFunction(tetray::mrBrainTransfer()); // the session's, as BrainLayer uses
    const tetray::Camera cam = tetray::lookAt(scene.eye, scene.focal, scene.up, scene.fovYDeg, scene.width, scene.height);
    tetray::Params rp;
    rp.mode = tetray::Mode::Fvr;
    rp.step = 0.5f;
    rp.illumination = tetray::Illumination::GradientCorrection;
    rp.headlight = 1;
    out << "\n## The brain's ray caster alone at " << scene.width << "x" << scene.height << " (" << ren->name() << ")\n"
        << "| rays | ms/frame | FPS | pixels traced | pixels skipped |\n|---|---|---|---|---|\n";
    double brainFrameMs = 0;
    for (int occluded = 1; occluded >= 0; --occluded) {
        tetray::Image img;
        ren->render(cam, rp, img, occluded ? &scene.opaqueDepth : nullptr); // warm-up
        const auto t0 = clock_t_::now();
        int n = 0;
        while (since(t0) < std::min(o.seconds, 3.0) || n < 3) {
            ++rp.frame;
            ren->render(cam, rp, img, occluded ? &scene.opaqueDepth : nullptr);
            ++n;
        }
        const double ms = 1e3 * since(t0) / n;
        if (occluded) brainFrameMs = ms;
        char row[300];
        std::snprintf(row, sizeof row, "| %s | %.2f | %.1f | %lld | %lld |\n",
                      occluded ? "only where the opening shows the brain" : "the whole brain (no skull)", ms, 1e3 / ms, img.pixelsTraced,
                      img.pixelsSkipped);
        out << row;
    }

    // ---- Zero-copy deformation: the whole brain's FEM on the GPU, its deformed positions drawn
    // either through the host (read back, converted to positions, uploaded: what the session's
    // brain layer does with a region) or straight from the FEM's device displacement buffer.
    if (o.gpu) {
        std::unique_ptr<fem::FemBackend> cuda = fem::makeCudaBackend();
        if (cuda) {
            // The brain's own FEM settings (damping, mass scaling, guards, the GPU assembly): until
            // 2026-12-22 this row ran default options (undamped, no mass scaling) and the 500k
            // brain drew 484 ms a frame after the push against 4.5 ms at rest with 8 tets per
            // traced ray: the boundary faces' rasterisation, not the traversal. The row now says
            // how far the push moved the tissue and how many elements it inverted.
            const brainsim::BrainParams bp = params(o, 0.0);
            fem::TledSolver solver(scene.brain, {bp.tissue}, brainsim::femOptionsFor(bp, true), std::move(cuda));
            // A 6 mm push on the nodes under the opening, the rest free, ramped over 0.3 s of tissue
            // time as a tool would, then held 0.1 s.
            std::vector<int> nodes;
            for (int i = 0; i < int(scene.brain.vertexCount()); ++i)
                if (glm::length(glm::dvec3(scene.brain.positions[std::size_t(i)]) - scene.surface) < 6.0) nodes.push_back(i);
            const int pushed = int(nodes.size());
            constexpr int kRamp = 30;
            for (int k = 1; k <= kRamp; ++k) {
                for (int i : nodes) {
                    const glm::dvec3 p(scene.brain.positions[std::size_t(i)]);
                    solver.prescribe(i, glm::vec3(p - 6.0 * (double(k) / kRamp) * scene.outward));
                }
                solver.advance(0.3 / kRamp);
            }
            solver.advance(0.1);
            solver.backend().synchronize();
            double maxMm = 0;
            for (const glm::vec3& d : solver.displacementsMm()) maxMm = std::max(maxMm, double(glm::length(d)));
            const int inverted = solver.inversionReport().second;
            double tetsPerRay = 0;
            auto timeFrames = [&](bool direct) {
                tetray::Image img;
                double total = 0;
                int n = 0;
                const auto t0 = clock_t_::now();
                while (since(t0) < std::min(o.seconds, 2.0) || n < 5) {
                    const auto f0 = clock_t_::now();
                    if (direct) ren->setDisplacementBuffer(solver.displacementBuffer(), 1000.0);
                    else ren->setPositions(solver.positionsMm());
                    ++rp.frame;
                    ren->render(cam, rp, img, &scene.opaqueDepth);
                    total += since(f0);
                    ++n;
                }
                tetsPerRay = img.tetsPerTracedRay;
                return 1e3 * total / n;
            };
            timeFrames(false);
            const double hostMs = timeFrames(false), directMs = timeFrames(true);
            char row[640];
            std::snprintf(row, sizeof row,
                          "| deformed (whole brain on the GPU FEM, %d nodes pushed 6 mm over 0.3 s: largest displacement %.2f mm, %d elements "
                          "inverted): positions through the host | %.3f | %.1f | | |\n"
                          "| the same, drawn straight from the FEM's device buffer (zero copy; %.0f tets per traced ray) | %.3f | %.1f | | |\n",
                          pushed, maxMm, inverted, hostMs, 1e3 / hostMs, tetsPerRay, directMs, 1e3 / directMs);
            // The solver (and its device buffer) goes with this block: back to the rest positions.
            ren->setPositions(scene.brain.positions);
            out << row << "# zero-copy deformation saves " << std::setprecision(3) << hostMs - directMs << " ms per frame at " << scene.width
                << "x" << scene.height << " (" << std::setprecision(2) << 100.0 * (hostMs - directMs) / hostMs << " %)\n"
                << std::setprecision(3);
        }
    }

    // ---- Sessions: the haptic loop pushing the brain through the FEM thread, without and with
    // rendering meanwhile.
    Image air;
    {
        ImageGeometry g;
        g.dims = glm::ivec3(4);
        g.spacing = glm::dvec3(100.0);
        g.origin = scene.surface - glm::dvec3(150.0);
        air = Image(g, std::vector<std::int16_t>(64, -1000));
    }
    const double sessionRadius = o.autoRegion ? autoRadius : o.femRadius;
    out << "\n## Touching the brain: haptic loop at 1 kHz + FEM thread ("
        << (sessionRadius <= 0 ? std::string("whole brain") : std::to_string(int(sessionRadius)) + " mm region") << (o.autoRegion ? ", the session's choice" : "") << ")"
        << (o.gpu ? "" : ", CPU only") << ", FEM batch " << o.batchS * 1e3 << " ms, " << o.seconds << " s of scripted pushes\n"
        << "| rendering meanwhile | FPS | FEM steps/s | FEM x real time | haptic rate Hz | period p50/p99/max us | tick p99 us | peak brain force N |\n"
        << "|---|---|---|---|---|---|---|---|\n";
    // Rendering meanwhile: flat out, or paced to a 60 Hz display (what a session does: the GPU and
    // the CPU are left to the FEM between frames).
    for (int withRender = 0; withRender <= 2; ++withRender) {
        // The session every caller runs: here on air (nothing to drill), the brain open from the
        // start, a scripted device pushing it.
        session::CraniotomySetup setup;
        setup.ct = air;
        setup.entry = scene.surface;
        setup.outward = scene.outward;
        setup.flap = drill::Craniotomy{scene.surface, scene.outward, 15.0};
        session::SessionOptions so;
        so.burr = drill::kDefaultBurr; // Round 6 mm: the 3 mm tool sphere of the FEM rows
        so.brainParams = params(o, sessionRadius);
        so.chooseBrainRegion = o.autoRegion; // the session measures and chooses, as a live GUI session does
        so.brainCentre = scene.surface;
        so.openBrainAtStart = true;
        so.record = false;
        so.durationS = o.seconds;
        session::SimulationSession ses(std::move(setup), so, [&scene] { return session::BrainModel{scene.brain, std::nullopt}; });
        const drill::Trajectory traj = pushTrajectory(scene, o.seconds + 1.0);
        devices::ScriptedDevice dev(traj);
        ses.start(dev, std::nullopt, traj.samples.front().pose());
        brainsim::BrainThread& brain = *ses.brainThread();
        // As the GUI does: the ray caster reads the FEM's device buffer where it can (the whole
        // brain on a GPU), else the positions the FEM thread publishes.
        bool zeroCopy = false;
        if (withRender) {
            ren->setPositions(scene.brain.positions); // nothing of an earlier row's buffer
            const auto buf = ses.brainDisplacementBuffer();
            if (buf.u && buf.onDevice && std::string(ren->name()) == "cuda") {
                ren->setDisplacementBuffer(buf.u, 1000.0);
                ses.stopPublishingBrainPositions();
                zeroCopy = true;
            }
        }
        int frames = 0;
        const auto t0 = clock_t_::now();
        const long long s0 = brain.steps();
        auto vsync = clock_t_::now(); // a 60 Hz display's refresh instants (absolute, as vsync is)
        while (ses.running()) {
            const session::SessionUpdate u = ses.update();
            if (withRender) {
                if (u.brainMoved && !zeroCopy) ren->setPositions(ses.brainPositions());
                tetray::Image img;
                ++rp.frame;
                ren->render(cam, rp, img, &scene.opaqueDepth);
                ++frames;
                if (withRender == 2) {
                    vsync += std::chrono::microseconds(16667);
                    const auto now = clock_t_::now();
                    if (vsync < now) vsync = now; // a frame missed its refresh: wait for the next from now
                    std::this_thread::sleep_until(vsync);
                }
            } else {
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
            }
        }
        haptics::HapticLoop& loop = *ses.loop();
        loop.stop();
        const double wall = since(t0);
        const long long steps = brain.steps() - s0;
        const double rtf = brain.realTimeFactor();
        const drill::BrainTouchStats st = brain.stats();
        ses.stop();
        const Timing tm = timingOf(loop.timing());
        char row[400];
        std::snprintf(row, sizeof row, "| %s | %s | %.0f | %.2f | %.1f | %.0f / %.0f / %.0f | %.1f | %.3f |\n",
                      (std::string(withRender == 2 ? "the brain, ray cast, paced to 60 Hz" : withRender ? "the brain, ray cast flat out" : "none") +
                       (zeroCopy ? " (reads the FEM's device buffer)" : "")).c_str(), withRender ? std::to_string(frames / wall).substr(0, 5).c_str() : "-",
                      double(steps) / wall, rtf, tm.rate, tm.p50, tm.p99, tm.max, tm.costP99, st.peakForceN);
        out << row;
        if (ses.regionChoice()) out << "|  | (" << ses.regionChoice()->summary() << ") |||||||\n";
    }
    out << "\nsummary: brain frame " << std::setprecision(2) << brainFrameMs << " ms (" << 1e3 / std::max(brainFrameMs, 1e-9)
        << " FPS) at " << scene.width << "x" << scene.height << " on " << ren->name() << "\n";
    return 0;
}

} // namespace trephine::bench
