// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
// A synthetic head for the session layer's tests (no display, no case files): a 4 mm bone plate
// with air above and soft tissue below, the brain mask and cavity below it, a plan with an 8 mm
// craniotomy, and a block of brain to touch.
#include <cstdint>
#include <optional>
#include <vector>

#include "app/session/simulation_session.h"
#include "simulation/mesh/tet_mesh.h"

namespace trephine::test {

using namespace trephine::session;

inline constexpr double kPlateTop = 2.0, kPlateBottom = -2.0, kBrainTop = -4.0;

inline ImageGeometry headGrid() {
    ImageGeometry g;
    g.dims = glm::ivec3(72, 72, 60);
    g.spacing = glm::dvec3(0.5);
    g.origin = glm::dvec3(-17.75, -17.75, -20.0);
    return g;
}

/// Air above a 4 mm bone plate, soft tissue below; the brain mask and cavity below the plate.
inline CraniotomySetup syntheticSetup(bool plan = true) {
    const ImageGeometry g = headGrid();
    std::vector<std::int16_t> hu(g.voxelCount()), brain(g.voxelCount()), cavity(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const double z = g.indexToPatient({i, j, k}).z;
                const std::size_t n = g.linearIndex(i, j, k);
                hu[n] = z > kPlateTop ? -1000 : z >= kPlateBottom ? 1200 : 40;
                brain[n] = z < kBrainTop ? 1 : 0;
                cavity[n] = z < kPlateBottom ? 1 : 0;
            }
    std::optional<PlannedTrajectory> p;
    if (plan) p = PlannedTrajectory{{0, 0, 8}, {0, 0, -15}, 8.0};
    return makeCraniotomySetup(Image(g, std::move(hu)), Image(g, std::move(brain)), Image(g, std::move(cavity)), p, false);
}

/// A block of brain under the plate, its top at kBrainTop.
inline BrainModel brainBlock() {
    BrainModel m;
    m.mesh = makeBoxMesh(8, 8, 4, glm::vec3(28, 28, 10), glm::vec3(-14, -14, float(kBrainTop) - 10));
    return m;
}

inline SessionOptions options() {
    SessionOptions o;
    o.burr = 1; // Round 3 mm
    o.brainParams.preferGpu = false;
    o.brainParams.threads = 1;
    // A sharp burr: the test's cut goes through its plate (1200 HU, nearly cortical) in seconds of replay.
    o.drill.material.cancellousRemovalPerNs = 30.0;
    o.drill.material.corticalRemovalPerNs = 30.0;
    return o;
}


} // namespace trephine::test
