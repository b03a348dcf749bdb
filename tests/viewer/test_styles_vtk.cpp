// SPDX-License-Identifier: GPL-2.0-or-later
// Lit-sphere styles in RigidVolumeMapper (VTK's GPU ray caster on Mesa llvmpipe under Xvfb)
// against the CPU reference (the tetrahedral ray caster's straight path, stylefx/render) on the
// default CT, in full volume rendering and in the refined isosurface; and the style effects on
// the GPU path: the highlight where the shared light puts it, contours at silhouettes, central
// transparency showing the skull through the skin.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkVolume.h>

#include "planning/case/patient_case.h"
#include "stylefx/io/library_io.h"
#include "stylefx/render/packed_styles.h"
#include "stylefx/render/styled_render.h"
#include "tests/support/test_data.h"
#include "viewer/core/rigid_study.h"
#include "viewer/core/vtk_image.h"

using namespace trephine;
using namespace trephine::stylefx;
using viewer::rigid::Frame;
using viewer::rigid::Scene;

namespace {

void keep(const Frame& f, const char* name) {
    if (const char* dir = std::getenv("TREPHINE_TEST_IMAGES")) {
        std::filesystem::create_directories(dir);
        viewer::rigid::writePng(f, std::string(dir) + "/" + name + ".png");
    }
}

struct CtScene {
    Image ct;
    vtkSmartPointer<vtkImageData> image;
    StyledCamera camera;
    Scene scene;
    CtScene(int w, int h) : ct(PatientCase::open(test::defaultCaseDir()).ct()), scene(w, h) {
        image = viewer::toVtkImage(ct);
        scene.setInput(image);
        scene.volume()->SetUserMatrix(viewer::patientMatrix(ct.geometry()));
        camera = frontCamera(ct);
        scene.lookAt({camera.eye.x, camera.eye.y, camera.eye.z}, {camera.focal.x, camera.focal.y, camera.focal.z},
                     {camera.up.x, camera.up.y, camera.up.z});
    }
};

// Mean |difference| (0-255) between two frames over the pixels of a box (bottom-up rows).
double meanDiff(const Frame& a, const Frame& b, int x0, int y0, int x1, int y1) {
    double s = 0;
    int n = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x, ++n)
            for (int k = 0; k < 3; ++k) {
                const std::size_t i = 3 * (std::size_t(y) * std::size_t(a.width) + std::size_t(x)) + std::size_t(k);
                s += std::abs(double(a.rgb[i]) - double(b.rgb[i])) * 255.0;
            }
    return s / (3.0 * n);
}

// A k×k box downsampling (supersampled frames: edge pixels of thin bone are ill-conditioned at the
// sub-pixel scale, so single-sample frames of two exact renderers differ there).
Frame downsample(const Frame& f, int k) {
    Frame o;
    o.width = f.width / k;
    o.height = f.height / k;
    o.rgb.assign(std::size_t(3) * o.width * o.height, 0.0f);
    for (int y = 0; y < o.height * k; ++y)
        for (int x = 0; x < o.width * k; ++x)
            for (int c = 0; c < 3; ++c)
                o.rgb[3 * (std::size_t(y / k) * o.width + std::size_t(x / k)) + std::size_t(c)] +=
                    f.rgb[3 * (std::size_t(y) * f.width + std::size_t(x)) + std::size_t(c)] / float(k * k);
    return o;
}

constexpr float kVtkOpacityThreshold = 1.0f - 1.0f / 255.0f; // where VTK's ray loop stops

} // namespace

TEST(StyledVtk, FullVolumeRenderingAgreesWithTheCpuReferenceOnTheDefaultCt) {
    const int W = 200, H = 200;
    CtScene s(W, H);
    const StyleLibrary lib = defaultLibrary();
    s.scene.setComposite("CT-Bone");
    s.scene.setSampleDistance(0.5);
    const Frame plain = s.scene.render();
    s.scene.mapper()->SetStyleLibrary(pack(lib, lib.ct));
    s.scene.mapper()->StyleRenderingOn();
    const Frame gpu = s.scene.render();
    EXPECT_TRUE(s.scene.mapper()->GetLastRenderStyled());
    StyledRenderOptions o;
    o.width = W;
    o.height = H;
    o.stepMm = 0.5f;
    o.earlyTermination = kVtkOpacityThreshold;
    const Frame cpu = viewer::rigid::frameOf(renderStyled(s.ct, lib, lib.ct, s.camera, o));
    keep(gpu, "styles_vtk_fvr");
    keep(cpu, "styles_cpu_fvr");
    const double db = viewer::rigid::psnr(gpu, cpu), dbPlain = viewer::rigid::psnr(plain, cpu);
    std::printf("FVR styled: VTK vs CPU %.1f dB; unstyled VTK vs styled CPU %.1f dB\n", db, dbPlain);
    EXPECT_GE(db, 40.0);
    EXPECT_LT(dbPlain, 25.0) << "the styles change the picture (else the comparison proves nothing)";
    // Jittering keeps working under styles: ray starts move within a step (the picture changes a
    // little, like sampling noise) and nothing else does.
    s.scene.mapper()->SetJitter(1.0);
    const Frame jittered = s.scene.render();
    s.scene.mapper()->SetJitter(0.0);
    const double dbJitter = viewer::rigid::psnr(jittered, gpu);
    std::printf("FVR styled: jittered vs not %.1f dB\n", dbJitter);
    EXPECT_LT(dbJitter, 60.0) << "jitter moved the samples";
    EXPECT_GT(dbJitter, 30.0) << "and only within a step";
    s.scene.mapper()->StyleRenderingOff();
    const Frame off = s.scene.render();
    EXPECT_FALSE(s.scene.mapper()->GetLastRenderStyled());
    EXPECT_GT(viewer::rigid::psnr(off, plain), 60.0) << "styles off: the plain rendering again";
    // A packed library whose sizes disagree is refused with the sizes named; the mapper keeps its own.
    tetray::PackedStyles bad = pack(lib, lib.ct);
    bad.maps.pop_back();
    const std::string e = test::errorOf([&] { s.scene.mapper()->SetStyleLibrary(bad); });
    EXPECT_NE(e.find("sizes disagree"), std::string::npos) << e;
    EXPECT_TRUE(s.scene.mapper()->HasStyleLibrary());
}

TEST(StyledVtk, RefinedIsosurfaceWithTheBoneStyleAgreesWithTheCpuReferenceOnTheDefaultCt) {
    // Rendered at 400² and compared box-filtered to 200²: at single samples the silhouettes of
    // thin bone are ill-conditioned below a pixel (the CPU reference against itself with the
    // camera moved by 0.09 pixel: 40.2 dB, 34 pixels off by more than 30 of 255), so two exact
    // renderers differ there by more than they differ anywhere else (single-sample at 200², the bone
    // style untextured: 38.7 dB,
    // 74 such pixels, with 9,029 of 9,034 hit depths within 0.05 mm of each other).
    const int W = 400, H = 400;
    CtScene s(W, H);
    const StyleLibrary lib = defaultLibrary();
    s.scene.setIsosurfaces({400}, {{1.0, 1.0, 1.0}});
    s.scene.setSampleDistance(0.5);
    s.scene.mapper()->SetStyleLibrary(pack(lib, lib.ct));
    s.scene.mapper()->StyleRenderingOn();
    const Frame gpu = s.scene.render(0);
    StyledRenderOptions o;
    o.width = W;
    o.height = H;
    // The CPU reference finds each pixel's first crossing exactly, cell by cell, as the GPU path does.
    o.isosurface = true;
    o.isovalue = 400.0f;
    const Frame cpu = viewer::rigid::frameOf(renderStyled(s.ct, lib, lib.ct, s.camera, o));
    keep(gpu, "styles_vtk_iso");
    keep(cpu, "styles_cpu_iso");
    const double db = viewer::rigid::psnr(downsample(gpu, 2), downsample(cpu, 2)), dbSingle = viewer::rigid::psnr(gpu, cpu);
    s.scene.mapper()->StyleRenderingOff();
    const Frame plain = s.scene.render(0);
    const double dbPlain = viewer::rigid::psnr(downsample(plain, 2), downsample(cpu, 2));
    std::printf("iso styled: VTK vs CPU %.1f dB (2x2 supersampled; %.1f dB single-sample at 400^2); unstyled VTK vs styled CPU %.1f dB\n",
                db, dbSingle, dbPlain);
    EXPECT_GE(db, 40.0);
    EXPECT_LT(dbPlain, 30.0) << "the bone style changes the picture";
}

namespace {

// An analytic sphere (r = 20 about (32, 32, 32)) drawn as a styled refined isosurface, seen from
// +z far away (eye space = world axes), with one style over the isovalue.
struct SphereScene {
    Scene scene{200, 200};
    vtkSmartPointer<vtkImageData> image = viewer::rigid::sphereVolume(64, 20, {32, 32, 32});
    SphereScene() {
        scene.setInput(image);
        scene.setIsosurfaces({400}, {{1.0, 1.0, 1.0}});
        scene.setSampleDistance(0.5);
        scene.lookAt({32, 32, 32 + 250}, {32, 32, 32}, {0, 1, 0});
    }
    Frame render(const StyleLibrary& lib) {
        scene.mapper()->SetStyleLibrary(pack(lib, lib.ct));
        scene.mapper()->StyleRenderingOn();
        return scene.render();
    }
    // Projected centre and silhouette radius (pixels): 20 mm at 250 mm, 30° vertical field.
    double cx() const { return 100.0; }
    double cy() const { return 100.0; }
    double radiusPx() const { return 100.0 * (20.0 / std::sqrt(250.0 * 250.0 - 400.0)) / std::tan(M_PI / 12.0); }
};

StyleLibrary oneStyle(const Style& st) {
    StyleLibrary lib;
    lib.styles.push_back(st);
    lib.ct.ranges.push_back({st.name, 300.0f, 3000.0f, 1.0f, 0.0f});
    return lib;
}

} // namespace

TEST(StyledVtk, TheHighlightSitsWhereTheSharedLightPutsItAndFollowsTheLight) {
    Style st;
    st.name = "glossy";
    st.colour = {0.5f, 0.3f, 0.2f};
    st.specular = 1.0f;
    st.shininess = 60.0f;
    SphereScene s;
    for (const glm::vec3 light : {glm::vec3(-0.4f, 0.5f, 0.75f), glm::vec3(0.6f, -0.3f, 0.75f)}) {
        StyleLibrary lib = oneStyle(st);
        lib.light = glm::normalize(light);
        // Where the sphere map is brightest: the normal the shared light's highlight sits on (the
        // centroid of the texels within 2 % of the peak: a clamped highlight is a small plateau).
        const SphereMap map = synthesize(st, lib.light, 128);
        float best = -1;
        for (const glm::vec4& c : map.rgba) best = std::max(best, c.x + c.y + c.z);
        glm::vec3 nBest(0);
        for (int y = 0; y < map.size; ++y)
            for (int x = 0; x < map.size; ++x)
                if (const auto n = sphereNormal(x, y, map.size)) {
                    const glm::vec4 c = map.at(x, y);
                    if (c.x + c.y + c.z >= 0.98f * best) nBest += *n;
                }
        nBest = glm::normalize(nBest);
        const Frame f = s.render(lib);
        keep(f, light.x < 0 ? "styles_vtk_highlight_a" : "styles_vtk_highlight_b");
        float fBest = -1;
        for (std::size_t i = 0; i < f.rgb.size(); i += 3) fBest = std::max(fBest, f.rgb[i] + f.rgb[i + 1] + f.rgb[i + 2]);
        double bx = 0, by = 0;
        int nb = 0;
        for (int y = 0; y < f.height; ++y)
            for (int x = 0; x < f.width; ++x) {
                const std::size_t i = 3 * (std::size_t(y) * std::size_t(f.width) + std::size_t(x));
                if (f.rgb[i] + f.rgb[i + 1] + f.rgb[i + 2] >= 0.98f * fBest) bx += x + 0.5, by += y + 0.5, ++nb;
            }
        bx /= nb;
        by /= nb;
        // The normal (u, v, ·) shows at centre + R·(u, v) on the screen (bottom-up rows: v up).
        const double ex = s.cx() + s.radiusPx() * nBest.x, ey = s.cy() + s.radiusPx() * nBest.y;
        std::printf("light (%.2f, %.2f, %.2f): highlight at (%.1f, %.1f) over %d pixels, expected (%.1f, %.1f)\n", lib.light.x,
                    lib.light.y, lib.light.z, bx, by, nb, ex, ey);
        // Perspective puts the front of the sphere up to 8 % further out than the silhouette's scale.
        EXPECT_LT(std::hypot(bx - ex, by - ey), 0.1 * s.radiusPx());
        EXPECT_GT(fBest, 2.0f) << "a highlight, not a dull maximum";
    }
}

TEST(StyledVtk, ContourColourSitsAtTheSilhouetteAndNotInside) {
    Style st;
    st.name = "outlined";
    st.colour = {0.8f, 0.8f, 0.8f};
    st.contour.on = true;
    st.contour.colour = {0.0f, 1.0f, 0.0f};
    st.contour.width = 0.2f;
    SphereScene s;
    const Frame f = s.render(oneStyle(st));
    keep(f, "styles_vtk_contour");
    int rim = 0, rimGreen = 0, inner = 0, innerGreen = 0;
    for (int y = 0; y < f.height; ++y)
        for (int x = 0; x < f.width; ++x) {
            const double r = std::hypot(x + 0.5 - s.cx(), y + 0.5 - s.cy()) / s.radiusPx();
            const std::size_t i = 3 * (std::size_t(y) * std::size_t(f.width) + std::size_t(x));
            const bool green = f.rgb[i + 1] > 0.5f && f.rgb[i] < 0.2f && f.rgb[i + 2] < 0.2f;
            if (r > 0.9 && r < 0.97) ++rim, rimGreen += green;
            if (r < 0.6) ++inner, innerGreen += green;
        }
    std::printf("contour: %d of %d rim pixels green, %d of %d inner\n", rimGreen, rim, innerGreen, inner);
    EXPECT_GT(rimGreen, int(0.9 * rim));
    EXPECT_EQ(innerGreen, 0);
}

TEST(StyledVtk, CentralTransparencyOnTheSkinShowsTheSkullOfTheDefaultCt) {
    const int W = 160, H = 160;
    CtScene s(W, H);
    StyleLibrary lib = defaultLibrary();
    s.scene.setComposite("CT-Bone");
    s.scene.setSampleDistance(1.0);
    s.scene.mapper()->StyleRenderingOn();
    auto render = [&](const StyleLibrary& l) {
        s.scene.mapper()->SetStyleLibrary(pack(l, l.ct));
        return s.scene.render();
    };
    const Frame seeThrough = render(lib);
    lib.styles[std::size_t(lib.indexOf("skin"))].central.on = false;
    const Frame opaqueSkin = render(lib);
    StyleLibrary boneOnly = lib;
    boneOnly.ct.ranges[0].opacity = 0.0f;
    const Frame skull = render(boneOnly);
    keep(seeThrough, "styles_vtk_central_on");
    keep(opaqueSkin, "styles_vtk_central_off");
    const double dSee = meanDiff(seeThrough, skull, 50, 50, 110, 110), dOpaque = meanDiff(opaqueSkin, skull, 50, 50, 110, 110);
    std::printf("central transparency: mean |diff| to the skull alone %.1f (see-through) vs %.1f (opaque skin)\n", dSee, dOpaque);
    EXPECT_LT(dSee, 0.85 * dOpaque);
    EXPECT_GT(dOpaque, 10.0) << "the opaque skin hides the skull";
}
