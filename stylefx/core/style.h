// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Lit-sphere styles (reference section 3.3.3; Sloan et al. 2001; Bruckner & Gröller 2007):
/// a style is a material (base colour or a photo, ambient/diffuse/specular/shininess, shaded or
/// not) plus effects (contour highlighting, central transparency); a library of styles shares one
/// light direction, so every style is lit coherently; each style is synthesised into a sphere map
/// (the MatCap convention), which volume renderers look up with the eye-space normal; a style
/// transfer function maps data values to blends of styles and an opacity.
///
/// Frames: sphere maps and the light live in *eye space*: x right, y up, z toward the viewer; a
/// sphere-map pixel (x, y) (row 0 on top) shows the normal n = (u, v, √(1−u²−v²)) with
/// u = (2x+1)/N − 1, v = 1 − (2y+1)/N.
/// Pure C++ (std + GLM): no Qt, no VTK.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/common/error.h"

namespace trephine::stylefx {

inline constexpr int kLibraryVersion = 1;

/// An RGB texture (linear floats in [0, 1]), row 0 on top.
struct Texture {
    int width = 0, height = 0;
    std::vector<glm::vec3> rgb;
    glm::vec3 sample(float s, float t) const; ///< bilinear, s, t in [0, 1], clamped
};

struct Style {
    std::string name = "Style";
    glm::vec3 colour{0.8f, 0.8f, 0.8f};
    std::string texturePath;                 ///< relative to the library file; empty: colour
    std::shared_ptr<const Texture> texture;  ///< loaded pixels of texturePath
    float ambient = 0.25f, diffuse = 0.7f, specular = 0.3f, shininess = 24.0f;
    bool shaded = true;
    struct Contour {
        bool on = false;
        glm::vec3 colour{0.0f};
        float width = 0.2f; ///< fraction of the radius at the rim (0–1)
        bool operator==(const Contour&) const = default;
    } contour;
    struct Central {
        bool on = false;
        float amount = 0.8f;   ///< 1 − alpha at the centre
        float softness = 0.5f; ///< 0: a sharp hole, 1: a smooth fall-off to the rim
        bool operator==(const Central&) const = default;
    } central;
    bool operator==(const Style&) const = default; ///< the texture by its pixels' identity
};

/// One range of the style transfer function: values in [lo, hi] get `style` with `opacity` (per
/// unit of path); `ramp` (value units) blends into the neighbouring range or into transparency.
struct StyleRange {
    std::string style;
    float lo = 0, hi = 1;
    float opacity = 1.0f;
    float ramp = 0.0f;
    bool operator==(const StyleRange&) const = default;
};

struct StyleTransfer {
    std::vector<StyleRange> ranges; ///< ascending, not overlapping
    bool operator==(const StyleTransfer&) const = default;
};

/// The blend at one data value: up to two styles with weights, and an opacity.
struct StyleBlend {
    int styleA = -1, styleB = -1;
    float weightB = 0.0f; ///< weight of B (A has 1 − weightB)
    float opacity = 0.0f;
};

struct StyleLibrary {
    int version = kLibraryVersion;
    glm::vec3 light = glm::normalize(glm::vec3(-0.4f, 0.5f, 0.75f)); ///< eye space, toward the light
    std::vector<Style> styles;
    StyleTransfer ct, mri;

    int indexOf(const std::string& name) const; ///< −1 when absent
    /// Throws Error naming `what`: duplicate or empty names, out-of-range material values, or a
    /// transfer function with reversed, overlapping or unknown-style ranges.
    void validate(const std::string& what) const;
    StyleBlend blend(const StyleTransfer& tf, float value) const;
    bool operator==(const StyleLibrary&) const = default;
};

/// Textures the project makes itself, named "builtin:NAME" as a style's texturePath (library
/// files keep the name; readers resolve it here, so the built-in library needs no image files):
/// "builtin:bone" — cortical bone as a photograph of it shows: ivory with warm mottling, the
/// fine lamellar grain and scattered vascular pores (value noise, deterministic, 256²; made for
/// Trephine, same licence as the code). Throws Error for an unknown name.
std::shared_ptr<const Texture> builtinTexture(const std::string& name);
bool isBuiltinTexture(const std::string& path);

/// A sphere map: N×N premultiplied RGBA, row 0 on top; outside the disc transparent.
struct SphereMap {
    int size = 0;
    std::vector<glm::vec4> rgba;
    glm::vec4 at(int x, int y) const { return rgba[std::size_t(y) * std::size_t(size) + std::size_t(x)]; }
    /// Looks up the map with an eye-space unit normal (the renderers' call).
    glm::vec4 lookup(const glm::vec3& n) const;
};

/// The eye-space normal shown at sphere-map pixel (x, y) (pixel centres), or nullopt outside.
std::optional<glm::vec3> sphereNormal(int x, int y, int size);
/// Renders `style` lit by `light` (eye space, unit, toward the light) into an N×N sphere map.
SphereMap synthesize(const Style& style, const glm::vec3& light, int size);
/// All styles of a library under its shared light.
std::vector<SphereMap> synthesizeAll(const StyleLibrary& lib, int size);

/// A style transfer function tabulated for the renderers: `size` entries evenly over [lo, hi]
/// (the ranges and their ramps), each (style A, style B, weight of B, opacity; −1 = no style,
/// opacity 0). Looked up nearest (style indices do not interpolate), by the CPU and CUDA ray
/// casters and by RigidVolumeMapper's shader alike. Throws Error when the function has no ranges.
struct StyleTable {
    std::vector<glm::vec4> entries;
    float lo = 0.0f, hi = 1.0f;
};
StyleTable tabulate(const StyleLibrary& lib, const StyleTransfer& tf, int size = 1024);

/// JSON (schema "trephine-styles"); textures are referenced by relative path and loaded by the
/// caller (stylefx/io), so the core stays free of image codecs.
std::string toJson(const StyleLibrary& lib);
StyleLibrary fromJson(const std::string& text, const std::string& what);

} // namespace trephine::stylefx
