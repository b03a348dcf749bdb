// SPDX-License-Identifier: GPL-2.0-or-later
// The CUDA backend of the tetrahedral ray caster against the CPU backend (same kernel; the GPU
// samples the volume through hardware-filtered textures), and deformed positions read straight
// from the FEM's device buffer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "simulation/fem/tled.h"
#include "viewer/tetray/study.h"
#include "viewer/tetray/tetray.h"

using namespace trephine;
using namespace trephine::tetray;

namespace {
constexpr int kN = 64;
Params params(Mode mode, int smoothRay, int smoothGradient) {
    Params p;
    p.mode = mode;
    p.step = 0.5f;
    p.isovalue = 0.3f;
    p.smoothRay = smoothRay;
    p.smoothGradient = smoothGradient;
    p.headlight = 0;
    p.lightDir = glm::normalize(glm::vec3(0.4f, -0.7f, 0.6f));
    return p;
}
} // namespace

TEST(TetRayCuda, AgreesWithTheCpuBackend) {
    auto gpu = makeCudaRenderer();
    if (!gpu) GTEST_SKIP() << "needs an NVIDIA GPU and this machine has none; the CPU backend's oracles run here, and this "
                               "comparison runs with `ctest -L gpu` on the GPU machine (passed on an H100 and an H200)";
    auto cpu = makeCpuRenderer();
    const study::Phantom ph = study::makePhantom(kN);
    const TetMesh mesh = study::makeCubeMesh(8, kN, glm::vec3(0.0f), glm::vec3(float(kN - 1)));
    const std::vector<glm::vec3> pos = study::deformed(mesh, study::defaultPush(kN));
    const PreparedMesh pm = prepareMesh(mesh);
    for (Renderer* r : {cpu.get(), gpu.get()}) {
        r->setMesh(pm);
        r->setVolume(ph.voxels, ph.dims);
        r->setTransferFunction(study::phantomTransfer());
        r->setPositions(pos);
    }
    const Camera cam = study::studyCamera(kN, 160, 160);
    for (Mode mode : {Mode::Fvr, Mode::Isosurface})
        for (int sr : {0, 1})
            for (int sg : {0, 1}) {
                Image a, b;
                cpu->render(cam, params(mode, sr, sg), a);
                gpu->render(cam, params(mode, sr, sg), b);
                EXPECT_EQ(a.pixelsTraced, b.pixelsTraced);
                EXPECT_GE(psnr(a, b), 40.0) << "mode " << int(mode) << " smooth ray " << sr << " smooth gradients " << sg;
            }
    // The displacement tint (#21) on both backends: the same reddened frame.
    for (Mode mode : {Mode::Fvr, Mode::Isosurface})
        for (int sr : {0, 1}) {
            Params p = params(mode, sr, 0);
            p.tintMm = 3.0f;
            Image a, b, plain;
            cpu->render(cam, p, a);
            gpu->render(cam, p, b);
            gpu->render(cam, params(mode, sr, 0), plain);
            const double agree = psnr(a, b), differ = psnr(b, plain);
            std::printf("tint, mode %d, smooth ray %d: CPU vs CUDA %.1f dB; tinted vs plain %.1f dB\n", int(mode), sr, agree, differ);
            EXPECT_GE(agree, 40.0) << "tint, mode " << int(mode) << " smooth ray " << sr;
            EXPECT_LT(differ, 35.0) << "the tint shows";
        }
}

namespace {
/// Two lit-sphere styles by hand: a shaded one (colour from the normal) and a rim-only one
/// (central transparency: alpha = 1 - n_z), over the phantom's values 0.5..1 with a blend.
struct HandStyles {
    std::vector<glm::vec4> maps, lut;
    StyleView view;
    HandStyles() {
        constexpr int N = 32, L = 64;
        for (int k = 0; k < 2; ++k)
            for (int y = 0; y < N; ++y)
                for (int x = 0; x < N; ++x) {
                    const float nx = (float(x) + 0.5f) / N * 2 - 1, ny = 1 - (float(y) + 0.5f) / N * 2;
                    const float nz = std::sqrt(std::max(0.0f, 1 - nx * nx - ny * ny));
                    const glm::vec3 c = k == 0 ? glm::vec3(0.5f + 0.5f * nx, 0.5f + 0.5f * ny, 0.3f + 0.7f * nz) : glm::vec3(1.0f, 0.3f, 0.2f);
                    const float a = k == 0 ? 1.0f : 1.0f - nz;
                    maps.push_back(glm::vec4(c * a, a));
                }
        for (int i = 0; i < L; ++i) {
            const float v = float(i) / float(L - 1); // 0..1
            const float w = glm::clamp((v - 0.6f) / 0.3f, 0.0f, 1.0f);
            lut.push_back(v < 0.5f ? glm::vec4(-1, -1, 0, 0) : glm::vec4(0, 1, w, 0.05f + 0.1f * v));
        }
        view.maps = maps.data();
        view.mapSize = N;
        view.count = 2;
        view.lut = lut.data();
        view.lutSize = L;
        view.lo = 0.0f;
        view.hi = 1.0f;
    }
};
} // namespace

TEST(TetRayCuda, LitSphereStylesAgreeWithTheCpuBackend) {
    // The same styled view of the deformed phantom on both backends, both modes: the CUDA backend
    // runs the CPU's lookup on device copies of the maps and the table (#21). And the styles take
    // effect there: the styled frame is far from the unstyled one.
    auto gpu = makeCudaRenderer();
    if (!gpu) GTEST_SKIP() << "needs an NVIDIA GPU and this machine has none (CI machines have none): it compares the CUDA "
                               "backend's styled frames (volume rendering and isosurface) with the CPU backend's, whose styled "
                               "renders TetRayStyles and the stylefx tests check here; it runs with `ctest -L gpu` on the GPU "
                               "machine (passed on an H100, 2026-12-22: bench/results/gpu_2026-12-22b)";
    auto cpu = makeCpuRenderer();
    const study::Phantom ph = study::makePhantom(kN);
    const TetMesh mesh = study::makeCubeMesh(8, kN, glm::vec3(0.0f), glm::vec3(float(kN - 1)));
    const std::vector<glm::vec3> pos = study::deformed(mesh, study::defaultPush(kN));
    const PreparedMesh pm = prepareMesh(mesh);
    const HandStyles styles;
    const Camera cam = study::studyCamera(kN, 160, 160);
    Image plain;
    gpu->setMesh(pm);
    gpu->setVolume(ph.voxels, ph.dims);
    gpu->setTransferFunction(study::phantomTransfer());
    gpu->setPositions(pos);
    gpu->render(cam, params(Mode::Fvr, 0, 0), plain);
    for (Renderer* r : {cpu.get(), gpu.get()}) {
        r->setMesh(pm);
        r->setVolume(ph.voxels, ph.dims);
        r->setTransferFunction(study::phantomTransfer());
        r->setPositions(pos);
        r->setStyles(styles.view);
    }
    for (int sg : {0, 1}) {
        Image a, b;
        cpu->render(cam, params(Mode::Fvr, 0, sg), a);
        gpu->render(cam, params(Mode::Fvr, 0, sg), b);
        EXPECT_EQ(a.pixelsTraced, b.pixelsTraced);
        const double agree = psnr(a, b), differ = psnr(b, plain);
        std::printf("styled, smooth gradients %d: CPU vs CUDA %.1f dB; styled vs unstyled (CUDA) %.1f dB\n", sg, agree, differ);
        EXPECT_GE(agree, 40.0) << "smooth gradients " << sg;
        EXPECT_LT(differ, 25.0) << "the styles change the picture";
    }
    // The isosurface: an isovalue the table styles (0.55) takes its style on both backends; one
    // it leaves unstyled (0.3, the phantom's) keeps the plain shading.
    for (const float iso : {0.3f, 0.55f}) {
        Params p = params(Mode::Isosurface, 0, 0);
        p.isovalue = iso;
        Image a, b, plainIso;
        gpu->setStyles(std::nullopt);
        gpu->render(cam, p, plainIso);
        gpu->setStyles(styles.view);
        cpu->render(cam, p, a);
        gpu->render(cam, p, b);
        const double agree = psnr(a, b), differ = psnr(b, plainIso);
        std::printf("styled isosurface at %.2f: CPU vs CUDA %.1f dB; styled vs unstyled (CUDA) %.1f dB\n", iso, agree, differ);
        EXPECT_GE(agree, 40.0) << "isovalue " << iso;
        if (iso < 0.5f)
            EXPECT_GE(differ, 60.0) << "an unstyled isovalue keeps its shading";
        else
            EXPECT_LT(differ, 25.0) << "the styled isovalue changes the picture";
    }
    StyleView bad = styles.view;
    bad.lutSize = 1;
    EXPECT_THROW(gpu->setStyles(bad), Error);
    gpu->setStyles(std::nullopt);
    Image back;
    gpu->render(cam, params(Mode::Fvr, 0, 0), back);
    EXPECT_GE(psnr(back, plain), 60.0) << "styles off: the transfer function's picture again";
}

TEST(TetRayCuda, ReadsTheDeformationStraightFromTheFemDeviceBuffer) {
    if (!fem::cudaBackendAvailable()) GTEST_SKIP() << "needs an NVIDIA GPU (the FEM's device buffer) and this machine has none; runs with "
                                                         "`ctest -L gpu` on the GPU machine (passed on an H100 and an H200)";
    auto gpu = makeCudaRenderer();
    ASSERT_TRUE(gpu);
    const study::Phantom ph = study::makePhantom(kN);
    const TetMesh mesh = study::makeCubeMesh(6, kN, glm::vec3(0.0f), glm::vec3(float(kN - 1)));
    fem::FemOptions fo;
    fem::TledSolver solver(mesh, {fem::Tissue{}}, fo, fem::makeCudaBackend());
    // Push the top face down by 6 mm with the bottom fixed, and let it settle a little.
    const float top = mesh.positions.back().z, bottom = mesh.positions.front().z;
    std::vector<int> fixed;
    for (int i = 0; i < int(mesh.vertexCount()); ++i) {
        if (mesh.positions[std::size_t(i)].z == bottom) fixed.push_back(i);
        if (mesh.positions[std::size_t(i)].z == top) solver.prescribe(i, mesh.positions[std::size_t(i)] - glm::vec3(0, 0, 6.0f));
    }
    solver.fixNodes(fixed);
    ASSERT_TRUE(solver.advance(0.05));
    const std::vector<glm::vec3> host = solver.positionsMm();
    ASSERT_TRUE(solver.backend().displacementBufferOnDevice());
    gpu->setMesh(prepareMesh(mesh));
    gpu->setVolume(ph.voxels, ph.dims);
    gpu->setTransferFunction(study::phantomTransfer());
    const Camera cam = study::studyCamera(kN, 128, 128);
    Image direct, copied, rest;
    gpu->render(cam, params(Mode::Fvr, 0, 0), rest);
    solver.backend().synchronize();
    gpu->setDisplacementBuffer(solver.displacementBuffer(), 1000.0);
    gpu->render(cam, params(Mode::Fvr, 0, 0), direct);
    gpu->setPositions(host);
    gpu->render(cam, params(Mode::Fvr, 0, 0), copied);
    EXPECT_GE(psnr(direct, copied), 60.0);
    EXPECT_LT(psnr(direct, rest), 40.0) << "the deformation must show";
}
