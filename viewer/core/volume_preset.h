// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Transfer-function presets (resources/presets/*.json): scalar opacity, colour and gradient
/// opacity as piecewise-linear points over the data value (HU for CT), plus shading.
#include <array>
#include <string>
#include <vector>

class vtkVolumeProperty;

namespace trephine::viewer {

struct VolumePreset {
    std::string name, modality, description;
    std::vector<std::array<double, 2>> scalarOpacity; ///< (value, opacity)
    std::vector<std::array<double, 4>> color;         ///< (value, r, g, b)
    std::vector<std::array<double, 2>> gradientOpacity;
    double ambient = 0.2, diffuse = 0.8, specular = 0.2, specularPower = 10.0;
    double windowLevel = 40, windowWidth = 400;
    /// The preset's surfaces for the isosurface mode (increasing values), e.g. skin and bone.
    struct Isosurface {
        double value = 0;
        std::array<double, 3> color{1, 1, 1};
        double opacity = 1.0;
    };
    std::vector<Isosurface> isosurfaces;
};

/// Parses a preset JSON document; throws Error naming `what` on any problem.
VolumePreset parseVolumePreset(const std::string& json, const std::string& what);
/// The embedded preset of that name ("CT-Bone", "CT-Skin"); throws Error listing the known ones.
VolumePreset builtinPreset(const std::string& name);
std::vector<std::string> builtinPresetNames();
/// Fills a VTK volume property (linear interpolation, shading on).
void applyPreset(const VolumePreset& p, vtkVolumeProperty* prop);
/// Fills a VTK volume property for the isosurface blend mode: the preset's isovalues, each with
/// its colour and opacity (the transfer functions are evaluated only there). Throws Error when
/// the preset has no isosurfaces.
void applyIsosurfacePreset(const VolumePreset& p, vtkVolumeProperty* prop);

/// Window/level presets for CT slices, in HU (as the planning UI offers them).
struct WindowPreset {
    const char* name;
    double level, width;
};
inline constexpr std::array<WindowPreset, 4> kCtWindowPresets{{
    {"bone", 400, 1800}, {"brain", 40, 80}, {"soft tissue", 40, 400}, {"subdural", 75, 215}}};

} // namespace trephine::viewer
