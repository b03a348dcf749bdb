// SPDX-License-Identifier: GPL-2.0-or-later
// Drilling round 2, the bone material (simulation/drill/bone_material.h): cortical and cancellous
// bone from the CT's HU, their removal rates and stiffness, the burr's efficiency; and the cue a
// surgeon drills by: on a skull of two tables with a softer diploë between them, the force over
// depth is high, low, high, and the break-through of the inner table is reported.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "simulation/drill/bone_field.h"
#include "simulation/drill/burrs.h"
#include "simulation/drill/plunge.h"

using namespace trephine;
using namespace trephine::drill;

TEST(BoneMaterial, HardnessRatesAndEfficiencies) {
    const BoneMaterial m;
    EXPECT_EQ(m.hardness(m.cancellousHu - 1.0), 0.0);
    EXPECT_EQ(m.hardness(m.corticalHu + 1.0), 1.0);
    EXPECT_NEAR(m.hardness(0.5 * (m.cancellousHu + m.corticalHu)), 0.5, 1e-12);
    for (double hu = 0; hu < 2000; hu += 50) EXPECT_LE(m.hardness(hu), m.hardness(hu + 50)) << hu;
    EXPECT_DOUBLE_EQ(m.removalPerNs(0.0), m.cancellousRemovalPerNs);
    EXPECT_DOUBLE_EQ(m.removalPerNs(1.0), m.corticalRemovalPerNs);
    EXPECT_LT(m.removalPerNs(0.7), m.removalPerNs(0.3)); // harder bone goes slower
    EXPECT_GT(m.stiffnessNPerMm(1.0), m.stiffnessNPerMm(0.0));
    EXPECT_NEAR(m.speedEfficiency(1.0), 1.0, 1e-12);
    EXPECT_EQ(m.speedEfficiency(0.0), 0.0);
    for (double s = 0; s < 1.0; s += 0.1) EXPECT_LT(m.speedEfficiency(s), m.speedEfficiency(s + 0.1)) << s;
    EXPECT_GT(m.speedEfficiency(0.5), 0.5); // saturating, not linear
    // Round burrs cut all round; an acorn's point and a cylinder's end less than their sides.
    auto eff = [](BurrKind k, double c) { return BurrGeometry{k, 2.0}.cuttingEfficiency(c); };
    for (BurrKind k : {BurrKind::Round, BurrKind::Acorn, BurrKind::Cylinder}) EXPECT_DOUBLE_EQ(eff(k, 0.0), 1.0);
    EXPECT_DOUBLE_EQ(eff(BurrKind::Round, 1.0), 1.0);
    EXPECT_LT(eff(BurrKind::Acorn, 1.0), 0.9);
    EXPECT_LT(eff(BurrKind::Cylinder, 1.0), 0.5);
}

namespace {

/// A CT slab: air above z = 0, then an outer table, a diploë and an inner table (thicknesses in
/// mm, HU each), then the cavity (water-like, 20 HU). Each voxel's HU is the box-filtered profile
/// over its slice (a scanner's partial volume), on 0.5 × 0.5 × `dz` mm voxels.
Image skullSlab(double dz, double outer, double diploe, double inner, double outerHu = 1400, double diploeHu = 650, double innerHu = 1300) {
    ImageGeometry g;
    g.dims = glm::ivec3(48, 48, int(std::ceil(24.0 / dz)));
    g.spacing = glm::dvec3(0.5, 0.5, dz);
    g.origin = glm::dvec3(-12.0, -12.0, 6.0 - dz * double(g.dims.z - 1)); // z from +6 down
    auto hu = [&](double z) {
        const double d = -z;
        if (d < 0) return -1000.0;
        if (d < outer) return outerHu;
        if (d < outer + diploe) return diploeHu;
        if (d < outer + diploe + inner) return innerHu;
        return 20.0;
    };
    std::vector<std::int16_t> v(g.voxelCount());
    for (int k = 0; k < g.dims.z; ++k) {
        const double z = g.indexToPatient({0, 0, k}).z;
        double s = 0;
        for (int q = 0; q < 16; ++q) s += hu(z + dz * ((q + 0.5) / 16.0 - 0.5));
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) v[g.linearIndex(i, j, k)] = std::int16_t(std::lround(s / 16.0));
    }
    return Image(g, std::move(v), Modality::CT);
}

} // namespace

TEST(BoneMaterial, FieldFromCtTellsTablesFromDiploe) {
    const Image ct = skullSlab(0.5, 2.5, 3.0, 2.0);
    const BoneField f(ct);
    auto at = [&](double depth) { return f.hardness({0.0, 0.0, -depth}); };
    EXPECT_GT(at(1.2), 0.95);  // outer table
    EXPECT_LT(at(4.0), 0.05);  // diploë
    EXPECT_GT(at(6.5), 0.95);  // inner table
    // The outer surface's voxel (half air: its HU reads ~200) is as hard as the table below it.
    EXPECT_GT(f.hardness({0.0, 0.0, -0.1}), 0.9);
    // A CT without diploë (thin skull, all cortical) is hard throughout.
    const BoneField thin(skullSlab(0.5, 3.0, 0.0, 0.0));
    EXPECT_GT(thin.hardness({0.0, 0.0, -1.5}), 0.95);
}

TEST(BoneMaterial, ForceOverDepthShowsBothTablesAndTheDiploeAndBreakThrough) {
    // A skull of 2.5 mm outer table, 4 mm diploë, 2 mm inner table, on isotropic 0.5 mm voxels and
    // on CT-like 1.5 mm slices; burrs narrower than the diploë (a wider round head still rests on
    // the outer table's rim while its tip is in the diploë, so it feels no drop: physics, not a
    // defect). The hand feeds at 1 mm/s, a firm push.
    struct Case { double dz; std::size_t burr; };
    for (const Case c : {Case{0.5, 1}, Case{0.5, 2}, Case{1.5, 1}, Case{1.5, 2}, Case{1.5, 7}}) {
        BoneField bone(skullSlab(c.dz, 2.5, 4.0, 2.0));
        const BurrSpec& b = standardBurr(c.burr);
        PlungeOptions o;
        o.entry = {0.0, 0.0, 5.0};
        o.target = {0.0, 0.0, -20.0};
        o.speedMmS = 1.0;
        o.limitS = 30.0;
        o.pastInnerMm = 0.5 * b.diameterMm + 0.5; // the head's widest part through the inner table
        const PlungeResult r = plungeBurr(bone, b.geometry(), o);
        std::printf("%.1f mm slices, %s: %s\n", c.dz, b.name.c_str(), r.summary().c_str());
        ASSERT_EQ(r.layers.size(), 3u) << r.summary();
        EXPECT_TRUE(r.layers[0].cortical && !r.layers[1].cortical && r.layers[2].cortical);
        EXPECT_NEAR(r.layers[1].fromMm, 2.5, 1.2 * c.dz); // the slices blur the boundaries
        EXPECT_NEAR(r.layers[2].fromMm, 6.5, 1.2 * c.dz);
        ASSERT_TRUE(r.through) << b.name << ": " << r.summary();
        EXPECT_GT(r.diploeS, 0.0);
        EXPECT_LT(r.diploeS, r.throughS);
        // Higher, lower, higher: each table asks at least three times the diploë's force.
        EXPECT_GT(r.layers[0].meanForceN, 3.0 * r.layers[1].meanForceN) << b.name;
        EXPECT_GT(r.layers[2].meanForceN, 3.0 * r.layers[1].meanForceN) << b.name;
        // The tables are felt (over 0.3 N at this feed), within the clamp.
        EXPECT_GT(r.layers[0].meanForceN, 0.3) << b.name;
        EXPECT_LT(r.layers[0].peakForceN, 3.9) << b.name;
        // Break-through: once through the inner table the force falls away.
        EXPECT_LT(r.samples.back().forceN, 0.5 * r.layers[2].peakForceN) << b.name;
    }
}

TEST(BoneMaterial, CorticalBoneCutsSlowerThanCancellousAtTheSameForce) {
    // The same plunge into all-cortical and all-cancellous slabs: the hand feels more in the
    // cortical one (at the same feed), and both are cut through (the rate only slows the burr).
    auto run = [](double hu) {
        BoneField bone(skullSlab(0.5, 5.0, 0.0, 0.0, hu, hu, hu));
        PlungeOptions o;
        o.entry = {0.0, 0.0, 5.0};
        o.target = {0.0, 0.0, -20.0};
        o.speedMmS = 1.0;
        o.limitS = 30.0;
        return plungeBurr(bone, standardBurr(2).geometry(), o);
    };
    const PlungeResult cortical = run(1500), cancellous = run(600);
    std::printf("cortical: %s\ncancellous: %s\n", cortical.summary().c_str(), cancellous.summary().c_str());
    ASSERT_TRUE(cortical.through && cancellous.through);
    EXPECT_GT(cortical.layers[0].meanForceN, 4.0 * cancellous.layers[0].meanForceN);
    EXPECT_GE(cortical.throughS, cancellous.throughS);
}
