// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The brain's FEM region as a measured choice, not a constant. A region (the elements within a
/// radius of the opening, the rest of the brain held still) is the right tool where a machine
/// cannot step the whole brain in real time, but it costs accuracy near the tool (its held
/// boundary props the tissue up). So at the start of a session the whole brain is measured first:
/// a few FEM batches on this machine, with its backend; it is chosen when it runs at least
/// `margin` times real time (rendering and the haptic loop share the machine), else the largest
/// region radius that does, else the smallest candidate (the cheapest, below real time: said so).
/// A forced radius (`--fem-radius`, 0 for the whole brain) is taken as it is, still measured.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "simulation/brain/brain_sim.h"

namespace trephine::brainsim {

/// One candidate as measured.
struct RegionMeasurement {
    double radiusMm = 0;   ///< 0: the whole brain
    int elements = 0;      ///< dynamic elements
    double msPerBatch = 0; ///< wall ms per FEM batch (BrainParams::batchS of simulated time)
    double realTimeFactor = 0;
};

/// What the near-tool accuracy of a region is against the whole brain (a 3 mm tool pushed 6 mm
/// into the default brain, `bench_integrated_core`'s FEM rows): the largest displacement error
/// within 10 mm of the tool (mm) and the reaction force over the whole brain's.
struct RegionAccuracy {
    double radiusMm = 0;
    double nearToolErrorMm = 0;
    double forceRatio = 1;
};
/// The measured accuracy of the regions on the default brain (the README's brain section has the
/// table and its run); physics, not the machine, so it ships with the program.
const std::vector<RegionAccuracy>& defaultRegionAccuracy();
/// The accuracy of `radiusMm` from `table` (exact radius, or the nearest smaller one measured; the
/// whole brain is exact); false when nothing applies.
bool regionAccuracy(double radiusMm, RegionAccuracy& out, const std::vector<RegionAccuracy>& table = defaultRegionAccuracy());

struct RegionChoiceOptions {
    /// Radii tried after the whole brain, largest first (mm).
    std::vector<double> radii = {50.0, 35.0, 20.0};
    /// The FEM must run at least this many times real time to be chosen.
    double margin = 2.0;
    int warmupBatches = 3; ///< not timed (a GPU builds its step graphs in the first ones)
    int batches = 20;      ///< timed, at most
    double maxWallS = 0.5; ///< per candidate: stop timing after this much wall time
    /// A forced radius (mm; 0: the whole brain); negative: choose by measurement.
    double forcedRadiusMm = -1;
};

struct RegionChoice {
    double radiusMm = 0; ///< 0: the whole brain
    int elements = 0, brainElements = 0;
    double realTimeFactor = 0;
    bool forced = false;
    bool fits = false; ///< runs at least `margin` times real time
    double margin = 0;
    std::string backend;
    std::vector<RegionMeasurement> measured; ///< in the order tried
    /// One line for people (log, overlay, report): what runs, how fast, what it costs in accuracy.
    std::string summary() const;
};

/// Wall seconds that `batches` FEM batches of `sim` take (the tool away); the default times them
/// with the steady clock. Tests pass a cost model instead.
using BatchTimer = std::function<double(BrainSimulator& sim, int batches)>;

/// Builds the candidates in turn, measures them and keeps the chosen one's simulator in `chosen`
/// (its state is the rest state: the measured batches had no tool). `backend` makes each
/// candidate's FEM backend (null: BrainParams::preferGpu decides).
RegionChoice chooseRegion(const TetMesh& brain, const glm::dvec3& centre, const BrainParams& params, const RegionChoiceOptions& options,
                          std::unique_ptr<BrainSimulator>& chosen, const BatchTimer& timer = {},
                          const std::function<std::unique_ptr<fem::FemBackend>()>& backend = {});

} // namespace trephine::brainsim
