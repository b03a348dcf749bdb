// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/fem_bench.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <thread>

#include "bench/integrated_core.h"
#include "simulation/common/atomic_file.h"
#include "simulation/fem/tled.h"
#include "simulation/fem/validation.h"

namespace trephine::bench {
using namespace trephine::fem;

namespace {

/// A box mesh of about `target` tets (6 per cube), shaped like a brain's bounding box.
TetMesh meshOfSize(int target) {
    const double cubes = target / 6.0;
    const int k = std::max(2, int(std::round(std::cbrt(cubes / (1.2 * 0.9)))));
    const int nx = std::max(2, int(std::round(1.2 * k))), ny = k;
    const int nz = std::max(2, int(std::round(cubes / (double(nx) * ny))));
    return makeBoxMesh(nx, ny, nz, glm::vec3(140.0f, 120.0f, 110.0f) * glm::vec3(nx, ny, nz) / float(std::max({nx, ny, nz})));
}

double peakBandwidth(const std::string& device) {
    if (device.find("H200") != std::string::npos) return 4.8e12;
    if (device.find("H100") != std::string::npos) return device.find("PCIe") != std::string::npos ? 2.0e12 : 3.35e12;
    return 0;
}

/// How a batch's steps are asked to launch on CUDA (FemOptions::overlapLaunches, persistentSteps);
/// the row names what ran (FemBackend::stepLaunch).
struct Launch {
    bool overlap, persistent;
};
constexpr Launch kPersistent{true, true}, kOverlapped{true, false}, kPlain{false, false};

struct Row {
    std::string backend, method, launch;
    std::size_t tets, nodes;
    double usPerStep, gbps, bytesPerElement;
};

/// Load, boundary and damping of a running brain: the bottom fixed, a tool pushing the top.
void setUpScene(TledSolver& s, const TetMesh& m) {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const auto& p : m.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    std::vector<int> fixed;
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        if (m.positions[i].z < lo.z + 1e-3f) fixed.push_back(int(i));
        if (m.positions[i].z > hi.z - 1e-3f && glm::length(glm::vec2(m.positions[i]) - glm::vec2(0.5f * (lo + hi))) < 15)
            s.setExternalForce(int(i), {0, 0, -2e-4f});
    }
    s.fixNodes(fixed);
}

Row measure(const TetMesh& mesh, Assembly a, bool gpu, double seconds, const Launch& launch = kPersistent) {
    FemOptions o;
    o.assembly = a;
    o.overlapLaunches = launch.overlap;
    o.persistentSteps = launch.persistent;
    o.dampingAlpha = 20;
    std::unique_ptr<FemBackend> be = gpu ? makeCudaBackend() : makeCpuBackend();
    TledSolver s(mesh, {Tissue{}}, o, std::move(be));
    setUpScene(s, mesh);
    s.step(1); // uploads the boundary, warms caches and (GPU) captures the graph
    const StepCoefficients c = stepCoefficients(s.timeStep(), o.dampingAlpha);
    s.backend().step(64, c);
    s.backend().synchronize();
    int steps = 64;
    double elapsed = 0;
    for (;;) {
        const auto t0 = std::chrono::steady_clock::now();
        s.backend().step(steps, c);
        s.backend().synchronize();
        elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (elapsed > 0.2 * seconds || steps >= (1 << 20)) break;
        steps *= 4;
    }
    Row r;
    r.backend = gpu ? "cuda" : "cpu";
    r.method = toString(a);
    r.launch = gpu ? s.backend().stepLaunch() : "-"; // what ran (a mesh too big to be resident gets kernels)
    r.tets = mesh.tetCount();
    r.nodes = mesh.vertexCount();
    r.usPerStep = elapsed / steps * 1e6;
    r.gbps = s.model().bytesPerStep(a) / (elapsed / steps) / 1e9;
    r.bytesPerElement = s.model().bytesPerElement(a);
    return r;
}

void writeSvg(const std::vector<Row>& rows, const std::string& path, const std::string& device) {
    // Log–log: µs/step against tets, one polyline per backend × method.
    const double W = 720, H = 460, ml = 70, mr = 170, mt = 40, mb = 50;
    double xmin = 1e30, xmax = 0, ymin = 1e30, ymax = 0;
    for (const Row& r : rows) {
        xmin = std::min(xmin, double(r.tets)), xmax = std::max(xmax, double(r.tets));
        ymin = std::min(ymin, r.usPerStep), ymax = std::max(ymax, r.usPerStep);
    }
    const double lx0 = std::floor(std::log10(xmin)), lx1 = std::ceil(std::log10(xmax));
    const double ly0 = std::floor(std::log10(ymin)), ly1 = std::ceil(std::log10(ymax));
    auto X = [&](double v) { return ml + (std::log10(v) - lx0) / (lx1 - lx0) * (W - ml - mr); };
    auto Y = [&](double v) { return H - mb - (std::log10(v) - ly0) / (ly1 - ly0) * (H - mt - mb); };
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n";
    s << "<rect width='100%' height='100%' fill='white'/>\n";
    s << "<text x='" << ml << "' y='22' font-size='14'>TLED FEM: time per step (" << device << ")</text>\n";
    for (double e = lx0; e <= lx1; ++e)
        s << "<line x1='" << X(std::pow(10, e)) << "' y1='" << mt << "' x2='" << X(std::pow(10, e)) << "' y2='" << H - mb
          << "' stroke='#ddd'/><text x='" << X(std::pow(10, e)) - 12 << "' y='" << H - mb + 18 << "'>1e" << int(e) << "</text>\n";
    for (double e = ly0; e <= ly1; ++e)
        s << "<line x1='" << ml << "' y1='" << Y(std::pow(10, e)) << "' x2='" << W - mr << "' y2='" << Y(std::pow(10, e))
          << "' stroke='#ddd'/><text x='8' y='" << Y(std::pow(10, e)) + 4 << "'>1e" << int(e) << " µs</text>\n";
    s << "<text x='" << (W - mr) / 2 << "' y='" << H - 10 << "'>tetrahedra</text>\n";
    const char* colours[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
    std::map<std::string, std::vector<const Row*>> series;
    for (const Row& r : rows) series[r.backend + " " + r.method + (r.launch == "-" ? std::string() : " " + r.launch)].push_back(&r);
    int i = 0;
    for (const auto& [name, pts] : series) {
        const char* c = colours[i % 8];
        s << "<polyline fill='none' stroke='" << c << "' stroke-width='2' " << (name.rfind("cpu", 0) == 0 ? "stroke-dasharray='6,3' " : "")
          << "points='";
        for (const Row* r : pts) s << X(double(r->tets)) << "," << Y(r->usPerStep) << " ";
        s << "'/>\n<text x='" << W - mr + 10 << "' y='" << mt + 16 * i + 10 << "' fill='" << c << "'>" << name << "</text>\n";
        ++i;
    }
    s << "</svg>\n";
    writeTextAtomically(path, s.str());
}

/// bench_fem --scene: the real brain's orders against a box of as many tets (FemBenchOptions::scene).
int runSceneStudy(const FemBenchOptions& opt, std::ostream& out) {
    if (!cudaBackendAvailable()) {
        out << "scene study: no CUDA device here (" << cudaDeviceName() << "): nothing measured\n";
        return 0;
    }
    const std::string device = cudaDeviceName();
    const TetMesh brain = bench::loadBrainBenchScene(opt.scene).brain;
    struct Variant {
        std::string name;
        TetMesh mesh;
    };
    std::vector<Variant> variants;
    const bool profile = !opt.profileAssembly.empty();
    if (!profile) variants.push_back({"brain, mesher's order", brain});
    variants.push_back({"brain, renumbered (session)", reorderForLocality(brain)});
    if (!profile) variants.push_back({"brain, Z-order alone", reorderForLocality(brain, nullptr, 0)});
    variants.push_back({"box, as many tets", meshOfSize(int(brain.tetCount()))});
    out << "TLED FEM on the scene's brain (" << opt.scene << "), CUDA on " << device << "\n";
    out << std::left << std::setw(30) << "mesh" << std::setw(12) << "assembly" << std::setw(13) << "launch" << std::right
        << std::setw(9) << "tets" << std::setw(8) << "nodes" << std::setw(8) << "span" << std::setw(11) << "slots/c" << std::setw(11)
        << "us/step" << "\n";
    const double seconds = profile ? 0.002 : opt.seconds;
    std::vector<Assembly> methods{Assembly::Atomic, Assembly::Gather, Assembly::Ell, Assembly::SlicedEll, Assembly::Tiled};
    if (profile) methods = {assemblyFromString(opt.profileAssembly)};
    for (const Variant& v : variants) {
        const TledModel model = buildTledModel(v.mesh, {Tissue{}});
        const double slotsPerCorner = double(model.slotCount(Assembly::SlicedEll)) / (4.0 * double(v.mesh.tetCount()));
        std::vector<std::pair<Assembly, Launch>> runs;
        for (Assembly a : methods) runs.push_back({a, kPersistent});
        if (!profile) runs.push_back({Assembly::SlicedEll, kOverlapped}), runs.push_back({Assembly::SlicedEll, kPlain});
        for (const auto& [a, launch] : runs) {
            const Row r = measure(v.mesh, a, true, seconds, launch);
            out << std::left << std::setw(30) << v.name << std::setw(12) << r.method << std::setw(13) << r.launch
                << std::right << std::setw(9) << r.tets << std::setw(8) << r.nodes << std::setw(8) << std::setprecision(0)
                << meanTetIndexSpan(v.mesh) << std::setw(11) << std::setprecision(2) << slotsPerCorner << std::setw(11) << r.usPerStep
                << "\n";
            out.flush();
        }
    }
    return 0;
}

} // namespace

int runFemBench(const FemBenchOptions& opt, std::ostream& out) {
    if (!opt.scene.empty()) return runSceneStudy(opt, out);
    int failures = 0;
    const bool haveGpu = opt.gpu && cudaBackendAvailable();
    const std::string device = haveGpu ? cudaDeviceName() : std::string("no GPU");
    const double peak = haveGpu ? peakBandwidth(device) : 0;
    out << "TLED FEM benchmark  (CPU: " << std::thread::hardware_concurrency() << " threads; GPU: " << device << ")\n";
    out << std::left << std::setw(6) << "dev" << std::setw(12) << "assembly" << std::setw(13) << "launch" << std::right << std::setw(9) << "tets"
        << std::setw(9) << "nodes" << std::setw(12) << "us/step" << std::setw(10) << "GB/s" << std::setw(9) << "%peak"
        << std::setw(10) << "B/elem" << "\n";
    std::vector<Row> rows;
    for (int target : opt.sizes) {
        const TetMesh mesh = meshOfSize(target);
        for (bool gpu : {false, true}) {
            if (gpu ? !haveGpu : (!opt.cpu || int(mesh.tetCount()) > opt.cpuMaxTets)) continue;
            std::vector<std::pair<Assembly, Launch>> runs;
            for (Assembly a : {Assembly::Atomic, Assembly::Gather, Assembly::Ell, Assembly::SlicedEll, Assembly::Tiled})
                runs.push_back({a, kPersistent});
            if (gpu) runs.push_back({Assembly::SlicedEll, kOverlapped}); // the same run's two-kernels-a-step figure
            for (const auto& [a, launch] : runs) {
                const Row r = measure(mesh, a, gpu, opt.seconds, launch);
                rows.push_back(r);
                out << std::left << std::setw(6) << r.backend << std::setw(12) << r.method << std::setw(13) << r.launch << std::right << std::setw(9)
                    << r.tets << std::setw(9) << r.nodes << std::setw(12) << std::fixed << std::setprecision(2) << r.usPerStep
                    << std::setw(10) << std::setprecision(1) << r.gbps << std::setw(9)
                    << (gpu && peak > 0 ? std::to_string(int(std::round(100 * r.gbps * 1e9 / peak))) : std::string("-"))
                    << std::setw(10) << std::setprecision(0) << r.bytesPerElement << "\n";
                out.flush();
            }
        }
    }
    if (haveGpu && opt.agreement) {
        // CPU and CUDA, same scene, 1,000 steps, deterministic assembly (gather).
        const TetMesh mesh = meshOfSize(12000);
        FemOptions o;
        o.dampingAlpha = 20;
        TledSolver cpu(mesh, {Tissue{}}, o, makeCpuBackend()), gpu(mesh, {Tissue{}}, o, makeCudaBackend());
        setUpScene(cpu, mesh);
        setUpScene(gpu, mesh);
        const bool okc = cpu.step(1000), okg = gpu.step(1000);
        const auto pc = cpu.displacementsMm(), pg = gpu.displacementsMm();
        double maxDiff = 0, maxDisp = 0;
        for (std::size_t i = 0; i < pc.size(); ++i) {
            maxDiff = std::max(maxDiff, double(glm::length(pc[i] - pg[i])));
            maxDisp = std::max(maxDisp, double(glm::length(pc[i])));
        }
        const double rel = maxDiff / std::max(maxDisp, 1e-30);
        out << "agreement CPU vs CUDA over 1000 steps (" << mesh.tetCount() << " tets): max |dx| " << std::scientific
            << std::setprecision(3) << maxDiff << " mm, max displacement " << maxDisp << " mm, relative " << rel
            << (okc && okg && rel <= 1e-5 ? "  PASS (<= 1e-5)" : "  FAIL (> 1e-5)") << std::fixed << "\n";
        if (!(okc && okg && rel <= 1e-5)) ++failures;
    }
    if (haveGpu && opt.cantileverStudy) {
        // Is the fine-mesh overshoot a relaxation that stopped short? Residual and integrators.
        for (int n : {8, 12, 16})
            for (Integrator integ : {Integrator::CentralDifference, Integrator::SemiImplicitEuler})
                for (double periods : {2.0, 6.0}) {
                    const CantileverResult c = solveCantilever(n, makeCudaBackend(), Assembly::Gather, integ, periods);
                    out << "study n=" << n << (integ == Integrator::CentralDifference ? " CD " : " SIE ") << periods
                        << " periods: tip " << std::setprecision(5) << c.tipDeflectionMm << " mm (E-B " << c.eulerBernoulliMm
                        << "), residual " << std::scientific << std::setprecision(2) << c.residual << std::fixed << "\n";
                    out.flush();
                }
    }
    if (haveGpu && opt.validate) {
        for (int n : {8, 12, 16}) {
            const auto t0 = std::chrono::steady_clock::now();
            const CantileverResult c = solveCantilever(n, makeCudaBackend());
            const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            out << "cantilever on the GPU, " << n << " elements through thickness (" << c.tets << " tets): tip "
                << std::setprecision(5) << c.tipDeflectionMm << " mm, Euler-Bernoulli " << c.eulerBernoulliMm << " mm, error "
                << std::setprecision(2) << 100 * c.relativeError() << " %, residual " << std::scientific << c.residual
                << std::fixed << " (" << std::setprecision(1) << secs << " s)"
                << (n == 16 ? (c.ok && c.relativeError() < 0.05 ? "  PASS (< 5 %)" : "  FAIL (>= 5 %)") : "") << "\n";
            if (n == 16 && !(c.ok && c.relativeError() < 0.05)) ++failures;
        }
    }
    if (!opt.svg.empty() && !rows.empty()) writeSvg(rows, opt.svg, device);
    // Summary: the figures that matter.
    const Row* small = nullptr;
    const Row* large = nullptr;
    for (const Row& r : rows) {
        if (r.backend != (haveGpu ? "cuda" : "cpu")) continue;
        if (!small || r.tets < small->tets || (r.tets == small->tets && r.usPerStep < small->usPerStep)) small = &r;
        if (!large || r.tets > large->tets || (r.tets == large->tets && r.gbps > large->gbps)) large = &r;
    }
    if (small && large)
        out << "summary: " << small->backend << " " << small->tets << " tets " << std::setprecision(2) << small->usPerStep
            << " us/step (" << small->method << ", " << small->launch << "); " << large->tets << " tets " << std::setprecision(1) << large->gbps << " GB/s"
            << (peak > 0 ? " = " + std::to_string(int(std::round(100 * large->gbps * 1e9 / peak))) + " % of peak" : std::string())
            << " (" << large->method << ", " << large->launch << ") on " << (haveGpu ? device : std::string("CPU")) << "\n";
    return failures ? 1 : 0;
}

} // namespace trephine::bench
