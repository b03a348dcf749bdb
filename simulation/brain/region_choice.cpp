// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/brain/region_choice.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "simulation/common/error.h"

namespace trephine::brainsim {

const std::vector<RegionAccuracy>& defaultRegionAccuracy() {
    // bench_integrated_core's FEM rows on the default brain (49,627 elements; 3 mm tool, 6 mm push,
    // then held 1 s more so that each has settled: bench/results/integrated_core_dev_cpu.txt,
    // 2026-12-22): the largest near-tool error against the whole brain, and the force over the
    // whole brain's 0.188 N. (Taken at the end of the push's hold, as until 2026-12-21, the whole
    // brain had not come to rest: 0.203 N, and the errors read 2.79 / 1.49 / 0.99 mm.)
    static const std::vector<RegionAccuracy> t = {{20.0, 3.087, 0.581 / 0.188}, {35.0, 1.822, 0.332 / 0.188}, {50.0, 1.336, 0.277 / 0.188}};
    return t;
}

bool regionAccuracy(double radiusMm, RegionAccuracy& out, const std::vector<RegionAccuracy>& table) {
    if (radiusMm <= 0) {
        out = RegionAccuracy{0.0, 0.0, 1.0};
        return true;
    }
    const RegionAccuracy* best = nullptr;
    for (const RegionAccuracy& a : table) // the nearest measured radius at or below: at least this far off
        if (a.radiusMm <= radiusMm + 1e-9 && (!best || a.radiusMm > best->radiusMm)) best = &a;
    if (!best) return false;
    out = *best;
    return true;
}

namespace {
double timeBatches(BrainSimulator& sim, int batches) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    for (int k = 0; k < batches; ++k)
        if (!sim.advance(sim.params().batchS)) throw Error("brain region: " + sim.failure());
    sim.solver().backend().synchronize();
    return std::chrono::duration<double>(clock::now() - t0).count();
}

std::string regionName(double r) {
    if (r <= 0) return "the whole brain";
    char b[64];
    std::snprintf(b, sizeof b, "a %.0f mm region", r);
    return b;
}
} // namespace

std::string RegionChoice::summary() const {
    char line[600];
    std::snprintf(line, sizeof line, "brain FEM: %s (%d of %d elements, %s), %.1fx real time measured at start%s", regionName(radiusMm).c_str(),
                  elements, brainElements, backend.c_str(), realTimeFactor,
                  forced ? " (forced)" : fits ? "" : " - below the margin: the cheapest region tried");
    std::string s = line;
    if (!forced && radiusMm > 0 && !measured.empty() && measured.front().radiusMm <= 0) {
        std::snprintf(line, sizeof line, "; the whole brain ran %.1fx (needs %.1fx)", measured.front().realTimeFactor, margin);
        s += line;
    }
    RegionAccuracy a;
    if (radiusMm > 0 && regionAccuracy(radiusMm, a)) {
        std::snprintf(line, sizeof line, "; near the tool about %.1f mm off the whole brain and %.1fx too stiff", a.nearToolErrorMm, a.forceRatio);
        s += line;
    } else if (radiusMm > 0) {
        double worst = 0; // the smallest measured region's error: a smaller one is at least this far off
        for (const RegionAccuracy& m : defaultRegionAccuracy()) worst = std::max(worst, m.nearToolErrorMm);
        std::snprintf(line, sizeof line, "; smaller than any region measured for accuracy: more than %.1f mm off near the tool", worst);
        s += line;
    }
    return s;
}

RegionChoice chooseRegion(const TetMesh& brain, const glm::dvec3& centre, const BrainParams& params, const RegionChoiceOptions& o,
                          std::unique_ptr<BrainSimulator>& chosen, const BatchTimer& timer,
                          const std::function<std::unique_ptr<fem::FemBackend>()>& backend) {
    if (!(o.margin > 0)) throw Error("brain region: the real-time margin must be positive");
    if (o.batches < 1) throw Error("brain region: at least one timed batch");
    std::vector<double> candidates;
    if (o.forcedRadiusMm >= 0) {
        candidates.push_back(o.forcedRadiusMm);
    } else {
        candidates.push_back(0.0);
        std::vector<double> r = o.radii;
        std::sort(r.begin(), r.end(), std::greater<>());
        for (double x : r)
            if (x > 0) candidates.push_back(x);
    }
    RegionChoice c;
    c.forced = o.forcedRadiusMm >= 0;
    c.margin = o.margin;
    c.brainElements = int(brain.tetCount());
    const BatchTimer time = timer ? timer : BatchTimer(timeBatches);
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        BrainParams p = params;
        p.regionRadiusMm = candidates[i];
        auto sim = std::make_unique<BrainSimulator>(brain, centre, p, backend ? backend() : nullptr);
        RegionMeasurement m;
        m.radiusMm = candidates[i];
        m.elements = sim->dynamicElements();
        sim->setTool(ToolSphere{});
        if (o.warmupBatches > 0) time(*sim, o.warmupBatches);
        // Time a first batch, then as many more as fit in the wall budget (at most o.batches).
        double wall = time(*sim, 1);
        int n = 1;
        const int more = std::min(o.batches - 1, int(std::floor(o.maxWallS / std::max(wall, 1e-9))) - 1);
        if (more > 0) {
            wall += time(*sim, more);
            n += more;
        }
        m.msPerBatch = 1e3 * wall / n;
        m.realTimeFactor = p.batchS * n / std::max(wall, 1e-12);
        c.measured.push_back(m);
        const bool fits = m.realTimeFactor >= o.margin;
        if (fits || c.forced || i + 1 == candidates.size()) {
            c.radiusMm = m.radiusMm;
            c.elements = m.elements;
            c.realTimeFactor = m.realTimeFactor;
            c.fits = fits;
            c.backend = sim->solver().backendName();
            chosen = std::move(sim);
            return c;
        }
    }
    throw Error("brain region: no candidate"); // not reached: the last candidate is always taken
}

} // namespace trephine::brainsim
