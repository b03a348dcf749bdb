// SPDX-License-Identifier: GPL-2.0-or-later
// TLED FEM on the CPU backend: kernel identities, validation against analytic mechanics, and the
// extremes (time steps at/above critical, inverted elements, 90 % compression, ν = 0.49, slivers).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include "simulation/fem/tled.h"
#include "simulation/fem/validation.h"

using namespace trephine;
using namespace trephine::fem;

namespace {

glm::mat3 randomRotation(std::mt19937& rng) {
    std::uniform_real_distribution<float> u(-1, 1);
    glm::vec3 axis(u(rng), u(rng), u(rng));
    return glm::mat3(glm::rotate(glm::mat4(1.0f), 3.0f * u(rng), glm::normalize(axis + glm::vec3(1e-3f))));
}

std::vector<int> nodesWhere(const TetMesh& m, auto pred) {
    std::vector<int> out;
    for (std::size_t i = 0; i < m.positions.size(); ++i)
        if (pred(m.positions[i])) out.push_back(int(i));
    return out;
}

/// Symmetry-plane constraints that leave a box free to expand laterally: x=0 plane fixed in x,
/// y=0 in y, z=0 in z. With them, a uniaxial load gives an exactly homogeneous state.
void symmetryPlanes(TledSolver& s, const TetMesh& m) {
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        const glm::vec3 p = m.positions[i];
        unsigned mask = 0;
        if (std::abs(p.x) < 1e-4f) mask |= kConstrainX;
        if (std::abs(p.y) < 1e-4f) mask |= kConstrainY;
        if (std::abs(p.z) < 1e-4f) mask |= kConstrainZ;
        if (mask) s.prescribe(int(i), p, mask);
    }
}

FemOptions damped(MaterialModel model, float alpha) {
    FemOptions o;
    o.stress.model = model;
    o.dampingAlpha = alpha;
    return o;
}

} // namespace

TEST(TledKernels, RotationVariantSvdReconstructsAnyF) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-2, 2);
    for (int t = 0; t < 2000; ++t) {
        glm::mat3 F;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) F[c][r] = u(rng);
        if (t % 7 == 0) F[2] = F[0] * 0.5f + F[1] * 0.25f; // rank 2
        if (t % 11 == 0) F = glm::mat3(0.0f), F[0][0] = 1.0f; // rank 1
        if (t % 13 == 0) F = glm::mat3(1.0f) * (1.0f + 1e-4f * u(rng)); // nearly identity: repeated σ
        glm::mat3 U, V;
        glm::vec3 s;
        rotationVariantSvd(F, U, s, V);
        const glm::mat3 R = U * glm::mat3(s.x, 0, 0, 0, s.y, 0, 0, 0, s.z) * glm::transpose(V);
        float err = 0, norm = 1e-6f;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) err = std::max(err, std::abs(R[c][r] - F[c][r])), norm = std::max(norm, std::abs(F[c][r]));
        EXPECT_LT(err / norm, 2e-4f) << "trial " << t;
        EXPECT_NEAR(glm::determinant(U), 1.0f, 1e-3f);
        EXPECT_NEAR(glm::determinant(V), 1.0f, 1e-3f);
        EXPECT_GE(s.x, s.y - 1e-5f);
        EXPECT_GE(s.y, std::abs(s.z) - 1e-4f * norm);
        if (glm::determinant(F) < -1e-3f) EXPECT_LT(s.z, 0.0f) << "inversion shows as a negative σ₃";
    }
}

TEST(TledKernels, ForcesVanishAtRestUnderRigidMotionAndSumToZero) {
    std::mt19937 rng(11);
    const glm::vec3 X[4] = {{0, 0, 0}, {1e-3f, 0, 0}, {0, 1e-3f, 0}, {0, 0, 1e-3f}};
    const glm::mat3 DmInv = glm::inverse(glm::mat3(X[1] - X[0], X[2] - X[0], X[3] - X[0]));
    const float V0 = 1e-9f / 6.0f;
    const Lame m = lameFromYoung(3000.0f, 0.45f);
    for (MaterialModel model : {MaterialModel::StVenantKirchhoff, MaterialModel::NeoHookean}) {
        StressSettings st;
        st.model = model;
        for (int t = 0; t < 50; ++t) {
            const glm::mat3 R = randomRotation(rng);
            const glm::vec3 d(1e-3f * float(t), -2e-3f, 5e-4f);
            glm::vec3 x[4], u[4]; // positions and displacements
            for (int a = 0; a < 4; ++a) x[a] = R * X[a] + d, u[a] = x[a] - X[a];
            const ElementForces f = elementForces(u[0], u[1], u[2], u[3], DmInv, V0, m, st);
            // Float rounding of the rotated positions alone is a strain of ~1e-7 (forces ~1e-9 N with
            // g++, up to 1.1e-8 N with clang's operation order); a strain of 1e-3 gives ~3e-6 N,
            // a hundred times the bound.
            for (int a = 0; a < 4; ++a) EXPECT_LT(glm::length(f.f[a]), 3e-8f) << "rigid motion gives no force";
            // A general deformation: forces sum to zero and their moment about the origin too.
            std::uniform_real_distribution<float> uni(-2e-4f, 2e-4f);
            for (int a = 0; a < 4; ++a) {
                const glm::vec3 du(uni(rng), uni(rng), uni(rng));
                x[a] += du, u[a] += du;
            }
            const ElementForces g = elementForces(u[0], u[1], u[2], u[3], DmInv, V0, m, st);
            glm::vec3 sum(0), moment(0);
            float scale = 0;
            for (int a = 0; a < 4; ++a) sum += g.f[a], moment += glm::cross(x[a], g.f[a]), scale += glm::length(g.f[a]);
            EXPECT_LT(glm::length(sum), 1e-5f * scale);
            EXPECT_LT(glm::length(moment), 1e-5f * scale * 1e-3f);
        }
    }
}

TEST(TledKernels, ForcesAreMinusTheEnergyGradient) {
    // f_a = −∂(V0 W)/∂x_a, checked by central finite differences in double-checked float.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-0.15f, 0.15f);
    const glm::vec3 X[4] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.2f, 0.3f, 1}};
    const glm::mat3 DmInv = glm::inverse(glm::mat3(X[1] - X[0], X[2] - X[0], X[3] - X[0]));
    const float V0 = glm::determinant(glm::mat3(X[1] - X[0], X[2] - X[0], X[3] - X[0])) / 6.0f;
    const Lame m = lameFromYoung(10.0f, 0.3f);
    for (MaterialModel model : {MaterialModel::StVenantKirchhoff, MaterialModel::NeoHookean}) {
        StressSettings st;
        st.model = model;
        st.invertible = 0;
        for (int t = 0; t < 20; ++t) {
            glm::vec3 x[4]; // displacements
            for (int a = 0; a < 4; ++a) x[a] = glm::vec3(u(rng), u(rng), u(rng));
            const ElementForces f = elementForces(x[0], x[1], x[2], x[3], DmInv, V0, m, st);
            for (int a = 0; a < 4; ++a)
                for (int k = 0; k < 3; ++k) {
                    const float h = 1e-3f;
                    glm::vec3 xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
                    xp[a][k] += h;
                    xm[a][k] -= h;
                    const float Wp = V0 * strainEnergyDensity(deformationGradient(xp[0], xp[1], xp[2], xp[3], DmInv), m, model);
                    const float Wm = V0 * strainEnergyDensity(deformationGradient(xm[0], xm[1], xm[2], xm[3], DmInv), m, model);
                    EXPECT_NEAR(f.f[a][k], -(Wp - Wm) / (2 * h), 2e-2f * (1.0f + std::abs(f.f[a][k])));
                }
        }
    }
}

TEST(TledKernels, InvertibleStressMatchesTheDirectOneAwayFromInversion) {
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> u(-0.2f, 0.2f);
    const Lame m = lameFromYoung(1000.0f, 0.4f);
    for (MaterialModel model : {MaterialModel::StVenantKirchhoff, MaterialModel::NeoHookean}) {
        for (int t = 0; t < 200; ++t) {
            glm::mat3 F(1.0f);
            for (int c = 0; c < 3; ++c)
                for (int r = 0; r < 3; ++r) F[c][r] += u(rng);
            StressSettings direct, svd;
            direct.model = svd.model = model;
            direct.invertible = 0;
            svd.invertJ = 10.0f; // force the diagonalised path
            svd.clampSigma = 0.0f;
            const glm::mat3 a = firstPiola(F, m, direct), b = firstPiola(F, m, svd);
            for (int c = 0; c < 3; ++c)
                for (int r = 0; r < 3; ++r) EXPECT_NEAR(a[c][r], b[c][r], 2e-3f * (1.0f + std::abs(a[c][r])));
        }
    }
}

TEST(TledModel, LumpedMassCriticalStepAndLayouts) {
    TetMesh mesh = makeBoxMesh(3, 2, 2, glm::vec3(30, 20, 20));
    Tissue tis;
    const TledModel m = buildTledModel(mesh, {tis});
    double mass = 0;
    for (float x : m.mass) mass += x;
    EXPECT_NEAR(mass, tis.density * 30e-3 * 20e-3 * 20e-3, 1e-6 * mass);
    EXPECT_GT(m.criticalTimeStep, 0.0f);
    // Every corner has a slot; ELL wastes at least as much as sliced ELL.
    EXPECT_EQ(m.incidence.size(), m.tets.size() * 4);
    // On a mesh of realistic size the sliced layout wastes less than the reference's matrix (on
    // a tiny one the last slice's padding lanes can dominate).
    const TledModel big = buildTledModel(makeBoxMesh(12, 12, 12, glm::vec3(30)), {tis});
    EXPECT_LT(big.slotCount(Assembly::SlicedEll), big.slotCount(Assembly::Ell));
    EXPECT_GE(m.slotCount(Assembly::SlicedEll), m.tets.size() * 4);
    std::vector<int> used(m.slotCount(Assembly::SlicedEll), 0);
    for (int s : m.slicedSlot) ++used[std::size_t(s)];
    EXPECT_EQ(*std::max_element(used.begin(), used.end()), 1) << "no two corners share a slot";
    TetMesh bad = mesh;
    std::swap(bad.tets[0].x, bad.tets[0].y);
    EXPECT_THROW(buildTledModel(bad, {tis}), Error);
    EXPECT_THROW(buildTledModel(mesh, {Tissue{3000, 0.5f, 1040}}), Error);
}

TEST(TledModel, TiledAssemblyHoldsEveryCornerOnceAndFewerPartialsThanCorners) {
    // The tiled layout: every corner of a tile in exactly one of its partials, a partial's corners
    // all of one node and in element order, a node's partials its own and in tile order; and the
    // point of it, far fewer partials than corners (a short last tile included: 9,504 tets).
    const TetMesh mesh = makeBoxMesh(12, 12, 11, glm::vec3(30, 30, 27.5f));
    const TledModel m = buildTledModel(mesh, {Tissue{}});
    const std::size_t E = m.tets.size(), N = m.restPositions.size(), tiles = (E + kTileElements - 1) / kTileElements;
    ASSERT_EQ(m.tileOffset.size(), tiles + 1);
    ASSERT_NE(E % kTileElements, 0u) << "the last tile is short";
    const std::size_t P = m.slotCount(Assembly::Tiled);
    ASSERT_EQ(m.partialCornerOffset.size(), P + 1);
    ASSERT_EQ(m.nodePartial.size(), P);
    ASSERT_EQ(m.partialCorner.size(), E * 4);
    std::vector<int> partialNode(P, -1);
    for (std::size_t t = 0; t < tiles; ++t) {
        const std::size_t e0 = t * kTileElements, n0 = std::min(E, e0 + kTileElements) - e0;
        std::vector<int> seen(n0 * 4, 0);
        for (int p = m.tileOffset[t]; p < m.tileOffset[t + 1]; ++p) {
            ASSERT_LT(m.partialCornerOffset[std::size_t(p)], m.partialCornerOffset[std::size_t(p) + 1]) << "partial " << p << " is empty";
            for (int k = m.partialCornerOffset[std::size_t(p)]; k < m.partialCornerOffset[std::size_t(p) + 1]; ++k) {
                const int c = m.partialCorner[std::size_t(k)];
                ASSERT_GE(c, 0);
                ASSERT_LT(std::size_t(c), n0 * 4) << "tile " << t;
                ++seen[std::size_t(c)];
                const int node = m.tets[e0 + std::size_t(c / 4)][c % 4];
                if (k == m.partialCornerOffset[std::size_t(p)]) partialNode[std::size_t(p)] = node;
                else {
                    EXPECT_EQ(node, partialNode[std::size_t(p)]) << "partial " << p << " mixes nodes";
                    EXPECT_GT(c, m.partialCorner[std::size_t(k) - 1]) << "partial " << p << " out of element order";
                }
            }
        }
        for (std::size_t c = 0; c < seen.size(); ++c) ASSERT_EQ(seen[c], 1) << "tile " << t << " corner " << c;
    }
    ASSERT_EQ(m.nodePartialOffset.size(), N + 1);
    for (std::size_t n = 0; n < N; ++n) {
        ASSERT_LT(m.nodePartialOffset[n], m.nodePartialOffset[n + 1]) << "node " << n << " has no partial";
        for (int k = m.nodePartialOffset[n]; k < m.nodePartialOffset[n + 1]; ++k) {
            EXPECT_EQ(partialNode[std::size_t(m.nodePartial[std::size_t(k)])], int(n));
            if (k > m.nodePartialOffset[n]) EXPECT_GT(m.nodePartial[std::size_t(k)], m.nodePartial[std::size_t(k) - 1]);
        }
    }
    const double perCorner = double(P) / double(4 * E);
    std::printf("tiles of %d: %zu partials for %zu corners (%.2f a corner), %.2f partials a node\n", kTileElements, P, 4 * E, perCorner,
                double(P) / double(N));
    EXPECT_LT(perCorner, 0.5);
}

TEST(TledSolver, AllAssemblyMethodsAgree) {
    TetMesh mesh = makeBoxMesh(4, 3, 3, glm::vec3(20, 15, 15));
    std::vector<std::vector<glm::vec3>> results;
    for (Assembly a : {Assembly::Gather, Assembly::Atomic, Assembly::Ell, Assembly::SlicedEll, Assembly::Tiled}) {
        FemOptions o = damped(MaterialModel::NeoHookean, 20.0f);
        o.assembly = a;
        TledSolver s(mesh, {Tissue{}}, o);
        s.fixNodes(nodesWhere(mesh, [](glm::vec3 p) { return p.x < 1e-3f; }));
        for (int n : nodesWhere(mesh, [](glm::vec3 p) { return p.x > 19.99f; })) s.setExternalForce(n, {0, 0, -2e-4f});
        ASSERT_TRUE(s.step(300)) << s.status();
        results.push_back(s.positionsMm());
    }
    float maxDisp = 0;
    for (std::size_t i = 0; i < results[0].size(); ++i) maxDisp = std::max(maxDisp, glm::length(results[0][i] - mesh.positions[i]));
    EXPECT_GT(maxDisp, 0.05f) << "the tip moved";
    // Gather, ELL and sliced ELL sum in the same order, the tiles in element order grouped by
    // tile: equal to rounding. Atomics sum in whatever order threads arrive: equal to a small
    // fraction of the motion.
    for (std::size_t r = 1; r < results.size(); ++r)
        for (std::size_t i = 0; i < results[0].size(); ++i)
            EXPECT_LT(glm::length(results[r][i] - results[0][i]), (r == 1 ? 1e-3f : 1e-5f) * maxDisp) << "method " << r << " node " << i;
}

TEST(TledValidation, SmallStrainUniaxialCompressionMatchesHookeWithin1Percent) {
    const float L = 10.0f, eps = 1e-3f, E = 3000.0f, nu = 0.45f;
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(L));
    for (MaterialModel model : {MaterialModel::StVenantKirchhoff, MaterialModel::NeoHookean}) {
        TledSolver s(mesh, {Tissue{E, nu, 1040}}, damped(model, 400.0f));
        symmetryPlanes(s, mesh);
        const std::vector<int> top = nodesWhere(mesh, [&](glm::vec3 p) { return p.z > L - 1e-3f; });
        for (int n : top) {
            glm::vec3 p = mesh.positions[std::size_t(n)];
            p.z = L * (1.0f - eps);
            s.prescribe(n, p, kConstrainZ | (std::abs(p.x) < 1e-4f ? kConstrainX : 0u) | (std::abs(p.y) < 1e-4f ? kConstrainY : 0u));
        }
        ASSERT_TRUE(s.advance(0.3)) << s.status();
        // The tissue pushes the held top nodes up (+z): that is the compressive stress × area.
        const float stress = s.reactionForce(top).z / (L * L * 1e-6f); // Pa
        EXPECT_NEAR(stress, E * eps, 0.01f * E * eps) << toString(Assembly::Gather) << " model " << int(model);
        // Lateral expansion: −ν ε.
        const auto p = s.positionsMm();
        const int corner = nodesWhere(mesh, [&](glm::vec3 q) { return q.x > L - 1e-3f && q.y > L - 1e-3f && q.z > L - 1e-3f; })[0];
        EXPECT_NEAR((p[std::size_t(corner)].x - L) / L, nu * eps, 0.02f * nu * eps);
    }
}

TEST(TledValidation, HeterogeneousTissueStrainsInverselyToStiffness) {
    // Two layers in series along z (labels 0 and 1, E ratio 4): under the same stress the soft
    // layer strains four times more. ν = 0, so the layers' lateral expansions do not interact.
    const float L = 10.0f;
    TetMesh mesh = makeBoxMesh(2, 2, 4, glm::vec3(L, L, 2 * L));
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        float zc = 0;
        for (int a = 0; a < 4; ++a) zc += mesh.positions[std::size_t(mesh.tets[t][a])].z / 4;
        mesh.labels[t] = zc > L ? 1 : 0;
    }
    TledSolver s(mesh, {Tissue{4000, 0.0f, 1040}, Tissue{1000, 0.0f, 1040}}, damped(MaterialModel::NeoHookean, 300.0f));
    symmetryPlanes(s, mesh);
    for (int n : nodesWhere(mesh, [&](glm::vec3 p) { return p.z > 2 * L - 1e-3f; })) {
        glm::vec3 p = mesh.positions[std::size_t(n)];
        p.z -= 0.02f;
        s.prescribe(n, p, kConstrainZ);
    }
    ASSERT_TRUE(s.advance(0.4)) << s.status();
    const auto p = s.positionsMm();
    const int mid = nodesWhere(mesh, [&](glm::vec3 q) { return q.x < 1e-3f && q.y < 1e-3f && std::abs(q.z - L) < 1e-3f; })[0];
    const float stiffStrain = -(p[std::size_t(mid)].z - L) / L;
    const float softStrain = -((2 * L - 0.02f) - p[std::size_t(mid)].z - L) / L;
    EXPECT_NEAR(softStrain / stiffStrain, 4.0f, 0.04f);
}

/// Linear tetrahedra converge to Euler–Bernoulli from below: each refinement deflects more, stays
/// below the beam theory, and the error falls at an observed order ≥ 0.8.
void expectConvergesFromBelow(const std::vector<CantileverResult>& r) {
    for (std::size_t i = 1; i < r.size(); ++i) {
        EXPECT_LT(r[i].tipDeflectionMm, r[i].eulerBernoulliMm) << "converges from below";
        EXPECT_GT(r[i].tipDeflectionMm, r[i - 1].tipDeflectionMm);
        const double order = std::log(r[i - 1].relativeError() / r[i].relativeError()) /
                             std::log(double(r[i].elementsThroughThickness) / r[i - 1].elementsThroughThickness);
        EXPECT_GT(order, 0.8) << "observed convergence order between " << r[i - 1].elementsThroughThickness << " and "
                              << r[i].elementsThroughThickness;
    }
}

TEST(TledValidation, CantileverConvergesFromBelowOnCoarseMeshes) {
    // The default tier's variant of the convergence study below (scripts/test --full): the same
    // properties on 2, 3 and 4 elements through the thickness (480 … 3,840 tets): below
    // Euler–Bernoulli, rising with refinement at an order ≥ 0.8.
    std::vector<CantileverResult> r;
    for (int n : {2, 3, 4}) {
        r.push_back(solveCantilever(n));
        ASSERT_TRUE(r.back().ok);
        std::printf("cantilever %d elements through thickness (%zu tets): tip %.5f mm, Euler-Bernoulli %.5f mm, error %.2f %%\n", n,
                    r.back().tets, r.back().tipDeflectionMm, r.back().eulerBernoulliMm, 100 * r.back().relativeError());
    }
    expectConvergesFromBelow(r);
}

// A long study (2 min alone on 2 cores, 5 under load): scripts/test --full runs it (suites named
// *Study); the default tier checks the same properties on coarse meshes above.
TEST(TledValidationStudy, CantileverTipDeflectionConvergesToEulerBernoulli) {
    // Linear tetrahedra are stiff in bending (shear locking): they converge to Euler–Bernoulli
    // from below. 3, 6 and 9 elements through the thickness (1,620 … 43,740 tets): the error falls
    // at an order ≥ 0.8 and the finest is within 5 %. (bench_fem --validate repeats it at 8–16
    // elements on the GPU.)
    std::vector<CantileverResult> r;
    for (int n : {3, 6, 9}) {
        r.push_back(solveCantilever(n));
        ASSERT_TRUE(r.back().ok);
        std::printf("cantilever %d elements through thickness (%zu tets): tip %.5f mm, Euler-Bernoulli %.5f mm, error %.2f %%, "
                    "residual %.2e\n",
                    n, r.back().tets, r.back().tipDeflectionMm, r.back().eulerBernoulliMm, 100 * r.back().relativeError(), r.back().residual);
    }
    expectConvergesFromBelow(r);
    EXPECT_LT(r.back().relativeError(), 0.05);
}

/// Total energy at step n measured the way leapfrog-type integrators conserve it: strain energy
/// at x_n plus ½ Σ m v_{n−½}·v_{n+½}. (The half-step velocity alone lags the positions by dt/2
/// and shows a spurious oscillation of order ω·dt.) Advances the solver by one step.
double centredEnergy(TledSolver& s) {
    const double strain = s.energy().strain;
    FemState a, b;
    s.backend().getState(a);
    const float dt = s.timeStep();
    std::vector<glm::dvec3> vMinus(a.u.size());
    for (std::size_t i = 0; i < a.u.size(); ++i)
        vMinus[i] = s.options().integrator == Integrator::SemiImplicitEuler ? a.aux[i] : (a.u[i] - a.aux[i]) / double(dt);
    EXPECT_TRUE(s.step(1));
    s.backend().getState(b);
    double kinetic = 0;
    for (std::size_t i = 0; i < a.u.size(); ++i)
        kinetic += 0.5 * s.model().mass[i] * glm::dot(vMinus[i], (b.u[i] - a.u[i]) / double(dt));
    return strain + kinetic;
}

TEST(TledValidation, EnergyIsConservedWithoutDamping) {
    // A free cube released from a 2 % stretch: no damping, 10,000 steps at 0.3 × the critical
    // step; kinetic + strain energy stays within 1 % of its initial value.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    for (Integrator integ : {Integrator::CentralDifference, Integrator::SemiImplicitEuler}) {
        FemOptions o = damped(MaterialModel::NeoHookean, 0.0f);
        o.integrator = integ;
        o.safety = 0.3f;
        o.adaptiveStep = false;
        TledSolver s(mesh, {Tissue{}}, o);
        FemState st;
        s.backend().getState(st);
        for (std::size_t i = 0; i < st.u.size(); ++i) st.u[i] = glm::dvec3(0.02 * s.model().restPositions[i].x, 0, 0);
        if (integ == Integrator::CentralDifference) st.aux = st.u;
        s.backend().setState(st);
        const double e0 = centredEnergy(s);
        ASSERT_GT(e0, 0);
        double lo = e0, hi = e0;
        for (int i = 0; i < 100; ++i) {
            ASSERT_TRUE(s.step(99)) << s.status();
            const double e = centredEnergy(s);
            lo = std::min(lo, e), hi = std::max(hi, e);
        }
        EXPECT_LT((hi - e0) / e0, 0.01) << int(integ);
        EXPECT_LT((e0 - lo) / e0, 0.01) << int(integ);
        EXPECT_GE(s.simulatedTime(), 10000 * s.timeStep() * 0.999);
    }
}

TEST(TledExtremes, TimeStepAboveCriticalIsRefusedBeforeNaNSpreads) {
    // Pass: at 3× the critical step the solver refuses (returns false, status says why), the
    // state is rolled back and stays finite; at the critical step itself it never produces NaN.
    TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    const float crit = buildTledModel(mesh, {Tissue{}}).criticalTimeStep;
    for (float factor : {3.0f, 1.0f}) {
        FemOptions o = damped(MaterialModel::NeoHookean, 0.0f);
        o.timeStep = factor * crit;
        o.adaptiveStep = false; // the refusal itself is under test
        TledSolver s(mesh, {Tissue{}}, o);
        FemState st;
        s.backend().getState(st);
        std::mt19937 rng(1);
        std::uniform_real_distribution<float> u(-1e-5f, 1e-5f);
        for (auto& x : st.u) x += glm::dvec3(u(rng), u(rng), u(rng)); // excite every mode
        st.aux = st.u;
        s.backend().setState(st);
        bool refused = false;
        for (int i = 0; i < 200 && !refused; ++i) refused = !s.step(20);
        for (const auto& p : s.positionsMm()) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
        if (factor > 2) {
            EXPECT_TRUE(refused) << "an unstable step must be caught";
            EXPECT_NE(s.status().find("refused"), std::string::npos) << s.status();
        }
    }
}

TEST(TledExtremes, InvertedElementsRecover) {
    // Pass: a node pushed through its opposite face (several elements inverted) returns with all
    // elements positively oriented after damped steps; no NaN.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    for (MaterialModel model : {MaterialModel::NeoHookean, MaterialModel::StVenantKirchhoff}) {
        TledSolver s(mesh, {Tissue{}}, damped(model, 200.0f));
        FemState st;
        s.backend().getState(st);
        const int centreish = nodesWhere(mesh, [](glm::vec3 p) {
            return std::abs(p.x - 10.0f / 3) < 1e-3f && std::abs(p.y - 10.0f / 3) < 1e-3f && std::abs(p.z - 10.0f / 3) < 1e-3f;
        })[0];
        st.u[std::size_t(centreish)] += glm::dvec3(4e-3, 4e-3, 4e-3); // 4 mm: past its neighbours
        st.aux = st.u;
        s.backend().setState(st);
        ASSERT_GT(s.inversionReport().second, 0) << "the setup inverts elements";
        ASSERT_TRUE(s.advance(0.5)) << s.status();
        const auto [minJ, inverted] = s.inversionReport();
        EXPECT_EQ(inverted, 0) << "model " << int(model);
        EXPECT_GT(minJ, 0.5f);
    }
}

TEST(TledExtremes, NinetyPercentCompressionHoldsAndRecovers) {
    // Pass: the top of a cube is driven down to 10 % of its height and held: no NaN, the reaction
    // grows monotonically with compression; released, the cube returns to its rest height within 1 %.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    TledSolver s(mesh, {Tissue{}}, damped(MaterialModel::NeoHookean, 300.0f));
    symmetryPlanes(s, mesh);
    const std::vector<int> top = nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; });
    float lastReaction = 0;
    for (int stage = 1; stage <= 9; ++stage) {
        // Quasi-static loading: each 10 % stage in 20 increments.
        for (int inc = 1; inc <= 20; ++inc) {
            const float z = 10.0f * (1.0f - 0.1f * (float(stage - 1) + float(inc) / 20.0f));
            for (int n : top) {
                glm::vec3 p = mesh.positions[std::size_t(n)];
                p.z = z;
                s.prescribe(n, p, kConstrainZ | (std::abs(p.x) < 1e-4f ? kConstrainX : 0u) | (std::abs(p.y) < 1e-4f ? kConstrainY : 0u));
            }
            ASSERT_TRUE(s.advance(0.004)) << "stage " << stage << ": " << s.status();
        }
        ASSERT_TRUE(s.advance(0.02)) << "stage " << stage << ": " << s.status();
        const float r = s.reactionForce(top).z; // the tissue pushes back up
        const auto [minJ, inverted] = s.inversionReport();
        std::printf("compression %d0 %%: reaction %.4g N, min det F %.3f, time step %.3g s\n", stage, r, minJ, s.timeStep());
        EXPECT_EQ(inverted, 0) << "stage " << stage;
        EXPECT_GT(r, lastReaction) << "stage " << stage;
        lastReaction = r;
    }
    for (const auto& p : s.positionsMm()) ASSERT_TRUE(std::isfinite(p.x + p.y + p.z));
    for (int n : top) {
        const glm::vec3 p = mesh.positions[std::size_t(n)];
        s.prescribe(n, p, (std::abs(p.x) < 1e-4f ? kConstrainX : 0u) | (std::abs(p.y) < 1e-4f ? kConstrainY : 0u));
    }
    ASSERT_TRUE(s.advance(0.5)) << s.status();
    const auto p = s.positionsMm();
    for (int n : top) EXPECT_NEAR(p[std::size_t(n)].z, 10.0f, 0.1f);
}

TEST(TledExtremes, NearlyIncompressibleTissueKeepsItsVolume) {
    // ν = 0.49: 10 % uniaxial compression changes the volume by well under 1 % (ν = 0.3: ~4 %),
    // with the automatically chosen (much smaller) time step.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    for (float nu : {0.49f, 0.3f}) {
        TledSolver s(mesh, {Tissue{3000, nu, 1040}}, damped(MaterialModel::NeoHookean, 300.0f));
        symmetryPlanes(s, mesh);
        for (int n : nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; })) {
            glm::vec3 p = mesh.positions[std::size_t(n)];
            p.z = 9.0f;
            s.prescribe(n, p, kConstrainZ | (std::abs(p.x) < 1e-4f ? kConstrainX : 0u) | (std::abs(p.y) < 1e-4f ? kConstrainY : 0u));
        }
        ASSERT_TRUE(s.advance(0.3)) << s.status();
        TetMesh deformed = mesh;
        deformed.positions = s.positionsMm();
        const double dv = deformed.totalVolume() / mesh.totalVolume() - 1.0;
        if (nu > 0.48f) EXPECT_LT(std::abs(dv), 0.01) << "nu " << nu;
        else EXPECT_GT(std::abs(dv), 0.02) << "nu " << nu;
    }
}

TEST(TledExtremes, SliversAreStableWithTheAutomaticStep) {
    // Pass: a mesh with a sliver (a tet 1e-3 as thick as its neighbours) runs 2000 steps under
    // load without NaN, with the critical step set by the sliver.
    TetMesh mesh = makeBoxMesh(2, 2, 2, glm::vec3(10));
    const std::size_t n0 = mesh.positions.size();
    mesh.positions.push_back({5.0f, 5.0f, 10.0f + 1e-3f}); // apex just above the top face centre
    const glm::ivec4 top = [&] {
        for (const auto& bf : mesh.boundaryFaces) {
            const glm::ivec4 t = mesh.tets[std::size_t(bf.tet)];
            bool allTop = true;
            for (int k = 0; k < 3; ++k) allTop &= mesh.positions[std::size_t(t[kTetFaces[bf.face][k]])].z > 9.99f;
            if (allTop) return glm::ivec4(t[kTetFaces[bf.face][0]], t[kTetFaces[bf.face][2]], t[kTetFaces[bf.face][1]], int(n0));
        }
        return glm::ivec4(-1);
    }();
    ASSERT_GE(top.x, 0);
    mesh.tets.push_back(top);
    mesh.labels.push_back(0);
    mesh.orientPositively();
    mesh.buildTopology();
    const TledModel model = buildTledModel(mesh, {Tissue{}});
    const TledModel plain = buildTledModel(makeBoxMesh(2, 2, 2, glm::vec3(10)), {Tissue{}});
    EXPECT_LT(model.criticalTimeStep, 0.01f * plain.criticalTimeStep);
    TledSolver s(mesh, {Tissue{}}, damped(MaterialModel::NeoHookean, 50.0f));
    s.fixNodes(nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; }));
    s.setExternalForce(int(n0), {1e-5f, 0, -1e-5f});
    ASSERT_TRUE(s.step(2000)) << s.status();
    for (const auto& p : s.positionsMm()) ASSERT_TRUE(std::isfinite(p.x + p.y + p.z));
}

TEST(TledSolver, SubstepsCoverTheHapticPeriod) {
    TledSolver s(makeBoxMesh(2, 2, 2, glm::vec3(10)), {Tissue{}}, FemOptions{});
    const int n = s.substepsFor(1e-3);
    EXPECT_GE(n * s.timeStep(), 1e-3 - 1e-9);
    EXPECT_LT((n - 1) * s.timeStep(), 1e-3);
    EXPECT_THROW(s.fixNodes({-1}), Error);
}

TEST(TledGuards, GuardedSolverFollowsTheEveryBatchOneWithAFractionOfTheGuards) {
    // Pass: a cube pressed 3 mm over 0.1 s in 1 ms batches and held 0.1 s, guarded every 10 ms
    // instead of every batch: within 1 % of the every-batch solver's displacements and reaction
    // force, with about 20 guards, none rolled back. The local reaction force (elements around the
    // nodes only) equals the sum of every element's forces on those nodes.
    TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    FemOptions every = damped(MaterialModel::NeoHookean, 150.0f);
    FemOptions guarded = every;
    guarded.guardIntervalS = 0.01;
    TledSolver a(mesh, {Tissue{}}, every), b(mesh, {Tissue{}}, guarded);
    const std::vector<int> bottom = nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; });
    const std::vector<int> top = nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f && p.x > 2 && p.x < 8 && p.y > 2 && p.y < 8; });
    ASSERT_FALSE(top.empty());
    for (TledSolver* s : {&a, &b}) {
        s->fixNodes(bottom);
        for (int ms = 1; ms <= 200; ++ms) {
            const float press = 3.0f * std::min(1.0f, float(ms) / 100.0f);
            for (int n : top) s->prescribe(n, mesh.positions[std::size_t(n)] - glm::vec3(0, 0, press));
            ASSERT_TRUE(s->advance(1e-3)) << s->status();
        }
    }
    EXPECT_EQ(a.guards(), 0);
    EXPECT_GE(b.guards(), 15);
    EXPECT_LE(b.guards(), 25);
    EXPECT_EQ(b.guardRollbacks(), 0);
    const auto da = a.displacementsMm(), db = b.displacementsMm();
    double worst = 0, biggest = 0;
    for (std::size_t v = 0; v < da.size(); ++v) {
        worst = std::max(worst, double(glm::length(da[v] - db[v])));
        biggest = std::max(biggest, double(glm::length(da[v])));
    }
    EXPECT_NEAR(biggest, 3.0, 1e-3);
    EXPECT_LT(worst, 0.01 * biggest) << "guarding every 10 ms moved a node by " << worst << " mm";
    const glm::vec3 fa = a.reactionForce(top), fb = b.reactionForce(top);
    EXPECT_GT(fa.z, 0.0f) << "the tissue pushes the tool back up";
    EXPECT_LT(glm::length(fa - fb), 0.01f * glm::length(fa));
    // The local reaction against every element's forces, and from the caller's displacements.
    std::vector<glm::vec3> all;
    b.backend().elasticForces(all);
    glm::dvec3 sum(0.0);
    for (int n : top) sum += glm::dvec3(all[std::size_t(n)]);
    EXPECT_LT(glm::length(glm::dvec3(fb) - sum), 1e-5 * glm::length(sum));
    EXPECT_LT(glm::length(b.reactionForce(top, db) - fb), 1e-3f * glm::length(fb));
    EXPECT_THROW(b.reactionForce({int(mesh.vertexCount())}), Error);
    EXPECT_THROW(b.reactionForce(top, std::vector<glm::vec3>(3)), Error);
}

TEST(TledGuards, FastCompressionBetweenGuardsTightensThem) {
    // Pass: a step just under the rest state's critical one, guards every 20 ms; the top is
    // driven down to 40 % of the height within 20 ms (the compressed elements' stable step falls
    // below the step the batches between guards take). A guard sees the margin gone and guards
    // every batch for a while (each re-estimates the step), like the every-batch solver: no
    // roll-back, nothing inverted, the step smaller, the shape within 2 % of the every-batch one.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    const std::vector<int> top = nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; });
    std::vector<std::vector<glm::vec3>> shapes;
    for (double interval : {0.0, 0.02}) {
        FemOptions o = damped(MaterialModel::NeoHookean, 50.0f);
        o.timeStep = 0.85f * buildTledModel(mesh, {Tissue{}}).criticalTimeStep;
        o.guardIntervalS = interval;
        TledSolver s(mesh, {Tissue{}}, o);
        symmetryPlanes(s, mesh); // free to bulge: a homogeneous compression
        for (int i = 0; i < 41; ++i) ASSERT_TRUE(s.advance(1e-3)) << s.status();
        for (int i = 0; i < 300; ++i) {
            const float h = 1.0f - 0.6f * std::min(1.0f, float(i + 1) / 20.0f);
            for (int n : top) {
                const glm::vec3 p = mesh.positions[std::size_t(n)];
                s.prescribe(n, p * glm::vec3(1, 1, h), kConstrainZ | (std::abs(p.x) < 1e-4f ? kConstrainX : 0u) | (std::abs(p.y) < 1e-4f ? kConstrainY : 0u));
            }
            ASSERT_TRUE(s.advance(1e-3)) << "call " << i << ": " << s.status();
        }
        if (interval > 0) {
            EXPECT_GE(s.guardTightenings(), 1);
            EXPECT_EQ(s.guardRollbacks(), 0);
        }
        EXPECT_LT(s.timeStep(), o.timeStep) << "compressed, the step is smaller";
        EXPECT_EQ(s.inversionReport().second, 0) << "guards every " << interval << " s";
        shapes.push_back(s.displacementsMm());
    }
    double worst = 0;
    for (std::size_t v = 0; v < shapes[0].size(); ++v) worst = std::max(worst, double(glm::length(shapes[0][v] - shapes[1][v])));
    EXPECT_LT(worst, 0.02 * 6.0) << "mm";
}

TEST(TledGuards, ABrokenStateIsRolledBackAtTheNextGuard) {
    // Pass: between guards (every 10 ms) the state is broken behind the solver's back (a NaN, as
    // a blown-up batch would leave): the unguarded batches do not look, the next guard does. It
    // rolls back to the last guarded state (finite, the same displacements), says so, counts it,
    // and the solver goes on.
    TetMesh mesh = makeBoxMesh(3, 3, 3, glm::vec3(10));
    FemOptions o = damped(MaterialModel::NeoHookean, 150.0f);
    o.guardIntervalS = 0.01;
    TledSolver s(mesh, {Tissue{}}, o);
    s.fixNodes(nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; }));
    const std::vector<int> top = nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; });
    for (int n : top) s.prescribe(n, mesh.positions[std::size_t(n)] - glm::vec3(0, 0, 1));
    long long guards = 0;
    for (int i = 0; i < 100 && (guards < 3 || s.guards() == guards); ++i) {
        guards = s.guards();
        ASSERT_TRUE(s.advance(1e-3)) << s.status();
    }
    ASSERT_GT(s.guards(), guards) << "a guard just ran";
    const std::vector<glm::vec3> guarded = s.displacementsMm();
    ASSERT_TRUE(s.advance(1e-3)); // unguarded
    FemState st;
    s.backend().getState(st);
    st.u[5] = glm::dvec3(std::nan(""));
    s.backend().setState(st);
    bool said = false;
    for (int i = 0; i < 12 && s.guardRollbacks() == 0; ++i) {
        ASSERT_TRUE(s.advance(1e-3)) << s.status();
        said = s.status().find("rolled back") != std::string::npos && s.status().find("non-finite") != std::string::npos;
    }
    EXPECT_EQ(s.guardRollbacks(), 1);
    EXPECT_TRUE(said) << s.status();
    for (const auto& p : s.positionsMm()) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    // One every-batch batch on from the guarded state: close to it (the body was nearly settled).
    const std::vector<glm::vec3> now = s.displacementsMm();
    for (std::size_t v = 0; v < now.size(); ++v) EXPECT_LT(glm::length(now[v] - guarded[v]), 0.05f) << "node " << v;
    for (int i = 0; i < 100; ++i) ASSERT_TRUE(s.advance(1e-3)) << s.status();
    EXPECT_EQ(s.guardRollbacks(), 1);
}

// ---- The guards and the contact read-back on the backend (one pass where the state lives) ------

namespace {
/// u = (s − 1)·X: every element at F = s·I (a uniform stretch or compression about the origin).
FemState uniformStretch(const TledModel& m, double s, const glm::dvec3& velocity, double dt) {
    FemState st;
    for (const glm::vec3& X : m.restPositions) {
        const glm::dvec3 u = (s - 1.0) * glm::dvec3(X);
        st.u.push_back(u);
        st.aux.push_back(u - velocity * dt); // central difference: the previous displacement
    }
    return st;
}
} // namespace

TEST(TledGuards, TheBackendsGuardPassIsTheAnalyticStateOfAUniformCompression) {
    // Pass: at F = 0.8·I everywhere, moving at 2 mm/s, the backend's one guard pass gives the
    // neo-Hookean energy W(0.8 I)·V (analytic), the kinetic energy ½·M·v², no inverted element,
    // the stable step of the compressed state (σ = 0.8: tangent stiffness from the formula), and
    // the same pass on a snapshot; mirrored (F = diag(−1, 1, 1)) every element counts as inverted;
    // a NaN is one non-finite node; with the bottom prescribed at rest, the probe is the energy
    // of the state with the bottom moved there.
    const TetMesh mesh = makeBoxMesh(4, 3, 3, glm::vec3(12, 9, 9));
    FemOptions o = damped(MaterialModel::NeoHookean, 0.0f);
    TledSolver solver(mesh, {Tissue{}}, o);
    FemBackend& b = solver.backend();
    const TledModel& m = solver.model();
    const double dt = 1e-4, s = 0.8;
    const glm::dvec3 v(0.002, 0, 0);
    b.setState(uniformStretch(m, s, v, dt));
    GuardQuery q;
    q.dt = dt;
    const GuardSums g = b.guard(q);
    const Lame l = m.lame[0];
    const double J = s * s * s, lnJ = std::log(J);
    const double W = 0.5 * l.mu * (3 * s * s - 3) - l.mu * lnJ + 0.5 * l.lambda * lnJ * lnJ;
    double V = 0, M = 0, restMin = 1e30;
    for (float x : m.volume) V += x;
    for (float x : m.mass) M += x;
    for (float x : m.elementCriticalStep) restMin = std::min(restMin, double(x));
    EXPECT_NEAR(g.strain, W * V, 1e-4 * W * V);
    EXPECT_NEAR(g.kinetic, 0.5 * M * glm::dot(v, v), 1e-6 * 0.5 * M * glm::dot(v, v));
    EXPECT_EQ(g.inverted, 0);
    EXPECT_EQ(g.nonFinite, 0);
    const double tangent = l.mu * (1 + 1 / (s * s)) + l.lambda * (1 - lnJ) / (s * s);
    const double factor = std::min(1.0, s / std::sqrt(tangent / (l.lambda + 2 * l.mu)));
    EXPECT_LT(factor, 0.9);
    EXPECT_NEAR(g.criticalStep, restMin * factor, 1e-4 * restMin);
    EXPECT_FLOAT_EQ(g.scaledStep, g.criticalStep) << "no dynamic mass scaling yet";
    b.saveSnapshot(Snapshot::Checkpoint);
    FemState mirrored = uniformStretch(m, 1.0, glm::dvec3(0), dt);
    for (std::size_t n = 0; n < mirrored.u.size(); ++n) mirrored.u[n].x = mirrored.aux[n].x = -2.0 * double(m.restPositions[n].x);
    b.setState(mirrored);
    EXPECT_EQ(b.guard(q).inverted, int(m.tets.size()));
    q.source = int(Snapshot::Checkpoint);
    EXPECT_DOUBLE_EQ(b.guard(q).strain, g.strain) << "the snapshot kept the compressed state";
    q.source = -1;
    mirrored.u[3].y = std::nan("");
    b.setState(mirrored);
    EXPECT_EQ(b.guard(q).nonFinite, 1);
    // The probe: the bottom prescribed at rest.
    FemState st = uniformStretch(m, s, glm::dvec3(0), dt);
    b.setState(st);
    const std::vector<int> bottom = nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; });
    std::vector<unsigned> flags(m.restPositions.size(), kNodeFree);
    for (int n : bottom) flags[std::size_t(n)] = kNodeConstrained;
    b.setBoundary(flags, std::vector<glm::dvec3>(flags.size(), glm::dvec3(0)), std::vector<glm::vec3>(flags.size(), glm::vec3(0)));
    q.probeTargets = true;
    const GuardSums probed = b.guard(q);
    for (int n : bottom) st.u[std::size_t(n)] = st.aux[std::size_t(n)] = glm::dvec3(0);
    b.setState(st);
    q.probeTargets = false;
    const GuardSums moved = b.guard(q);
    EXPECT_GT(std::abs(probed.strain - g.strain), 1e-3 * g.strain) << "the probe moved the bottom";
    EXPECT_NEAR(probed.strain, moved.strain, 1e-9 * moved.strain);
}

TEST(TledGuards, ASparseBoundaryUpdateStepsAsTheWholeArraysDo) {
    // Pass: the same nodes prescribed through the whole arrays and through a sparse update give
    // bit-identical states after 200 steps.
    const TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    const TledModel m = buildTledModel(mesh, {Tissue{}});
    const FemOptions o = damped(MaterialModel::NeoHookean, 50.0f);
    const std::size_t N = m.restPositions.size();
    std::vector<unsigned> flags(N, kNodeFree);
    std::vector<glm::dvec3> targets(N, glm::dvec3(0));
    std::vector<BoundaryEntry> entries;
    for (int n : nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; })) {
        flags[std::size_t(n)] = kNodeConstrained;
        targets[std::size_t(n)] = glm::dvec3(0, 1e-4, -5e-4);
        entries.push_back({n, kNodeConstrained, targets[std::size_t(n)]});
    }
    for (int n : nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; })) {
        flags[std::size_t(n)] = kNodeConstrained;
        entries.push_back({n, kNodeConstrained, glm::dvec3(0)});
    }
    auto whole = makeCpuBackend(), sparse = makeCpuBackend();
    FemState rest;
    rest.u.assign(N, glm::dvec3(0));
    rest.aux = rest.u;
    const std::vector<glm::vec3> noForce(N, glm::vec3(0));
    for (FemBackend* b : {whole.get(), sparse.get()}) {
        b->upload(m, o);
        b->setState(rest);
        b->setBoundary(std::vector<unsigned>(N, kNodeFree), std::vector<glm::dvec3>(N, glm::dvec3(0)), noForce);
    }
    whole->setBoundary(flags, targets, noForce);
    sparse->updateBoundary(entries);
    const StepCoefficients c = stepCoefficients(0.5f * m.criticalTimeStep, o.dampingAlpha);
    whole->step(200, c);
    sparse->step(200, c);
    FemState a, b;
    whole->getState(a);
    sparse->getState(b);
    double moved = 0;
    for (std::size_t n = 0; n < N; ++n) {
        ASSERT_EQ(a.u[n], b.u[n]) << "node " << n;
        moved = std::max(moved, glm::length(a.u[n]));
    }
    EXPECT_GT(moved, 4e-4) << "the top moved";
}

namespace {
/// The brain's solver settings (damping, static and dynamic mass scaling, guards every 10 ms) on
/// `mesh` with its bottom fixed.
std::unique_ptr<TledSolver> brainLikeBlock(const TetMesh& mesh) {
    FemOptions o = damped(MaterialModel::NeoHookean, 150.0f);
    o.massScaledStep = 4e-4f;
    o.dynamicMassScaling = true;
    o.guardIntervalS = 0.01;
    auto s = std::make_unique<TledSolver>(mesh, std::vector<Tissue>{Tissue{}}, o);
    s->fixNodes(nodesWhere(mesh, [](glm::vec3 p) { return p.z < 1e-3f; }));
    return s;
}
} // namespace

TEST(TledGuards, TheBatchReadBackIsTheReactionForceTheLargestDisplacementAndTheSurface) {
    // Pass: on a compressed block (dynamic mass scaling on), the backend's batch read-back gives
    // the host reaction force of the held top within 1e-5, the largest displacement of the whole
    // read-back, the gathered nodes' displacements exactly, and masses in use whose extra over the
    // model's is the dynamic scaling's reported fraction of the body.
    const TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    const auto solver = brainLikeBlock(mesh);
    TledSolver& s = *solver;
    const std::vector<int> top = nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; });
    for (int i = 1; i <= 60; ++i) { // 0.1 mm a batch (the brain's tool moves its nodes at most this fast)
        for (int n : top) s.prescribe(n, mesh.positions[std::size_t(n)] - glm::vec3(0, 0, 0.1f * float(i)));
        ASSERT_TRUE(s.advance(1e-3)) << s.status();
    }
    double maxMm = 0;
    const glm::dvec3 f = s.batchReaction(top, maxMm);
    const glm::dvec3 host(s.reactionForce(top));
    EXPECT_GT(glm::length(host), 1e-4);
    EXPECT_LT(glm::length(f - host), 1e-5 * glm::length(host));
    const std::vector<glm::vec3> all = s.displacementsMm();
    double hostMax = 0;
    for (const glm::vec3& d : all) hostMax = std::max(hostMax, double(glm::length(d)));
    EXPECT_NEAR(maxMm, hostMax, 1e-5);
    EXPECT_GT(maxMm, 5.9);
    EXPECT_LT(maxMm, 6.1);
    std::vector<glm::dvec3> gathered;
    const std::vector<int> some = {top[0], 0, int(all.size()) - 1, top[0]};
    s.displacementsMm(some, gathered);
    ASSERT_EQ(gathered.size(), some.size());
    for (std::size_t k = 0; k < some.size(); ++k) EXPECT_EQ(glm::vec3(gathered[k]), all[std::size_t(some[k])]);
    ASSERT_GT(s.dynamicScaledElements(), 0) << "the compression needs dynamic mass scaling";
    double added = 0, body = 0;
    const std::vector<float> inUse = s.massesInUse();
    for (std::size_t n = 0; n < inUse.size(); ++n) added += double(inUse[n]) - double(s.model().baseMass[n]);
    for (float em : s.model().elementMass) body += double(em);
    EXPECT_NEAR(added / body, s.dynamicAddedMassFraction(), 1e-4 * s.dynamicAddedMassFraction());
}

TEST(TledExtremes, AnInstantPushThatFlingsANodeAwayIsRefusedNotAccepted) {
    // Pass: the top of a 10 mm block prescribed 6.5 mm down in one batch (no tool moves so; the
    // brain's contact limits its nodes' speed) with the brain's guards: the solver gives up and
    // says why (a node flung more than five block diagonals) instead of going on; no state it
    // keeps has a node that far. Before the check it said "ok" with a node 1,216 mm away (the
    // energy limit grows with the huge energy the sudden move itself puts in, so the energy check
    // could not see it). What it does keep is still no physical answer to such a push.
    const TetMesh mesh = makeBoxMesh(4, 4, 4, glm::vec3(10));
    const auto solver = brainLikeBlock(mesh);
    TledSolver& s = *solver;
    for (int n : nodesWhere(mesh, [](glm::vec3 p) { return p.z > 10 - 1e-3f; }))
        s.prescribe(n, mesh.positions[std::size_t(n)] - glm::vec3(0, 0, 6.5f));
    bool refused = false;
    for (int i = 0; i < 60 && !refused; ++i) refused = !s.advance(1e-3);
    double maxMm = 0;
    for (const glm::vec3& d : s.displacementsMm()) maxMm = std::max(maxMm, double(glm::length(d)));
    std::printf("instant push: %s; largest displacement %.2f mm; %s\n", refused ? "refused" : "accepted", maxMm, s.status().c_str());
    EXPECT_LE(maxMm, kFlungDiagonals * std::sqrt(3.0) * 10.0);
    EXPECT_TRUE(refused);
    if (refused) EXPECT_NE(s.status().find("times as far as the body is long"), std::string::npos) << s.status();
}

TEST(TetMeshOrder, RenumberingForLocalityKeepsTheMeshAndItsPhysicsAndGathersTets) {
    // A box mesh with its vertices and tets shuffled (a mesher's order): renumbered, the same
    // tets over the same points (volume, orientation, boundary), far smaller index spans, stable
    // when applied again, and the FEM's answer the same to the solver's precision.
    TetMesh box = makeBoxMesh(20, 16, 12, glm::vec3(50, 40, 30));
    std::vector<int> perm(box.positions.size());
    for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = int(i);
    std::mt19937 rng(7);
    std::shuffle(perm.begin(), perm.end(), rng);
    TetMesh shuffled;
    shuffled.positions.resize(perm.size());
    for (std::size_t i = 0; i < perm.size(); ++i) shuffled.positions[std::size_t(perm[i])] = box.positions[i];
    for (const glm::ivec4& t : box.tets) shuffled.tets.push_back({perm[std::size_t(t.x)], perm[std::size_t(t.y)], perm[std::size_t(t.z)], perm[std::size_t(t.w)]});
    std::shuffle(shuffled.tets.begin(), shuffled.tets.end(), rng);
    shuffled.buildTopology();
    std::vector<int> oldOfNew;
    const TetMesh r = reorderForLocality(shuffled, &oldOfNew);
    ASSERT_EQ(r.positions.size(), shuffled.positions.size());
    ASSERT_EQ(r.tets.size(), shuffled.tets.size());
    for (std::size_t k = 0; k < oldOfNew.size(); ++k) EXPECT_EQ(r.positions[k], shuffled.positions[std::size_t(oldOfNew[k])]);
    EXPECT_NEAR(r.totalVolume(), shuffled.totalVolume(), 1e-6 * shuffled.totalVolume());
    for (std::size_t t = 0; t < r.tets.size(); ++t) ASSERT_GT(r.tetVolume(t), 0.0) << "tet " << t << " turned inside out";
    EXPECT_EQ(r.boundaryFaces.size(), shuffled.boundaryFaces.size());
    const double before = meanTetIndexSpan(shuffled), after = meanTetIndexSpan(r);
    auto slotsPerCorner = [](const TetMesh& m) {
        return double(buildTledModel(m, {Tissue{}}).slotCount(Assembly::SlicedEll)) / (4.0 * double(m.tets.size()));
    };
    const double padBefore = slotsPerCorner(shuffled), padAfter = slotsPerCorner(r);
    std::printf("mean tet index span: %.0f shuffled, %.0f renumbered (%zu vertices); sliced-ELL slots per corner %.3f, %.3f\n", before,
                after, r.positions.size(), padBefore, padAfter);
    EXPECT_LT(after, before / 3);
    EXPECT_LT(padAfter, padBefore);
    EXPECT_LT(padAfter, 1.1);
    const TetMesh again = reorderForLocality(r);
    EXPECT_EQ(again.positions, r.positions);
    EXPECT_EQ(again.tets, r.tets);
    // The same push on both numberings.
    auto push = [](const TetMesh& m) {
        TledSolver s(m, {Tissue{}}, FemOptions{}, makeCpuBackend());
        std::vector<int> fixed;
        for (std::size_t i = 0; i < m.positions.size(); ++i) {
            if (m.positions[i].z < 1e-3f) fixed.push_back(int(i));
            if (m.positions[i].z > 29.99f) s.setExternalForce(int(i), {0, 0, -2e-4f});
        }
        s.fixNodes(fixed);
        EXPECT_TRUE(s.step(300)) << s.status();
        return s.displacementsMm();
    };
    const std::vector<glm::vec3> a = push(shuffled), b = push(r);
    double diff = 0, most = 0;
    for (std::size_t k = 0; k < b.size(); ++k) {
        diff = std::max(diff, double(glm::length(b[k] - a[std::size_t(oldOfNew[k])])));
        most = std::max(most, double(glm::length(b[k])));
    }
    EXPECT_GT(most, 0.05);
    EXPECT_LE(diff, 1e-5 * most);
}
