// SPDX-License-Identifier: GPL-2.0-or-later
// The tetrahedral ray caster's oracles (CPU backend, the code CI runs): an undeformed mesh equals
// a plain ray cast, a rigid motion equals the inverse camera motion, rays through vertices and
// edges neither leak nor double count, a cavity's second entry layer is taken, Newton-refined
// smooth-ray steps beat the linear estimate, and degenerate input produces no NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include "tests/support/one_ray.h"
#include "viewer/tetray/host_volume.h"
#include "viewer/tetray/study.h"
#include "viewer/tetray/tetray.h"

using namespace trephine;
using namespace trephine::tetray;

namespace {

constexpr int kN = 48; // phantom size (voxels per axis)

struct Scene {
    study::Phantom vol;
    TetMesh mesh;
    PreparedMesh prepared;
    std::unique_ptr<Renderer> r = makeCpuRenderer();
    Scene(study::Phantom v, TetMesh m, const TransferFunction& tf) : vol(std::move(v)), mesh(std::move(m)) {
        prepared = prepareMesh(mesh);
        r->setMesh(prepared);
        r->setVolume(vol.voxels, vol.dims);
        r->setTransferFunction(tf);
    }
};

const glm::vec3 kLo(6.0f), kHi(41.0f);

Params baseParams(Mode mode) {
    Params p;
    p.mode = mode;
    p.step = 0.5f;
    p.rounding = Rounding::Floor;
    p.illumination = Illumination::GradientCorrection;
    p.isovalue = 0.3f;
    p.headlight = 0;
    p.lightDir = glm::normalize(glm::vec3(0.3f, -0.8f, 0.6f));
    return p;
}

TransferFunction uniformTransfer(float opacity) {
    TransferFunction tf;
    tf.points = {{0.0f, {1, 1, 1}, opacity}, {1.0f, {1, 1, 1}, opacity}};
    return tf;
}

bool anyNaN(const Image& img) {
    for (const glm::vec4& c : img.rgba)
        if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z) || !std::isfinite(c.w)) return true;
    return false;
}

} // namespace

TEST(TetRayOracle, UndeformedMeshEqualsAPlainRayCastFvrAndIsosurface) {
    Scene s(study::makePhantom(kN), study::makeCubeMesh(5, kN, kLo, kHi), study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 96, 96);
    for (Mode mode : {Mode::Fvr, Mode::Isosurface})
        for (Rounding rounding : {Rounding::Floor, Rounding::Ceil}) {
            Params p = baseParams(mode);
            p.rounding = rounding;
            Image tet, ref;
            s.r->render(cam, p, tet);
            s.r->renderStraight(study::straightRest(kN, kLo, kHi, p.step), cam, p, ref);
            double sum = 0;
            for (const glm::vec4& c : ref.rgba) sum += c.w;
            ASSERT_GT(sum, 500.0) << "the reference image must show the region";
            const double db = psnr(tet, ref);
            if (getenv("TETRAY_DUMP")) {
                writePpm(tet, "/tmp/tet_" + std::to_string(int(mode)) + std::to_string(int(rounding)) + ".ppm");
                writePpm(ref, "/tmp/ref_" + std::to_string(int(mode)) + std::to_string(int(rounding)) + ".ppm");
            }
            EXPECT_GE(db, 45.0) << "mode " << int(mode) << " rounding " << int(rounding);
            EXPECT_FALSE(anyNaN(tet));
        }
}

TEST(TetRayOracle, RigidMotionEqualsTheInverseMotionOfCameraAndLight) {
    Scene s(study::makePhantom(kN), study::makeCubeMesh(5, kN, kLo, kHi), study::phantomTransfer());
    const glm::mat3 R = glm::mat3(glm::rotate(glm::mat4(1.0f), 0.7f, glm::normalize(glm::vec3(0.3f, 1.0f, 0.2f))));
    const glm::vec3 T(7.0f, -4.0f, 3.0f);
    std::vector<glm::vec3> moved(s.mesh.positions.size());
    for (std::size_t i = 0; i < moved.size(); ++i) moved[i] = R * s.mesh.positions[i] + T;
    const Camera cam = study::studyCamera(kN, 96, 96);
    Camera inv = cam;
    const glm::mat3 Rt = glm::transpose(R);
    inv.eye = Rt * (cam.eye - T);
    inv.forward = Rt * cam.forward;
    inv.right = Rt * cam.right;
    inv.up = Rt * cam.up;
    // PSNR of the moved mesh seen by `cam` against the rest mesh seen by the inverse motion.
    auto movedVsInverse = [&](const Params& p) {
        Params pr = p;
        pr.lightDir = Rt * p.lightDir;
        Image a, b;
        s.r->setPositions(moved);
        s.r->render(cam, p, a);
        s.r->setPositions(s.mesh.positions);
        s.r->render(inv, pr, b);
        return psnr(a, b);
    };
    for (Mode mode : {Mode::Fvr, Mode::Isosurface})
        for (Illumination ill : {Illumination::GradientCorrection, Illumination::LightTransform})
            for (int smooth : {0, 1}) {
                Params p = baseParams(mode);
                p.illumination = ill;
                p.smoothGradient = smooth;
                EXPECT_GE(movedVsInverse(p), 40.0) << "mode " << int(mode) << " illumination " << int(ill) << " smooth " << smooth;
            }
    // Without the correction the moved mesh is lit in the volume's frame: visibly different.
    Params p = baseParams(Mode::Isosurface);
    p.illumination = Illumination::Off;
    EXPECT_LT(movedVsInverse(p), 32.0);
}

using trephine::test::traceOne;

TEST(TetRayWatertight, MillionRaysThroughVerticesAndEdgesNeitherLeakNorDoubleCount) {
    // A 4³-cube box with its interior vertices jittered (shared vertices, irregular tets); its
    // outside stays the box, so every ray's exact chord is the slab-test length.
    TetMesh mesh = study::makeCubeMesh(4, kN, kLo, kHi);
    std::mt19937 rng(12345);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const float h = (kHi.x - kLo.x) / 4.0f;
    const glm::vec3 bmin = mesh.positions.front(), bmax = mesh.positions.back();
    for (glm::vec3& p : mesh.positions)
        if (glm::all(glm::greaterThan(p, bmin + 0.1f)) && glm::all(glm::lessThan(p, bmax - 0.1f)))
            p += 0.15f * h * glm::vec3(u(rng), u(rng), u(rng));
    const glm::vec3 off(0.5f * float(kN - 1));
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) mesh.volumeCoords[i] = mesh.positions[i] + off; // length oracle in mm
    for (std::size_t t = 0; t < mesh.tetCount(); ++t) ASSERT_GT(mesh.tetVolume(t), 0.0);
    const PreparedMesh pm = prepareMesh(mesh);
    const MeshView m = hostView(pm);
    const study::Phantom one = study::makeUniform(8, 1.0f);
    const HostVolume vol{one.voxels.data(), 8, 8, 8};
    const std::vector<glm::vec4> table = uniformTransfer(0.0f).table();
    const TransferView tf{table.data(), int(table.size()), 0.0f, 1.0f};
    Params p;
    p.mode = Mode::Fvr;
    p.step = 1e3f; // the length oracle needs the traversal, not the samples
    p.shade = 0;

    // Targets: every vertex and points on every edge of every tet (shared ones included).
    std::vector<glm::vec3> targets = mesh.positions;
    for (const glm::ivec4& t : mesh.tets)
        for (int a = 0; a < 4; ++a)
            for (int b = a + 1; b < 4; ++b) {
                const glm::vec3 pa = mesh.positions[std::size_t(t[a])], pb = mesh.positions[std::size_t(t[b])];
                targets.push_back(0.5f * (pa + pb));
                targets.push_back(pa + 0.25f * (pb - pa));
            }
    constexpr int kRays = 1000000;
    const glm::vec3 centre = 0.5f * (bmin + bmax);
    const float radius = 2.0f * glm::length(bmax - bmin);
    int lost = 0, doubled = 0, missedEntry = 0;
    double worst = 0.0;
#pragma omp parallel reduction(+ : lost, doubled, missedEntry) reduction(max : worst)
    {
        std::vector<std::uint64_t> layers;
#pragma omp for schedule(static)
        for (int i = 0; i < kRays; ++i) {
            std::mt19937 r(std::uint32_t(i) * 2654435761u + 7u);
            std::uniform_real_distribution<float> uu(-1.0f, 1.0f);
            glm::vec3 dir;
            do dir = glm::vec3(uu(r), uu(r), uu(r));
            while (glm::dot(dir, dir) > 1.0f || glm::dot(dir, dir) < 1e-4f);
            const glm::vec3 o = centre + radius * glm::normalize(dir);
            const glm::vec3 target = targets[std::size_t(r() % targets.size())];
            const glm::vec3 d = glm::normalize(target - o);
            float t0, t1;
            const bool hit = rayBox(o, d, bmin, bmax, t0, t1);
            const float chord = hit ? t1 - t0 : 0.0f;
            const PixelResult res = traceOne(m, vol, tf, p, o, d, layers);
            const double err = double(res.length) - double(chord);
            worst = std::max(worst, std::abs(err));
            if (err < -1e-3) ++lost;
            if (err > 1e-3) ++doubled;
            if (chord > 1e-2f && res.tets == 0) ++missedEntry;
            if (std::abs(err) > 1e-3 && lost + doubled < 5)
#pragma omp critical
                std::printf("ray %d o=(%a %a %a) d=(%a %a %a) chord %g length %g tets %d\n", i, o.x, o.y, o.z, d.x, d.y, d.z, chord,
                            res.length, res.tets);
        }
    }
    std::printf("%d rays: %d lost, %d double counted, worst length error %.3g mm\n", kRays, lost, doubled, worst);
    EXPECT_EQ(lost, 0) << "rays that lost part of their path";
    EXPECT_EQ(doubled, 0) << "rays that counted part of their path twice";
    EXPECT_EQ(missedEntry, 0) << "rays that found no entry face";
    EXPECT_LT(worst, 1e-3);
}

TEST(TetRayWatertight, NoFlickerAlongACameraPath) {
    // Uniform density and per-segment exact weights (no rounding): every pixel's opacity is a
    // function of the exact chord through the box, frame after frame.
    const float a = 0.03f;
    Scene s(study::makeUniform(kN, 0.5f), study::makeCubeMesh(6, kN, kLo, kHi), uniformTransfer(a));
    Params p;
    p.mode = Mode::Fvr;
    p.rounding = Rounding::None;
    p.step = 0.7f;
    p.shade = 0;
    p.earlyTermination = 2.0f;
    const glm::vec3 off(0.5f * float(kN - 1));
    const glm::vec3 bmin = kLo - off, bmax = kHi - off;
    float worst = 0.0f;
    int covered = 0;
    for (int f = 0; f < 12; ++f) {
        const float ang = 0.31f * float(f);
        const glm::vec3 eye = 130.0f * glm::vec3(std::cos(ang), std::sin(ang), 0.35f + 0.05f * float(f));
        const Camera cam = lookAt(eye, glm::vec3(0.5f, -0.3f, 0.2f), glm::vec3(0, 0, 1), 32.0f, 64, 64);
        Image img;
        s.r->render(cam, p, img);
        for (int y = 0; y < cam.height; ++y)
            for (int x = 0; x < cam.width; ++x) {
                const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
                float t0, t1;
                const float chord = rayBox(cam.eye, d, bmin, bmax, t0, t1) ? t1 - t0 : 0.0f;
                const float expect = 1.0f - std::pow(1.0f - a, chord);
                worst = std::max(worst, std::abs(img.rgba[std::size_t(y * cam.width + x)].w - expect));
                covered += chord > 0.0f;
            }
    }
    EXPECT_GT(covered, 12 * 64 * 64 / 5);
    EXPECT_LT(worst, 2e-3f);
}

TEST(TetRayLayers, ACavityIsSkippedAndTheSecondEntryLayerTaken) {
    const glm::vec3 clo(18.0f), chi(30.0f);
    const float a = 0.04f;
    Scene s(study::makeUniform(kN, 0.5f), study::makeHollowMesh(6, kN, kLo, kHi, clo, chi), uniformTransfer(a));
    ASSERT_LT(s.mesh.tetCount(), std::size_t(6 * 6 * 6 * 6)) << "the cavity must remove tets";
    const glm::vec3 off(0.5f * float(kN - 1));
    const Camera cam = lookAt(glm::vec3(40.0f, -110.0f, 30.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, 64, 64);
    auto expected = [&](int x, int y) {
        const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
        float t0, t1, c0, c1;
        float chord = rayBox(cam.eye, d, kLo - off, kHi - off, t0, t1) ? t1 - t0 : 0.0f;
        // The removed tets are exactly the cubes inside [18, 30]^3 rounded to the cube grid.
        const float h = (kHi.x - kLo.x) / 6.0f;
        const glm::vec3 glo = kLo + h * glm::ceil((clo - kLo) / h - 0.5f), ghi = kLo + h * glm::floor((chi - kLo) / h + 0.5f);
        if (chord > 0.0f && rayBox(cam.eye, d, glo - off, ghi - off, c0, c1)) chord -= (c1 - c0);
        return 1.0f - std::pow(1.0f - a, chord);
    };
    Params p;
    p.mode = Mode::Fvr;
    p.rounding = Rounding::None;
    p.step = 0.7f;
    p.shade = 0;
    p.earlyTermination = 2.0f;
    for (int arbitrary : {0, 1}) {
        p.arbitraryOrientation = arbitrary;
        p.layers = 5;
        Image img;
        s.r->render(cam, p, img);
        float worst = 0.0f;
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) worst = std::max(worst, std::abs(img.rgba[std::size_t(y * 64 + x)].w - expected(x, y)));
        EXPECT_LT(worst, 2e-3f) << "arbitrary-orientation variant " << arbitrary;
    }
    // One layer only: rays stop at the cavity and miss the far wall.
    p.arbitraryOrientation = 0;
    p.layers = 1;
    Image img;
    s.r->render(cam, p, img);
    int short_ = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) short_ += img.rgba[std::size_t(y * 64 + x)].w < expected(x, y) - 0.01f;
    EXPECT_GT(short_, 50);
}

TEST(TetRaySmoothRay, NewtonRefinedStepIsAnOrderOfMagnitudeBetterThanTheLinearEstimate) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 0.8f);
    double e0 = 0.0, e2 = 0.0;
    int n = 0;
    for (int i = 0; i < 20000; ++i) {
        Hermite h;
        h.p0 = 5.0f * glm::vec3(u(rng), u(rng), u(rng));
        h.p1 = h.p0 + 3.0f * glm::vec3(u(rng), u(rng), u(rng));
        const float L = glm::length(h.p1 - h.p0);
        if (L < 0.5f) continue;
        // G¹ tangents: directions bent up to ~45° from the chord, length = segment length.
        const glm::vec3 chord = (h.p1 - h.p0) / L;
        h.m0 = L * glm::normalize(chord + 0.8f * glm::vec3(u(rng), u(rng), u(rng)));
        h.m1 = L * glm::normalize(chord + 0.8f * glm::vec3(u(rng), u(rng), u(rng)));
        const float t = u01(rng), d = 0.25f;
        const float dt0 = hermiteStep(h, t, d, 0), dt2 = hermiteStep(h, t, d, 2);
        if (t + dt0 > 1.0f || t + dt2 > 1.0f) continue;
        e0 += std::abs(glm::length(h.at(t + dt0) - h.at(t)) - d);
        e2 += std::abs(glm::length(h.at(t + dt2) - h.at(t)) - d);
        ++n;
    }
    ASSERT_GT(n, 5000);
    e0 /= n;
    e2 /= n;
    EXPECT_GT(e0, 1e-4) << "the linear estimate should be measurably off on curved segments";
    EXPECT_LT(e2, 0.1 * e0) << "linear " << e0 << " vs Newton " << e2;
}

TEST(TetRaySmoothRay, UndeformedSmoothRaysStayCloseToThePlainRayCast) {
    Scene s(study::makePhantom(kN), study::makeCubeMesh(5, kN, kLo, kHi), study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 96, 96);
    for (Mode mode : {Mode::Fvr, Mode::Isosurface}) {
        Params p = baseParams(mode);
        p.smoothRay = 1;
        Image tet, ref;
        s.r->render(cam, p, tet);
        s.r->renderStraight(study::straightRest(kN, kLo, kHi, p.step), cam, p, ref);
        EXPECT_GE(psnr(tet, ref), 38.0) << "mode " << int(mode);
        EXPECT_FALSE(anyNaN(tet));
    }
}

TEST(TetRayRobust, InvertedTetsAndGrazingRaysGiveNoNaNAndNoHole) {
    TetMesh mesh = study::makeCubeMesh(4, kN, kLo, kHi);
    // Push one interior vertex through its neighbours: its incident tets invert.
    const glm::vec3 off(0.5f * float(kN - 1));
    const float h = (kHi.x - kLo.x) / 4.0f;
    std::size_t inner = 0;
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
        if (glm::length(mesh.positions[i] - (kLo - off + glm::vec3(2.0f * h))) < 1e-3f) inner = i;
    std::vector<glm::vec3> pos = mesh.positions;
    pos[inner] += glm::vec3(1.3f * h, 0.9f * h, -1.1f * h);
    int inverted = 0;
    for (const glm::ivec4& t : mesh.tets) {
        const glm::vec3 a = pos[std::size_t(t.x)];
        if (glm::dot(pos[std::size_t(t.y)] - a, glm::cross(pos[std::size_t(t.z)] - a, pos[std::size_t(t.w)] - a)) < 0.0f) ++inverted;
    }
    ASSERT_GT(inverted, 0);
    const float a = 0.03f;
    Scene s(study::makeUniform(kN, 0.5f), std::move(mesh), uniformTransfer(a));
    s.r->setPositions(pos);
    const glm::vec3 bmin = kLo - off, bmax = kHi - off;
    for (int orientation : {0, 1}) {
        Params p;
        p.mode = Mode::Fvr;
        p.step = 0.7f;
        p.orientationCheck = orientation;
        p.earlyTermination = 2.0f;
        const Camera cam = lookAt(glm::vec3(70.0f, -90.0f, 50.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, 64, 64);
        Image img;
        s.r->render(cam, p, img);
        EXPECT_FALSE(anyNaN(img));
        int holes = 0;
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) {
                float t0, t1;
                const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
                if (rayBox(cam.eye, d, bmin, bmax, t0, t1) && t1 - t0 > 2.0f && img.rgba[std::size_t(y * 64 + x)].w <= 0.0f) ++holes;
            }
        EXPECT_EQ(holes, 0) << "orientation check " << orientation;
    }
    // Grazing: the eye in the plane of the top face, rays tangent to it.
    Params p;
    p.mode = Mode::Isosurface;
    p.isovalue = 0.4f;
    const Camera graze = lookAt(glm::vec3(0.0f, -120.0f, bmax.z), glm::vec3(0.0f, 0.0f, bmax.z), glm::vec3(0, 0, 1), 30.0f, 64, 64);
    Image img;
    s.r->render(graze, p, img);
    EXPECT_FALSE(anyNaN(img));
}

TEST(TetRayScene, OpaqueDepthSkipsHiddenPixelsAndStopsTheOthers) {
    Scene s(study::makePhantom(kN), study::makeCubeMesh(5, kN, kLo, kHi), study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 64, 64);
    Params p = baseParams(Mode::Fvr);
    Image full, clipped;
    s.r->render(cam, p, full);
    // Left half: an opaque wall in front of everything; right half: a wall through the middle.
    std::vector<float> depth(64 * 64);
    const float mid = glm::length(cam.eye);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) depth[std::size_t(y * 64 + x)] = x < 32 ? 1.0f : mid;
    s.r->render(cam, p, clipped, &depth);
    EXPECT_GT(clipped.pixelsSkipped, 300);
    EXPECT_LT(clipped.pixelsTraced, full.pixelsTraced);
    double leftAlpha = 0.0, rightFull = 0.0, rightClipped = 0.0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const std::size_t i = std::size_t(y * 64 + x);
            if (x < 32) leftAlpha += clipped.rgba[i].w;
            else { rightFull += full.rgba[i].w; rightClipped += clipped.rgba[i].w; }
        }
    EXPECT_EQ(leftAlpha, 0.0);
    EXPECT_GT(rightClipped, 0.0);
    EXPECT_LT(rightClipped, 0.95 * rightFull);
}

TEST(TetRayScene, BadInputIsRefusedWithAClearMessage) {
    TetMesh m = study::makeCubeMesh(2, kN, kLo, kHi);
    m.volumeCoords.clear();
    try {
        prepareMesh(m);
        FAIL() << "a mesh without volume coordinates must be refused";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("volume coordinates"), std::string::npos);
    }
    TransferFunction tf;
    tf.points = {{0.5f, {1, 1, 1}, 0.1f}, {0.2f, {1, 1, 1}, 0.1f}};
    EXPECT_THROW(tf.table(), Error);
    auto r = makeCpuRenderer();
    EXPECT_THROW(r->setVolume(std::vector<float>(10), glm::ivec3(3, 3, 3)), Error);
}

TEST(TetRayTint, TheDisplacementTintColoursWhereTheMeshMovedAndNowhereElse) {
    // Training's displacement tint (#21): on the rest mesh it changes no bit; on a pushed mesh it
    // reddens the pixels whose rays cross displaced tissue, the more the further it moved, in FVR
    // and as an isosurface, C⁰ and smooth rays.
    Scene s(study::makePhantom(kN), study::makeCubeMesh(6, kN, kLo, kHi), study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 80, 80);
    const std::vector<glm::vec3> pushed = study::deformed(s.mesh, study::defaultPush(kN));
    double maxU = 0;
    for (std::size_t i = 0; i < pushed.size(); ++i) maxU = std::max(maxU, double(glm::length(pushed[i] - s.mesh.positions[i])));
    ASSERT_GT(maxU, 1.0) << "the push moves the mesh";
    for (Mode mode : {Mode::Fvr, Mode::Isosurface})
        for (int smooth : {0, 1}) {
            Params off = baseParams(mode), on = off;
            off.smoothRay = on.smoothRay = smooth;
            on.tintMm = float(maxU);
            Image restOff, restOn, pushOff, pushOn;
            s.r->setPositions(s.mesh.positions);
            s.r->render(cam, off, restOff);
            s.r->render(cam, on, restOn);
            s.r->setPositions(pushed);
            s.r->render(cam, off, pushOff);
            s.r->render(cam, on, pushOn);
            int restChanged = 0, redder = 0, bluer = 0, lit = 0;
            for (std::size_t i = 0; i < restOff.rgba.size(); ++i) {
                if (restOff.rgba[i] != restOn.rgba[i]) ++restChanged;
                const glm::vec4 a = pushOff.rgba[i], b = pushOn.rgba[i];
                if (a.w < 0.05f) continue;
                ++lit;
                const float ra = a.x - 0.5f * (a.y + a.z), rb = b.x - 0.5f * (b.y + b.z); // redness
                if (rb > ra + 0.02f) ++redder;
                if (rb < ra - 1e-4f) ++bluer;
            }
            std::printf("mode %d, smooth %d: rest pixels changed %d; pushed: %d of %d lit pixels redder, %d less red\n", int(mode), smooth,
                        restChanged, redder, lit, bluer);
            EXPECT_EQ(restChanged, 0) << "no displacement, no tint";
            EXPECT_GT(redder, lit / 20) << "the pushed region shows";
            EXPECT_EQ(bluer, 0) << "the tint only adds red";
            EXPECT_FALSE(anyNaN(pushOn));
        }
}

TEST(TetRayStyles, AnIsosurfaceTakesTheStyleOfItsIsovalueAndKeepsItsShadingWhereNoneIsGiven) {
    // #21: in the isosurface mode each isovalue takes the style the style transfer function gives
    // it; an isovalue the function leaves unstyled is shaded as without styles, bit for bit.
    Scene s(study::makePhantom(kN), study::makeCubeMesh(6, kN, kLo, kHi), study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 80, 80);
    constexpr int N = 16;
    std::vector<glm::vec4> maps(std::size_t(N) * N, glm::vec4(0.1f, 0.8f, 0.2f, 1.0f)); // one flat green style
    std::vector<glm::vec4> lut;
    for (int i = 0; i < 32; ++i) lut.push_back(float(i) / 31.0f < 0.5f ? glm::vec4(-1, -1, 0, 0) : glm::vec4(0, -1, 0, 0.2f));
    StyleView sv;
    sv.maps = maps.data();
    sv.mapSize = N;
    sv.count = 1;
    sv.lut = lut.data();
    sv.lutSize = int(lut.size());
    sv.lo = 0.0f;
    sv.hi = 1.0f;
    for (const float iso : {0.3f, 0.6f}) {
        Params p = baseParams(Mode::Isosurface);
        p.isovalue = iso;
        Image plain, styled;
        s.r->setStyles(std::nullopt);
        s.r->render(cam, p, plain);
        s.r->setStyles(sv);
        s.r->render(cam, p, styled);
        int hits = 0, green = 0, changed = 0;
        for (std::size_t i = 0; i < plain.rgba.size(); ++i) {
            if (plain.rgba[i] != styled.rgba[i]) ++changed;
            if (plain.rgba[i].w < 0.5f) continue;
            ++hits;
            const glm::vec4 c = styled.rgba[i];
            if (std::abs(c.x - 0.1f) < 1e-5f && std::abs(c.y - 0.8f) < 1e-5f && std::abs(c.z - 0.2f) < 1e-5f) ++green;
        }
        std::printf("isovalue %.1f: %d surface pixels, %d in the style's colour, %d changed\n", iso, hits, green, changed);
        ASSERT_GT(hits, 100);
        if (iso < 0.5f) {
            EXPECT_EQ(changed, 0) << "an unstyled isovalue keeps its shading";
        } else {
            EXPECT_EQ(green, hits) << "every surface pixel takes the style (a flat map: its colour exactly)";
        }
    }
    s.r->setStyles(std::nullopt);
}
