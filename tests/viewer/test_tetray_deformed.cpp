// SPDX-License-Identifier: GPL-2.0-or-later
// The ray caster on strongly deformed meshes (round 2): a twist of ~110° over the mesh's height
// with a stretch that varies across it, checked against references computed independently of the
// traversal:
//  - where each sample lies: its volume position mapped forward by the mesh's own piecewise-linear
//    map (the rest tet that contains it, located by the cube grid, not by the traversal) must lie
//    on the pixel's ray, and the samples must advance along it;
//  - how much was sampled: the samples' total weight against the path's length through the
//    deformed mesh (per ray);
//  - the image: straight rays with the twist's exact closed-form inverse per sample; the error
//    must fall with mesh density at every step;
//  - jitter: every rounding mode moves its samples with the jitter seed, and the average of
//    jittered frames is closer to the converged image than one unjittered frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tests/support/one_ray.h"
#include "viewer/tetray/host_volume.h"
#include "viewer/tetray/study.h"
#include "viewer/tetray/tetray.h"

using namespace trephine;
using namespace trephine::tetray;

namespace {

constexpr int kN = 48;
const glm::vec3 kLo(6.0f), kHi(41.0f);

/// A volume that records where it is sampled (FVR without shading: one call per sample).
struct RecordingVolume {
    HostVolume vol;
    std::vector<glm::vec3>* where = nullptr;
    float operator()(const glm::vec3& p) const {
        if (where) where->push_back(p);
        return vol(p);
    }
};

/// The twisted box mesh with its rest cube grid, for locating the rest tet of a volume point.
struct Twisted {
    int cubes;
    TwistStretch twist = study::defaultTwist(kN);
    TetMesh mesh;
    std::vector<glm::vec3> world;
    PreparedMesh prepared;
    std::vector<glm::mat3> tetA;
    explicit Twisted(int c) : cubes(c), mesh(study::makeCubeMesh(c, kN, kLo, kHi)) {
        world = study::deformed(mesh, twist);
        prepared = prepareMesh(mesh);
        const MeshView m = hostView(prepared, &world);
        tetA.resize(mesh.tets.size());
        for (std::size_t t = 0; t < mesh.tets.size(); ++t) tetA[t] = tetAffine(m, int(t), prepared.restA[t]);
    }
    MeshView view() const { return hostView(prepared, &world, &tetA); }

    /// World position of volume point X by the mesh's piecewise-linear map (makeBoxMesh puts the
    /// 6 Kuhn tets of cube (i, j, k) at 6·((k·c + j)·c + i)); false when X is outside the mesh.
    bool forward(const glm::vec3& X, glm::vec3& w) const {
        const float h = (kHi.x - kLo.x) / float(cubes);
        const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor((X - kLo) / h)), glm::ivec3(0), glm::ivec3(cubes - 1));
        float bestMin = -1e30f;
        for (int s = 0; s < 6; ++s) {
            const std::size_t t = std::size_t(6 * ((c.z * cubes + c.y) * cubes + c.x) + s);
            const glm::ivec4 v = mesh.tets[t];
            const glm::vec3 q = prepared.volToBary[t] * (X - mesh.volumeCoords[std::size_t(v.x)]);
            const float q0 = 1.0f - q.x - q.y - q.z;
            const float mn = std::min(std::min(q0, q.x), std::min(q.y, q.z));
            if (mn <= bestMin) continue;
            bestMin = mn;
            w = q0 * world[std::size_t(v.x)] + q.x * world[std::size_t(v.y)] + q.y * world[std::size_t(v.z)] +
                q.z * world[std::size_t(v.w)];
        }
        return bestMin > -1e-3f;
    }
};

/// One ray through `vol` (tests/support/one_ray.h).
template <class Sampler>
PixelResult traceOne(const MeshView& m, const Sampler& vol, const TransferView& tf, const Params& p, const glm::vec3& o,
                     const glm::vec3& d, int* entries = nullptr) {
    std::vector<std::uint64_t> layers;
    return test::traceOne(m, vol, tf, p, o, d, layers, entries);
}

/// Rays from around the twisted mesh aimed at random points inside it.
std::vector<std::pair<glm::vec3, glm::vec3>> randomRays(const Twisted& tw, int count, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<std::pair<glm::vec3, glm::vec3>> rays;
    while (int(rays.size()) < count) {
        glm::vec3 dir(u(rng), u(rng), u(rng));
        if (glm::dot(dir, dir) > 1.0f || glm::dot(dir, dir) < 1e-3f) continue;
        const glm::vec3 o = 120.0f * glm::normalize(dir);
        const glm::vec3 target = tw.world[std::size_t(rng() % tw.world.size())] * 0.8f;
        rays.emplace_back(o, glm::normalize(target - o));
    }
    return rays;
}

const char* roundingName(Rounding r) { return r == Rounding::Ceil ? "ceil" : r == Rounding::Floor ? "floor" : "none"; }

Params fvr(Rounding r, float step) {
    Params p;
    p.mode = Mode::Fvr;
    p.rounding = r;
    p.step = step;
    p.shade = 0;
    p.earlyTermination = 2.0f; // never: every sample of the ray is taken
    return p;
}

} // namespace

TEST(TetRayDeformed, SamplesStayOnTheRayAndAdvanceAlongIt) {
    const Twisted tw(16); // 24,576 tets
    const MeshView m = tw.view();
    const study::Phantom one = study::makeUniform(8, 1.0f);
    const std::vector<glm::vec4> table = TransferFunction{{{0.0f, {1, 1, 1}, 0.01f}, {1.0f, {1, 1, 1}, 0.01f}}}.table();
    const TransferView tf{table.data(), int(table.size()), 0.0f, 1.0f};
    const auto rays = randomRays(tw, 300, 11);
    for (Rounding r : {Rounding::Floor, Rounding::Ceil, Rounding::None})
        for (float step : {0.5f, 2.0f}) {
            std::vector<float> off;
            int backwards = 0, outside = 0, entries = 0;
            for (const auto& [o, d] : rays) {
                std::vector<glm::vec3> where;
                const RecordingVolume vol{HostVolume{one.voxels.data(), 8, 8, 8}, &where};
                int e = 0;
                traceOne(m, vol, tf, fvr(r, step), o, d, &e);
                entries += e;
                float lastT = -1e30f;
                for (const glm::vec3& X : where) {
                    glm::vec3 w;
                    if (!tw.forward(X, w)) { ++outside; continue; }
                    const float t = glm::dot(w - o, d);
                    off.push_back(glm::length(w - o - t * d));
                    if (t < lastT - 1e-3f) ++backwards;
                    lastT = std::max(lastT, t);
                }
            }
            ASSERT_GT(off.size(), 1000u);
            std::sort(off.begin(), off.end());
            const float p99 = off[off.size() * 99 / 100], worst = off.back();
            std::printf("%s step %.1f: %zu samples, distance from the ray p99 %.3f mm, max %.3f mm; %d backwards, %d outside\n",
                        roundingName(r), step, off.size(), p99, worst, backwards, outside);
            // Floor and no rounding sample inside the tet whose map they use: on the ray to float
            // precision. Ceil's last sample of each tet lies past its exit, extrapolated by that
            // tet's map: off the ray by the kink between two tets' maps over less than one step
            // (the reference's "deviation", 4.4.1): here at most 0.27 of a step, where the old
            // re-aimed ceil went 1.7 steps off.
            EXPECT_LT(worst, r == Rounding::Ceil ? 0.3f * step : 0.01f) << roundingName(r) << " step " << step;
            EXPECT_EQ(backwards, 0) << roundingName(r) << " step " << step;
            // Ceil's last sample of an entry layer lies past the mesh's exit face, and a straddling
            // sample extrapolated near the boundary may leave it too (1 % here); for floor and no
            // rounding only a sample on a boundary face may round to just outside it.
            EXPECT_LE(outside, r == Rounding::Ceil ? entries + int(off.size() / 100) : int(off.size() / 1000)) << roundingName(r) << " step " << step;
        }
}

TEST(TetRayDeformed, SampledLengthMatchesThePathLength) {
    const Twisted tw(16);
    const MeshView m = tw.view();
    const study::Phantom one = study::makeUniform(8, 1.0f);
    const HostVolume vol{one.voxels.data(), 8, 8, 8};
    const std::vector<glm::vec4> table = TransferFunction{{{0.0f, {1, 1, 1}, 0.01f}, {1.0f, {1, 1, 1}, 0.01f}}}.table();
    const TransferView tf{table.data(), int(table.size()), 0.0f, 1.0f};
    const auto rays = randomRays(tw, 300, 12);
    for (Rounding r : {Rounding::Floor, Rounding::Ceil})
        for (float step : {0.5f, 2.0f}) {
            // Each sample of floor and ceil weighs one step; the path is the traversal's
            // volume-space polyline (first entry to last exit, telescoping). Per entry layer of
            // length L, floor takes the samples at o + k·step ≤ L (weight within one step of L);
            // ceil the samples from the entry up to the first at or past L (weight L + (0, 2]
            // steps). Anything else is a sample taken twice or a stretch skipped.
            double sampled = 0.0, path = 0.0, worstOff = 0.0;
            int bad = 0, entriesAll = 0;
            for (const auto& [o, d] : rays) {
                int entries = 0;
                const PixelResult res = traceOne(m, vol, tf, fvr(r, step), o, d, &entries);
                if (res.length <= 0.0f) continue;
                const double s = double(res.samples) * step, diff = s - double(res.length);
                sampled += s;
                path += res.length;
                entriesAll += entries;
                const bool ok = r == Rounding::Floor ? std::abs(diff) <= entries * step + 1e-3
                                                     : diff > -1e-3 && diff <= 2.0 * entries * step + 1e-3;
                bad += !ok;
                worstOff = std::max(worstOff, std::abs(diff) / std::max(entries, 1));
            }
            std::printf("%s step %.1f: sampled / path length %.4f, worst ray off by %.2f voxels per entry layer\n", roundingName(r),
                        step, sampled / path, worstOff);
            EXPECT_EQ(bad, 0) << roundingName(r) << " step " << step << ": rays whose samples do not cover their path once";
            if (r == Rounding::Floor) EXPECT_NEAR(sampled / path, 1.0, 0.02 + 0.01 * step) << "step " << step;
            else EXPECT_LT(sampled / path, 1.0 + 2.0 * step * entriesAll / path) << "step " << step;
        }
    // The path length itself against the twist's exact map (straight march of |A·d| at 0.02 mm).
    const auto setup = study::straightTwisted(kN, kLo, kHi, tw.twist, 0.02f);
    double worstRel = 0.0;
    for (int i = 0; i < 40; ++i) {
        const auto& [o, d] = rays[std::size_t(i)];
        const PixelResult res = traceOne(m, vol, tf, fvr(Rounding::Floor, 1.0f), o, d);
        float t0, t1;
        if (!rayBox(o, d, setup.bmin, setup.bmax, t0, t1)) continue;
        double exact = 0.0;
        glm::vec3 guess(0.0f);
        for (float t = t0; t <= t1; t += setup.worldStep) {
            glm::vec3 X;
            glm::mat3 A;
            if (setup.twist.map(o + d * t, X, A, guess)) exact += glm::length(A * d) * setup.worldStep;
        }
        if (exact > 5.0) worstRel = std::max(worstRel, std::abs(double(res.length) - exact) / exact);
    }
    std::printf("path length vs the exact twist: worst relative error %.4f\n", worstRel);
    EXPECT_LT(worstRel, 0.03) << "the 16-cube mesh approximates the twist's map within a few percent";
}

TEST(TetRayDeformed, ErrorFallsWithMeshDensityAtEveryStep) {
    const study::Phantom ph = study::makePhantom(kN);
    const TwistStretch twist = study::defaultTwist(kN);
    auto r = makeCpuRenderer();
    r->setVolume(ph.voxels, ph.dims);
    r->setTransferFunction(study::phantomTransfer());
    const Camera cam = lookAt(glm::vec3(95.0f, -120.0f, 70.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, 64, 64);
    Params base = fvr(Rounding::Floor, 0.5f);
    base.shade = 1;
    base.earlyTermination = 0.99f;
    base.headlight = 0;
    base.lightDir = glm::normalize(glm::vec3(0.3f, -0.8f, 0.6f));
    Image ref;
    {
        Params p = base;
        p.step = 0.05f;
        r->renderStraight(study::straightTwisted(kN, kLo, kHi, twist, 0.05f), cam, p, ref);
        double cover = 0;
        for (const glm::vec4& c : ref.rgba) cover += c.w;
        ASSERT_GT(cover, 300.0) << "the reference must show the twisted phantom";
    }
    const int cubes[] = {4, 8, 16};
    for (Rounding rounding : {Rounding::Floor, Rounding::Ceil})
        for (float step : {0.5f, 1.0f, 2.0f}) {
            double prev = 0.0;
            for (int c : cubes) {
                TetMesh mesh = study::makeCubeMesh(c, kN, kLo, kHi);
                r->setMesh(prepareMesh(mesh));
                r->setPositions(study::deformed(mesh, twist));
                Params p = base;
                p.rounding = rounding;
                p.step = step;
                Image img;
                r->render(cam, p, img);
                const double db = psnr(img, ref);
                std::printf("%s step %.1f, %6zu tets: %.2f dB\n", roundingName(rounding), step, mesh.tetCount(), db);
                EXPECT_GE(db, prev - 0.25) << roundingName(rounding) << " step " << step << ": the finer mesh is worse";
                prev = db;
            }
        }
}

TEST(TetRayDeformed, EveryRoundingModeJitters) {
    const Twisted tw(8);
    const MeshView m = tw.view();
    const study::Phantom one = study::makeUniform(8, 1.0f);
    const std::vector<glm::vec4> table = TransferFunction{{{0.0f, {1, 1, 1}, 0.01f}, {1.0f, {1, 1, 1}, 0.01f}}}.table();
    const TransferView tf{table.data(), int(table.size()), 0.0f, 1.0f};
    const auto rays = randomRays(tw, 200, 13);
    for (Rounding r : {Rounding::Floor, Rounding::Ceil, Rounding::None}) {
        int identical = 0, same = 0;
        for (const auto& ray : rays) {
            const glm::vec3 o = ray.first, d = ray.second; // (clang 14 lambdas cannot capture bindings)
            auto samplesOf = [&](float jitter, unsigned frame) {
                std::vector<glm::vec3> where;
                const RecordingVolume vol{HostVolume{one.voxels.data(), 8, 8, 8}, &where};
                Params p = fvr(r, 1.0f);
                p.jitter = jitter;
                p.frame = frame;
                traceOne(m, vol, tf, p, o, d);
                return where;
            };
            const auto plain = samplesOf(0.0f, 0), a = samplesOf(1.0f, 3), a2 = samplesOf(1.0f, 3), b = samplesOf(1.0f, 4);
            if (plain.empty()) continue;
            identical += a == plain || a == b;
            same += a == a2;
        }
        EXPECT_EQ(identical, 0) << roundingName(r) << ": rays whose samples ignore the jitter";
        EXPECT_EQ(same, int(rays.size())) << roundingName(r) << ": a frame's jitter must be reproducible";
    }
    // Jitter trades banding for noise: the mean of jittered frames at a coarse step converges
    // toward the fine image, one unjittered frame does not.
    const study::Phantom ph = study::makePhantom(kN);
    auto ren = makeCpuRenderer();
    ren->setVolume(ph.voxels, ph.dims);
    ren->setTransferFunction(study::phantomTransfer());
    ren->setMesh(tw.prepared);
    ren->setPositions(tw.world);
    const Camera cam = lookAt(glm::vec3(95.0f, -120.0f, 70.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, 48, 48);
    for (Rounding r : {Rounding::Floor, Rounding::Ceil, Rounding::None}) {
        Params p = fvr(r, 0.05f);
        p.shade = 1;
        p.earlyTermination = 0.99f;
        Image fine, plain, mean;
        ren->render(cam, p, fine);
        p.step = 3.0f;
        ren->render(cam, p, plain);
        p.jitter = 1.0f;
        constexpr int kFrames = 16;
        for (int f = 0; f < kFrames; ++f) {
            p.frame = unsigned(f);
            Image img;
            ren->render(cam, p, img);
            if (mean.rgba.empty()) mean = img, std::fill(mean.rgba.begin(), mean.rgba.end(), glm::vec4(0.0f));
            for (std::size_t i = 0; i < img.rgba.size(); ++i) mean.rgba[i] += img.rgba[i] / float(kFrames);
        }
        const double dbPlain = psnr(plain, fine), dbMean = psnr(mean, fine);
        std::printf("%s step 3: unjittered %.2f dB, mean of %d jittered frames %.2f dB\n", roundingName(r), dbPlain, kFrames, dbMean);
        EXPECT_GT(dbMean, dbPlain + 1.0) << roundingName(r);
    }
}

// ------------------------------------------------------------------------------------------------
// Empty-space skipping and adaptive steps (TetClassifier)

TEST(TetRayClassifier, RangesHoldEverySampleATetCanTake) {
    const study::Phantom ph = study::makePhantom(kN);
    const Twisted tw(6);
    TetClassifier cls;
    cls.setMesh(tw.prepared);
    cls.setVolume(ph.voxels, ph.dims);
    const std::vector<glm::vec2>& r = cls.ranges();
    ASSERT_EQ(r.size(), tw.mesh.tetCount());
    const HostVolume vol{ph.voxels.data(), kN, kN, kN};
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    int outside = 0, checked = 0;
    for (std::size_t t = 0; t < r.size(); ++t) {
        const glm::ivec4 v = tw.mesh.tets[t];
        for (int s = 0; s < 200; ++s) {
            float b[4] = {u(rng), u(rng), u(rng), u(rng)};
            const float sum = b[0] + b[1] + b[2] + b[3];
            glm::vec3 X(0.0f);
            for (int i = 0; i < 4; ++i) X += b[i] / sum * tw.mesh.volumeCoords[std::size_t(v[i])];
            const float val = vol(X);
            outside += val < r[t].x - 1e-6f || val > r[t].y + 1e-6f;
            ++checked;
        }
    }
    EXPECT_EQ(outside, 0) << "of " << checked << " samples inside tets";
}

TEST(TetRayClassifier, EmptySpaceSkippingDrawsTheSamePictureWithFewerSamples) {
    // The twisted mesh over the whole volume: the phantom's ball leaves its corners empty.
    const study::Phantom ph = study::makePhantom(kN);
    const TetMesh mesh = study::makeCubeMesh(12, kN, glm::vec3(0.0f), glm::vec3(float(kN - 1)));
    auto r = makeCpuRenderer();
    r->setVolume(ph.voxels, ph.dims);
    r->setTransferFunction(study::phantomTransfer());
    r->setMesh(prepareMesh(mesh));
    r->setPositions(study::deformed(mesh, study::defaultTwist(kN)));
    const Camera cam = lookAt(glm::vec3(95.0f, -120.0f, 70.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 30.0f, 64, 64);
    for (Rounding rounding : {Rounding::Floor, Rounding::Ceil, Rounding::None}) {
        Params p = fvr(rounding, 0.5f);
        p.shade = 1;
        p.earlyTermination = 0.99f;
        Image off, on;
        r->render(cam, p, off);
        p.emptySkip = 1;
        r->render(cam, p, on);
        const double db = psnr(on, off);
        std::printf("%s: empty-space skipping %.2f vs %.2f samples per ray, %.1f dB against off\n", roundingName(rounding),
                    on.samplesPerTracedRay, off.samplesPerTracedRay, db);
        EXPECT_LT(on.samplesPerTracedRay, 0.85 * off.samplesPerTracedRay) << roundingName(rounding);
        EXPECT_GT(db, 45.0) << roundingName(rounding) << ": skipping only transparent tets must not change the picture";
    }
    // An opaque transfer function leaves nothing to skip: the same samples.
    r->setTransferFunction(TransferFunction{{{0.0f, {1, 1, 1}, 0.02f}, {1.0f, {1, 1, 1}, 0.02f}}});
    Params p = fvr(Rounding::Floor, 0.5f);
    Image off, on;
    r->render(cam, p, off);
    p.emptySkip = 1;
    r->render(cam, p, on);
    EXPECT_EQ(on.samplesPerTracedRay, off.samplesPerTracedRay);
}

TEST(TetRayClassifier, AdaptiveStepsAreExactWhereTheClassifiedVolumeIsUniform) {
    // Uniform density, exact per-segment weights (no rounding): the opacity is a function of the
    // chord whatever the step, so a 4× step must give the same opacity with a quarter of the samples.
    const float a = 0.03f;
    const study::Phantom uni = study::makeUniform(kN, 0.5f);
    const TetMesh mesh = study::makeCubeMesh(6, kN, kLo, kHi);
    auto r = makeCpuRenderer();
    r->setVolume(uni.voxels, uni.dims);
    r->setTransferFunction(TransferFunction{{{0.0f, {1, 1, 1}, a}, {1.0f, {1, 1, 1}, a}}});
    r->setMesh(prepareMesh(mesh));
    const glm::vec3 off(0.5f * float(kN - 1));
    const Camera cam = lookAt(glm::vec3(80.0f, -100.0f, 40.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1), 32.0f, 48, 48);
    Params p = fvr(Rounding::None, 0.5f);
    Image base, adaptive;
    r->render(cam, p, base);
    p.adaptiveMaxScale = 4.0f;
    r->render(cam, p, adaptive);
    float worst = 0.0f;
    for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
            const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
            float t0, t1;
            const float chord = rayBox(cam.eye, d, kLo - off, kHi - off, t0, t1) ? t1 - t0 : 0.0f;
            worst = std::max(worst, std::abs(adaptive.rgba[std::size_t(y * cam.width + x)].w - (1.0f - std::pow(1.0f - a, chord))));
        }
    std::printf("adaptive 4x: %.1f vs %.1f samples per ray, worst opacity error %.2g\n", adaptive.samplesPerTracedRay,
                base.samplesPerTracedRay, worst);
    EXPECT_LT(worst, 2e-3f);
    // No rounding restarts in every tet: ceil(len / 4·step) samples per segment, not a quarter.
    EXPECT_LT(adaptive.samplesPerTracedRay, 0.45 * base.samplesPerTracedRay);
    // Where the classified values vary across the tets (the layered phantom under a steep ramp)
    // the step stays (nearly everywhere) the base step.
    const study::Phantom ph = study::makePhantom(kN);
    r->setVolume(ph.voxels, ph.dims);
    r->setTransferFunction(TransferFunction{{{0.0f, {0, 0, 0}, 0.0f}, {1.0f, {1, 1, 1}, 1.0f}}});
    Image varied, variedBase;
    r->render(cam, p, varied);
    p.adaptiveMaxScale = 1.0f;
    r->render(cam, p, variedBase);
    EXPECT_GT(varied.samplesPerTracedRay, 0.95 * variedBase.samplesPerTracedRay);
}
