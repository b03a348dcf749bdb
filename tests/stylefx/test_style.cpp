// SPDX-License-Identifier: GPL-2.0-or-later
// Lit-sphere styles: where the highlight sits, that every shaded style shares it, the contour
// ring, central transparency, unshaded and textured styles, the style transfer function, JSON
// round trips and every bad-input case.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "stylefx/core/style.h"
#include "stylefx/io/library_io.h"
#include "tests/support/test_data.h"
#include "viewer/core/offscreen.h"

using namespace trephine;
using namespace trephine::stylefx;

namespace {

constexpr int kSize = 128;

/// The pixel with the largest luminance of the unpremultiplied colour.
glm::ivec2 brightest(const SphereMap& m) {
    glm::ivec2 best(0);
    float lum = -1.0f;
    for (int y = 0; y < m.size; ++y)
        for (int x = 0; x < m.size; ++x) {
            const glm::vec4 c = m.at(x, y);
            if (c.w < 0.5f) continue;
            const float l = (c.x + c.y + c.z) / c.w;
            if (l > lum) { lum = l; best = {x, y}; }
        }
    return best;
}

/// Pixel of the sphere map showing the eye-space normal n.
glm::vec2 pixelOf(const glm::vec3& n, int size) {
    return {(0.5f * (n.x + 1.0f)) * float(size) - 0.5f, (0.5f * (1.0f - n.y)) * float(size) - 0.5f};
}

} // namespace

TEST(Style, TheHighlightSitsWhereTheSharedLightReflectsForEveryShadedStyle) {
    const StyleLibrary lib = defaultLibrary();
    for (const glm::vec3 light : {glm::vec3(-0.42f, 0.52f, 0.74f), glm::vec3(0.6f, -0.2f, 0.77f), glm::vec3(0.0f, 0.0f, 1.0f)}) {
        const glm::vec3 L = glm::normalize(light);
        const glm::vec3 H = glm::normalize(L + glm::vec3(0, 0, 1)); // the normal that reflects L to the eye
        const glm::vec2 expect = pixelOf(H, kSize);
        for (Style s : lib.styles) {
            if (!s.shaded) continue;
            s.contour.on = false;
            s.central.on = false;
            s.texture = nullptr;
            s.ambient = s.diffuse = 0.0f; // the specular term alone
            s.specular = std::min(s.specular, 1.0f);
            const glm::ivec2 b = brightest(synthesize(s, L, kSize));
            EXPECT_LT(glm::length(glm::vec2(b) - expect), 2.5f) << s.name << " light " << light.x << "," << light.y;
        }
    }
}

TEST(Style, ContourRingHasItsColourAtTheRimWhateverTheLight) {
    Style s;
    s.colour = glm::vec3(0.2f, 0.5f, 0.9f);
    s.contour.on = true;
    s.contour.colour = glm::vec3(1.0f, 0.9f, 0.0f);
    s.contour.width = 0.15f;
    for (const glm::vec3 light : {glm::vec3(1, 0, 0.1f), glm::vec3(-1, 1, 0.2f), glm::vec3(0, 0, 1)}) {
        const SphereMap m = synthesize(s, glm::normalize(light), kSize);
        for (int k = 0; k < 16; ++k) { // points on a circle at 93 % of the radius, all around
            const float a = 2.0f * float(M_PI) * float(k) / 16.0f;
            const glm::vec2 p = pixelOf(glm::vec3(0.93f * std::cos(a), 0.93f * std::sin(a), 0.0f), kSize);
            const glm::vec4 c = m.at(int(std::lround(p.x)), int(std::lround(p.y)));
            EXPECT_NEAR(c.x / c.w, 1.0f, 0.02f);
            EXPECT_NEAR(c.y / c.w, 0.9f, 0.02f);
            EXPECT_NEAR(c.z / c.w, 0.0f, 0.02f);
        }
        // Inside, the lit colour (not the contour).
        const glm::vec4 mid = m.at(kSize / 2, kSize / 2);
        EXPECT_GT(mid.z, mid.x);
    }
}

TEST(Style, CentralTransparencyLeavesOneMinusAmountAtTheCentreAndAnOpaqueRim) {
    Style s;
    s.central.on = true;
    for (float amount : {0.3f, 0.8f, 1.0f}) {
        s.central.amount = amount;
        const SphereMap m = synthesize(s, glm::vec3(0, 0, 1), kSize);
        EXPECT_NEAR(m.at(kSize / 2, kSize / 2).w, 1.0f - amount, 0.01f);
        const glm::vec2 rim = pixelOf(glm::vec3(0.97f, 0.0f, 0.243f), kSize);
        EXPECT_GT(m.at(int(rim.x), int(rim.y)).w, 0.75f);
    }
    // Contour-only: contour + full central transparency shows just the ring.
    s.central.amount = 1.0f;
    s.contour.on = true;
    s.contour.colour = glm::vec3(1, 0, 0);
    const SphereMap m = synthesize(s, glm::vec3(0, 0, 1), kSize);
    EXPECT_LT(m.at(kSize / 2, kSize / 2).w, 0.01f);
    const glm::vec2 rim = pixelOf(glm::vec3(0.95f, 0.0f, 0.31f), kSize);
    EXPECT_GT(m.at(int(rim.x), int(rim.y)).w, 0.95f);
    EXPECT_EQ(m.at(0, 0), glm::vec4(0.0f)) << "outside the disc is transparent";
}

TEST(Style, UnshadedIsUniformAndTexturedSamplesItsTexture) {
    Style s;
    s.shaded = false;
    s.colour = glm::vec3(0.1f, 0.6f, 0.3f);
    const SphereMap flat = synthesize(s, glm::vec3(1, 1, 1), kSize);
    for (int y = 8; y < kSize - 8; y += 7)
        for (int x = 8; x < kSize - 8; x += 7) {
            if (!sphereNormal(x, y, kSize) || glm::length(glm::vec2(x, y) - glm::vec2(kSize / 2.0f)) > 0.45f * kSize) continue;
            EXPECT_LT(glm::length(glm::vec3(flat.at(x, y)) - s.colour), 1e-5f);
        }
    // A texture whose left half is red and right half blue, mapped across the sphere.
    auto t = std::make_shared<Texture>();
    t->width = 8;
    t->height = 8;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) t->rgb.push_back(x < 4 ? glm::vec3(1, 0, 0) : glm::vec3(0, 0, 1));
    s.texture = t;
    const SphereMap tex = synthesize(s, glm::vec3(0, 0, 1), kSize);
    const glm::vec4 left = tex.at(kSize / 4, kSize / 2), right = tex.at(3 * kSize / 4, kSize / 2);
    EXPECT_GT(left.x, 0.9f);
    EXPECT_LT(left.z, 0.1f);
    EXPECT_GT(right.z, 0.9f);
    EXPECT_LT(right.x, 0.1f);
    // The renderers' lookup with an eye-space normal finds the same pixels.
    EXPECT_GT(tex.lookup(glm::vec3(-0.5f, 0.0f, 0.866f)).x, 0.9f);
    EXPECT_EQ(tex.lookup(glm::vec3(0.5f, 0.0f, -0.866f)), tex.lookup(glm::vec3(-0.5f, 0.0f, 0.866f)))
        << "a back-facing normal looks up its opposite, the side facing the viewer";
}

TEST(Style, TransferFunctionBlendsStylesAcrossRamps) {
    StyleLibrary lib = defaultLibrary();
    const int skin = lib.indexOf("skin"), bone = lib.indexOf("bone");
    ASSERT_GE(skin, 0);
    ASSERT_GE(bone, 0);
    const StyleBlend inSkin = lib.blend(lib.ct, 0.0f);
    EXPECT_EQ(inSkin.styleA, skin);
    EXPECT_NEAR(inSkin.opacity, 0.35f, 1e-6f);
    const StyleBlend inBone = lib.blend(lib.ct, 1000.0f);
    EXPECT_EQ(inBone.styleA, bone);
    EXPECT_NEAR(inBone.opacity, 0.6f, 1e-6f);
    EXPECT_EQ(lib.blend(lib.ct, -1000.0f).styleA, -1) << "air";
    const StyleBlend ramp = lib.blend(lib.ct, 175.0f); // half way down skin's ramp, half way up bone's
    EXPECT_TRUE((ramp.styleA == skin && ramp.styleB == bone) || (ramp.styleA == bone && ramp.styleB == skin));
    EXPECT_NEAR(ramp.weightB, 0.5f, 0.01f);
}

TEST(Style, LibraryRoundTripAndBadInputNamesTheFileAndTheProblem) {
    const std::string dir = test::scratchDir("styles");
    StyleLibrary lib = defaultLibrary();
    ASSERT_EQ(lib.styles.size(), 6u);
    // A textured style with a real PNG next to the library.
    viewer::RgbImage png;
    png.width = png.height = 4;
    png.rgb.assign(4 * 4 * 3, 200);
    viewer::writePng(png, dir + "/bone.png");
    lib.styles[1].texturePath = "bone.png";
    saveLibrary(lib, dir + "/lib.json");
    const StyleLibrary back = loadLibrary(dir + "/lib.json");
    EXPECT_EQ(toJson(back), toJson(lib));
    ASSERT_TRUE(back.styles[1].texture);
    EXPECT_NEAR(back.styles[1].texture->rgb[0].x, 200.0f / 255.0f, 1e-6f);

    std::string e0;
    test::writeFile(dir + "/bad.json", "{ nope");
    EXPECT_NE(test::errorOf([&] { loadLibrary(dir + "/bad.json"); }).find("not valid JSON"), std::string::npos);
    std::string text = toJson(lib);
    test::writeFile(dir + "/v9.json", std::string(text).replace(text.find("\"version\": 1"), 12, "\"version\": 9"));
    EXPECT_NE(test::errorOf([&] { loadLibrary(dir + "/v9.json"); }).find("version 9 is not supported"), std::string::npos);
    // A schema of the wrong JSON type (fuzz_style_json: an uncaught type_error, a crash) is refused.
    test::writeFile(dir + "/schema.json", std::string(text).replace(text.find("\"trephine-styles\""), 17, "[1, 2]"));
    e0 = test::errorOf([&] { loadLibrary(dir + "/schema.json"); });
    EXPECT_NE(e0.find("schema.json"), std::string::npos) << e0;
    StyleLibrary missing = lib;
    missing.styles[1].texturePath = "nowhere.png";
    saveLibrary(missing, dir + "/missing.json");
    std::string e = test::errorOf([&] { loadLibrary(dir + "/missing.json"); });
    EXPECT_NE(e.find("nowhere.png not found"), std::string::npos) << e;
    EXPECT_NE(e.find("'bone'"), std::string::npos) << e;
    test::writeFile(dir + "/notimage.png", "this is text, not a PNG");
    StyleLibrary notImage = lib;
    notImage.styles[1].texturePath = "notimage.png";
    saveLibrary(notImage, dir + "/notimage.json");
    e = test::errorOf([&] { loadLibrary(dir + "/notimage.json"); });
    EXPECT_NE(e.find("not a readable PNG"), std::string::npos) << e;
    StyleLibrary reversed = lib;
    std::swap(reversed.ct.ranges[0].lo, reversed.ct.ranges[0].hi);
    e = test::errorOf([&] { saveLibrary(reversed, dir + "/rev.json"); });
    EXPECT_NE(e.find("reversed"), std::string::npos) << e;
    EXPECT_FALSE(std::filesystem::exists(dir + "/rev.json"));
    StyleLibrary overlap = lib;
    overlap.ct.ranges[1].lo = 50.0f;
    e = test::errorOf([&] { overlap.validate("lib"); });
    EXPECT_NE(e.find("overlaps"), std::string::npos) << e;
}

#include "planning/case/patient_case.h"
#include "stylefx/render/styled_render.h"

TEST(StyleRender, CentralTransparencyOnTheSkinShowsTheSkullOfTheDefaultCt) {
    const PatientCase c = PatientCase::open(test::defaultCaseDir());
    const Image ct = c.ct();
    StyleLibrary lib = defaultLibrary();
    StyledRenderOptions o;
    o.width = o.height = 160;
    const viewer::RgbImage seeThrough = renderStyledCt(ct, lib, o);
    lib.styles[std::size_t(lib.indexOf("skin"))].central.on = false;
    const viewer::RgbImage opaqueSkin = renderStyledCt(ct, lib, o);
    // The skull alone (the skin's range made transparent) is what the effect should reveal: in
    // the middle of the face the see-through rendering is much closer to it than the opaque one.
    StyleLibrary boneOnly = lib;
    boneOnly.ct.ranges[0].opacity = 0.0f;
    const viewer::RgbImage skull = renderStyledCt(ct, boneOnly, o);
    auto distance = [&](const viewer::RgbImage& a) {
        double s = 0;
        int n = 0;
        for (int y = 50; y < 110; ++y)
            for (int x = 50; x < 110; ++x, ++n)
                for (int k = 0; k < 3; ++k) s += std::abs(double(a.px(x, y)[k]) - double(skull.px(x, y)[k]));
        return s / (3.0 * n);
    };
    const double dSee = distance(seeThrough), dOpaque = distance(opaqueSkin);
    EXPECT_LT(dSee, 0.85 * dOpaque) << "see-through " << dSee << " vs opaque skin " << dOpaque << " (mean |Δ| to the skull alone)";
    EXPECT_GT(dOpaque, 10.0) << "the opaque skin hides the skull";
    EXPECT_EQ(seeThrough.px(2, 2)[0], opaqueSkin.px(2, 2)[0]);
    viewer::writePng(seeThrough, test::scratchDir("styles-render") + "/styled.png");
    if (getenv("STYLE_DUMP")) { viewer::writePng(seeThrough, "/tmp/st_on.png"); viewer::writePng(opaqueSkin, "/tmp/st_off.png"); }
}
