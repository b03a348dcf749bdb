// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/volume_preset.h"

#include <nlohmann/json.hpp>
#include <vtkColorTransferFunction.h>
#include <vtkContourValues.h>
#include <vtkPiecewiseFunction.h>
#include <vtkVolumeProperty.h>

#include "resources/resources.h"
#include "simulation/common/error.h"

namespace trephine::viewer {
using nlohmann::json;

namespace {
template <std::size_t N>
std::vector<std::array<double, N>> points(const json& j, const char* key, const std::string& what, bool required) {
    std::vector<std::array<double, N>> out;
    if (!j.contains(key)) {
        if (required) throw Error(what + ": preset lacks '" + key + "'");
        return out;
    }
    if (!j[key].is_array() || j[key].empty()) throw Error(what + ": '" + key + "' must be a non-empty array");
    double last = -1e300;
    for (const json& p : j[key]) {
        if (!p.is_array() || p.size() != N) throw Error(what + ": every '" + key + "' point needs " + std::to_string(N) + " numbers");
        std::array<double, N> a{};
        for (std::size_t i = 0; i < N; ++i) {
            if (!p[i].is_number()) throw Error(what + ": '" + key + "' holds a non-number");
            a[i] = p[i].get<double>();
        }
        if (a[0] < last) throw Error(what + ": '" + key + "' values must be increasing");
        last = a[0];
        for (std::size_t i = 1; i < N; ++i)
            if (a[i] < 0.0 || a[i] > 1.0) throw Error(what + ": '" + key + "' opacity/colour outside [0, 1]");
        out.push_back(a);
    }
    return out;
}
} // namespace

VolumePreset parseVolumePreset(const std::string& text, const std::string& what) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(what + ": not valid JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw Error(what + ": a preset must be a JSON object");
    VolumePreset p;
    p.name = j.value("name", what);
    p.modality = j.value("modality", "");
    p.description = j.value("description", "");
    p.scalarOpacity = points<2>(j, "scalar_opacity", what, true);
    p.color = points<4>(j, "color", what, true);
    p.gradientOpacity = points<2>(j, "gradient_opacity", what, false);
    if (j.contains("shading")) {
        const json& s = j["shading"];
        p.ambient = s.value("ambient", p.ambient);
        p.diffuse = s.value("diffuse", p.diffuse);
        p.specular = s.value("specular", p.specular);
        p.specularPower = s.value("specular_power", p.specularPower);
    }
    if (j.contains("isosurfaces")) {
        const json& arr = j["isosurfaces"];
        if (!arr.is_array()) throw Error(what + ": 'isosurfaces' must be an array");
        for (const json& e : arr) {
            if (!e.is_object() || !e.contains("value") || !e["value"].is_number())
                throw Error(what + ": every isosurface needs a numeric 'value'");
            VolumePreset::Isosurface iso;
            iso.value = e["value"].get<double>();
            iso.opacity = e.value("opacity", 1.0);
            if (!(iso.opacity >= 0.0 && iso.opacity <= 1.0)) throw Error(what + ": isosurface opacity outside [0, 1]");
            if (e.contains("color")) {
                const json& c = e["color"];
                if (!c.is_array() || c.size() != 3) throw Error(what + ": isosurface 'color' needs 3 numbers");
                for (std::size_t k = 0; k < 3; ++k) {
                    if (!c[k].is_number() || c[k].get<double>() < 0.0 || c[k].get<double>() > 1.0)
                        throw Error(what + ": isosurface 'color' outside [0, 1]");
                    iso.color[k] = c[k].get<double>();
                }
            }
            if (!p.isosurfaces.empty() && iso.value <= p.isosurfaces.back().value)
                throw Error(what + ": isosurface values must be increasing");
            p.isosurfaces.push_back(iso);
        }
    }
    if (j.contains("window")) {
        p.windowLevel = j["window"].value("level", p.windowLevel);
        p.windowWidth = j["window"].value("width", p.windowWidth);
    }
    return p;
}

std::vector<std::string> builtinPresetNames() {
    std::vector<std::string> names;
    for (std::string_view path : resources::list())
        if (path.starts_with("presets/"))
            names.push_back(parseVolumePreset(std::string(*resources::find(path)), std::string(path)).name);
    return names;
}

VolumePreset builtinPreset(const std::string& name) {
    std::string known;
    for (std::string_view path : resources::list()) {
        if (!path.starts_with("presets/")) continue;
        VolumePreset p = parseVolumePreset(std::string(*resources::find(path)), std::string(path));
        if (p.name == name) return p;
        known += (known.empty() ? "" : ", ") + p.name;
    }
    throw Error("unknown volume preset '" + name + "' (known: " + known + ")");
}

namespace {
void applyShading(const VolumePreset& p, vtkVolumeProperty* prop) {
    prop->SetInterpolationTypeToLinear();
    prop->ShadeOn();
    prop->SetAmbient(p.ambient);
    prop->SetDiffuse(p.diffuse);
    prop->SetSpecular(p.specular);
    prop->SetSpecularPower(p.specularPower);
}
} // namespace

void applyPreset(const VolumePreset& p, vtkVolumeProperty* prop) {
    auto opacity = vtkSmartPointer<vtkPiecewiseFunction>::New();
    for (const auto& a : p.scalarOpacity) opacity->AddPoint(a[0], a[1]);
    auto color = vtkSmartPointer<vtkColorTransferFunction>::New();
    for (const auto& a : p.color) color->AddRGBPoint(a[0], a[1], a[2], a[3]);
    prop->SetScalarOpacity(opacity);
    prop->SetColor(color);
    if (!p.gradientOpacity.empty()) {
        auto g = vtkSmartPointer<vtkPiecewiseFunction>::New();
        for (const auto& a : p.gradientOpacity) g->AddPoint(a[0], a[1]);
        prop->SetGradientOpacity(g);
    }
    applyShading(p, prop);
}

void applyIsosurfacePreset(const VolumePreset& p, vtkVolumeProperty* prop) {
    if (p.isosurfaces.empty()) throw Error("volume preset '" + p.name + "' has no isosurfaces");
    auto opacity = vtkSmartPointer<vtkPiecewiseFunction>::New();
    auto color = vtkSmartPointer<vtkColorTransferFunction>::New();
    prop->GetIsoSurfaceValues()->SetNumberOfContours(int(p.isosurfaces.size()));
    for (std::size_t i = 0; i < p.isosurfaces.size(); ++i) {
        const auto& s = p.isosurfaces[i];
        prop->GetIsoSurfaceValues()->SetValue(int(i), s.value);
        opacity->AddPoint(s.value, s.opacity);
        color->AddRGBPoint(s.value, s.color[0], s.color[1], s.color[2]);
    }
    prop->SetScalarOpacity(opacity);
    prop->SetColor(color);
    applyShading(p, prop);
}

} // namespace trephine::viewer
