// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/core/style.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

namespace trephine::stylefx {
namespace {

using json = nlohmann::json;
constexpr const char* kSchema = "trephine-styles";

json vec(const glm::vec3& v) { return json::array({v.x, v.y, v.z}); }
glm::vec3 readVec(const json& j, const std::string& what) {
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        throw Error(what + " must be an array of three numbers");
    return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

json rangesJson(const StyleTransfer& t) {
    json a = json::array();
    for (const StyleRange& r : t.ranges)
        a.push_back(json{{"style", r.style}, {"lo", r.lo}, {"hi", r.hi}, {"opacity", r.opacity}, {"ramp", r.ramp}});
    return a;
}

StyleTransfer readRanges(const json& j, const std::string& what) {
    StyleTransfer t;
    if (j.is_null()) return t;
    if (!j.is_array()) throw Error(what + " must be an array of ranges");
    for (const json& r : j) {
        StyleRange s;
        s.style = r.at("style").get<std::string>();
        s.lo = r.at("lo").get<float>();
        s.hi = r.at("hi").get<float>();
        s.opacity = r.value("opacity", 1.0f);
        s.ramp = r.value("ramp", 0.0f);
        t.ranges.push_back(s);
    }
    return t;
}

void validateTransfer(const StyleLibrary& lib, const StyleTransfer& t, const std::string& what) {
    for (std::size_t i = 0; i < t.ranges.size(); ++i) {
        const StyleRange& r = t.ranges[i];
        const std::string at = what + " range " + std::to_string(i + 1) + " ('" + r.style + "')";
        if (!(r.lo < r.hi)) throw Error(at + " is reversed or empty (lo " + std::to_string(r.lo) + " ≥ hi " + std::to_string(r.hi) + ")");
        if (lib.indexOf(r.style) < 0) throw Error(at + " names a style the library does not have");
        if (!(r.opacity >= 0.0f && r.opacity <= 1.0f)) throw Error(at + ": opacity must be within [0, 1]");
        if (!(r.ramp >= 0.0f)) throw Error(at + ": ramp must not be negative");
        if (i > 0 && r.lo < t.ranges[i - 1].hi)
            throw Error(at + " overlaps the previous range (it starts at " + std::to_string(r.lo) + ", before " +
                        std::to_string(t.ranges[i - 1].hi) + "); ranges must ascend without overlap");
    }
}

} // namespace

glm::vec3 Texture::sample(float s, float t) const {
    if (width <= 0 || height <= 0) return glm::vec3(0.0f);
    const float x = std::clamp(s, 0.0f, 1.0f) * float(width - 1), y = std::clamp(t, 0.0f, 1.0f) * float(height - 1);
    const int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
    const float fx = x - float(x0), fy = y - float(y0);
    auto at = [&](int i, int j) { return rgb[std::size_t(j) * std::size_t(width) + std::size_t(i)]; };
    return glm::mix(glm::mix(at(x0, y0), at(x1, y0), fx), glm::mix(at(x0, y1), at(x1, y1), fx), fy);
}

int StyleLibrary::indexOf(const std::string& name) const {
    for (std::size_t i = 0; i < styles.size(); ++i)
        if (styles[i].name == name) return int(i);
    return -1;
}

void StyleLibrary::validate(const std::string& what) const {
    std::set<std::string> names;
    for (const Style& s : styles) {
        if (s.name.empty()) throw Error(what + ": a style has no name");
        if (!names.insert(s.name).second) throw Error(what + ": two styles are named '" + s.name + "'");
        for (float v : {s.ambient, s.diffuse, s.specular})
            if (!(v >= 0.0f && v <= 4.0f)) throw Error(what + ": style '" + s.name + "': light coefficients must be within [0, 4]");
        if (!(s.shininess >= 1.0f && s.shininess <= 1000.0f))
            throw Error(what + ": style '" + s.name + "': shininess must be within [1, 1000]");
        if (!(s.contour.width >= 0.0f && s.contour.width <= 1.0f))
            throw Error(what + ": style '" + s.name + "': contour width must be within [0, 1]");
        if (!(s.central.amount >= 0.0f && s.central.amount <= 1.0f && s.central.softness >= 0.0f && s.central.softness <= 1.0f))
            throw Error(what + ": style '" + s.name + "': central transparency amount and softness must be within [0, 1]");
    }
    if (!(glm::length(light) > 0.0f)) throw Error(what + ": the light direction is zero");
    validateTransfer(*this, ct, what + ": CT transfer function");
    validateTransfer(*this, mri, what + ": MRI transfer function");
}

StyleBlend StyleLibrary::blend(const StyleTransfer& tf, float v) const {
    StyleBlend b;
    float wBest = 0.0f, wSecond = 0.0f;
    float opacity = 0.0f, total = 0.0f;
    for (const StyleRange& r : tf.ranges) {
        float w = 0.0f;
        if (v >= r.lo && v <= r.hi) w = 1.0f;
        else if (r.ramp > 0.0f && v < r.lo && v > r.lo - r.ramp) w = 1.0f - (r.lo - v) / r.ramp;
        else if (r.ramp > 0.0f && v > r.hi && v < r.hi + r.ramp) w = 1.0f - (v - r.hi) / r.ramp;
        if (w <= 0.0f) continue;
        const int idx = indexOf(r.style);
        opacity += w * r.opacity;
        total += w;
        if (w > wBest) {
            b.styleB = b.styleA;
            wSecond = wBest;
            b.styleA = idx;
            wBest = w;
        } else if (w > wSecond) {
            b.styleB = idx;
            wSecond = w;
        }
    }
    if (b.styleA < 0) return b;
    b.weightB = b.styleB >= 0 ? wSecond / (wBest + wSecond) : 0.0f;
    // Inside a range the opacity is the range's; in a ramp towards nothing it fades.
    b.opacity = std::min(1.0f, total > 1.0f ? opacity / total : opacity);
    return b;
}

StyleTable tabulate(const StyleLibrary& lib, const StyleTransfer& tf, int size) {
    if (tf.ranges.empty()) throw Error("styles: the style transfer function has no ranges");
    if (size < 2 || size > 65536) throw Error("styles: table size " + std::to_string(size) + " is out of range (2..65536)");
    StyleTable t;
    t.lo = 3e38f;
    t.hi = -3e38f;
    for (const StyleRange& r : tf.ranges) {
        t.lo = std::min(t.lo, r.lo - r.ramp);
        t.hi = std::max(t.hi, r.hi + r.ramp);
    }
    if (!(t.hi > t.lo)) t.hi = t.lo + 1.0f;
    t.entries.resize(std::size_t(size));
    for (int i = 0; i < size; ++i) {
        const float v = t.lo + (t.hi - t.lo) * float(i) / float(size - 1);
        const StyleBlend b = lib.blend(tf, v);
        t.entries[std::size_t(i)] = glm::vec4(float(b.styleA), float(b.styleB), b.weightB, b.styleA >= 0 ? b.opacity : 0.0f);
    }
    return t;
}

std::optional<glm::vec3> sphereNormal(int x, int y, int size) {
    const float u = (2.0f * float(x) + 1.0f) / float(size) - 1.0f, v = 1.0f - (2.0f * float(y) + 1.0f) / float(size);
    const float r2 = u * u + v * v;
    if (r2 > 1.0f) return std::nullopt;
    return glm::vec3(u, v, std::sqrt(std::max(0.0f, 1.0f - r2)));
}

namespace {

// Lattice value noise in [0, 1] from an integer hash, smoothly interpolated (period `period`).
float hashUnit(int x, int y, unsigned seed) {
    unsigned h = unsigned(x) * 374761393u + unsigned(y) * 668265263u + seed * 2246822519u;
    h = (h ^ (h >> 13)) * 1274126177u;
    h ^= h >> 16;
    return float(h & 0xffffffu) / 16777215.0f;
}

float valueNoise(float x, float y, int period, unsigned seed) {
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    const float fx = x - float(x0), fy = y - float(y0);
    const float sx = fx * fx * (3.0f - 2.0f * fx), sy = fy * fy * (3.0f - 2.0f * fy);
    auto at = [&](int i, int j) { return hashUnit(((i % period) + period) % period, ((j % period) + period) % period, seed); };
    return glm::mix(glm::mix(at(x0, y0), at(x0 + 1, y0), sx), glm::mix(at(x0, y0 + 1), at(x0 + 1, y0 + 1), sx), sy);
}

std::shared_ptr<const Texture> makeBoneTexture() {
    constexpr int N = 256;
    auto t = std::make_shared<Texture>();
    t->width = t->height = N;
    t->rgb.resize(std::size_t(N) * N);
    const glm::vec3 ivory(0.91f, 0.86f, 0.74f), warm(0.80f, 0.70f, 0.52f), pore(0.42f, 0.33f, 0.24f);
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            const float u = float(x), v = float(y);
            // Mottling: four octaves of value noise.
            float m = 0.0f, amp = 0.5f;
            for (int o = 0; o < 4; ++o) {
                const int cells = 4 << o;
                m += amp * valueNoise(u * float(cells) / N, v * float(cells) / N, cells, 11u + unsigned(o));
                amp *= 0.5f;
            }
            // Lamellar grain: fine streaks along one direction, wavy.
            const float grain = 0.5f + 0.5f * std::sin(0.55f * (u + 9.0f * valueNoise(u / 32.0f, v / 32.0f, 8, 97u)) + 0.08f * v);
            glm::vec3 c = glm::mix(ivory, warm, glm::smoothstep(0.35f, 0.85f, m));
            c *= 0.94f + 0.06f * grain;
            // Vascular pores: one candidate per 12-pixel cell, a dark dot of 1–2 px.
            const int cx = x / 12, cy = y / 12;
            for (int j = -1; j <= 1; ++j)
                for (int i = -1; i <= 1; ++i) {
                    const int gx = cx + i, gy = cy + j;
                    if (hashUnit(gx, gy, 5u) > 0.45f) continue;
                    const float px = (float(gx) + hashUnit(gx, gy, 6u)) * 12.0f, py = (float(gy) + hashUnit(gx, gy, 7u)) * 12.0f;
                    const float r = 0.8f + 1.2f * hashUnit(gx, gy, 8u);
                    const float d = std::hypot(u - px, v - py);
                    c = glm::mix(c, pore, 0.8f * (1.0f - glm::smoothstep(r - 0.6f, r + 0.6f, d)));
                }
            t->rgb[std::size_t(y) * N + std::size_t(x)] = glm::clamp(c, 0.0f, 1.0f);
        }
    return t;
}

} // namespace

bool isBuiltinTexture(const std::string& path) { return path.rfind("builtin:", 0) == 0; }

std::shared_ptr<const Texture> builtinTexture(const std::string& name) {
    if (name == "builtin:bone") {
        static const std::shared_ptr<const Texture> bone = makeBoneTexture();
        return bone;
    }
    throw Error("unknown built-in texture '" + name + "' (known: builtin:bone)");
}

SphereMap synthesize(const Style& s, const glm::vec3& lightIn, int size) {
    if (size < 2 || size > 4096) throw Error("sphere map size " + std::to_string(size) + " is out of range (2..4096)");
    SphereMap m;
    m.size = size;
    m.rgba.assign(std::size_t(size) * std::size_t(size), glm::vec4(0.0f));
    const glm::vec3 L = glm::normalize(lightIn), V(0.0f, 0.0f, 1.0f), H = glm::normalize(L + V);
    const float aa = 1.5f / float(size); // antialiasing band of the rim, in radius units
    const float exponent = 0.5f + 8.0f * (1.0f - s.central.softness);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const auto n = sphereNormal(x, y, size);
            if (!n) continue;
            glm::vec3 base = s.colour;
            if (s.texture) base = s.texture->sample(0.5f * (n->x + 1.0f), 0.5f * (1.0f - n->y));
            glm::vec3 c = base;
            if (s.shaded) {
                const float nl = std::max(glm::dot(*n, L), 0.0f), nh = std::max(glm::dot(*n, H), 0.0f);
                c = base * (s.ambient + s.diffuse * nl) + glm::vec3(s.specular * std::pow(nh, s.shininess));
            }
            const float r = std::sqrt(n->x * n->x + n->y * n->y);
            float alpha = 1.0f;
            if (s.central.on) alpha = 1.0f - s.central.amount * std::pow(n->z, exponent);
            if (s.contour.on && s.contour.width > 0.0f) {
                // Independent of the light: the rim is the contour colour, fully opaque.
                const float edge = glm::smoothstep(1.0f - s.contour.width - aa, 1.0f - s.contour.width + aa, r);
                c = glm::mix(c, s.contour.colour, edge);
                alpha = glm::mix(alpha, 1.0f, edge);
            }
            // The disc's own rim, antialiased.
            alpha *= 1.0f - glm::smoothstep(1.0f - aa, 1.0f, r);
            c = glm::clamp(c, 0.0f, 1.0f);
            m.rgba[std::size_t(y) * std::size_t(size) + std::size_t(x)] = glm::vec4(c * alpha, alpha);
        }
    return m;
}

glm::vec4 SphereMap::lookup(const glm::vec3& nIn) const {
    glm::vec3 n = glm::normalize(nIn);
    if (n.z < 0.0f) n = -n; // the side facing the viewer
    // Keep inside the disc (pixel centres within radius 1 − half a pixel).
    const float r = std::sqrt(n.x * n.x + n.y * n.y), lim = 1.0f - 1.0f / float(size);
    const float k = r > lim ? lim / r : 1.0f;
    const float fx = (0.5f * (n.x * k + 1.0f)) * float(size) - 0.5f, fy = (0.5f * (1.0f - n.y * k)) * float(size) - 0.5f;
    const int x0 = std::clamp(int(std::floor(fx)), 0, size - 1), y0 = std::clamp(int(std::floor(fy)), 0, size - 1);
    const int x1 = std::min(x0 + 1, size - 1), y1 = std::min(y0 + 1, size - 1);
    const float ax = std::clamp(fx - float(x0), 0.0f, 1.0f), ay = std::clamp(fy - float(y0), 0.0f, 1.0f);
    return glm::mix(glm::mix(at(x0, y0), at(x1, y0), ax), glm::mix(at(x0, y1), at(x1, y1), ax), ay);
}

std::vector<SphereMap> synthesizeAll(const StyleLibrary& lib, int size) {
    std::vector<SphereMap> out;
    out.reserve(lib.styles.size());
    for (const Style& s : lib.styles) out.push_back(synthesize(s, lib.light, size));
    return out;
}

std::string toJson(const StyleLibrary& lib) {
    json j;
    j["schema"] = kSchema;
    j["version"] = lib.version;
    j["light"] = vec(lib.light);
    j["styles"] = json::array();
    for (const Style& s : lib.styles) {
        json js{{"name", s.name},       {"colour", vec(s.colour)},   {"texture", s.texturePath}, {"ambient", s.ambient},
                {"diffuse", s.diffuse}, {"specular", s.specular},    {"shininess", s.shininess}, {"shaded", s.shaded}};
        js["contour"] = json{{"on", s.contour.on}, {"colour", vec(s.contour.colour)}, {"width", s.contour.width}};
        js["centralTransparency"] = json{{"on", s.central.on}, {"amount", s.central.amount}, {"softness", s.central.softness}};
        j["styles"].push_back(js);
    }
    j["transfer"] = json{{"ct", rangesJson(lib.ct)}, {"mri", rangesJson(lib.mri)}};
    return j.dump(2) + "\n";
}

StyleLibrary fromJson(const std::string& text, const std::string& what) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(what + ": not valid JSON (" + std::string(e.what()) + ")");
    }
    StyleLibrary lib;
    try { // every field read below may meet the wrong JSON type (found by fuzz_style_json)
        if (!j.is_object() || j.value("schema", "") != kSchema)
            throw Error(what + ": not a Trephine style library (schema is not 'trephine-styles')");
        if (!j.contains("version") || !j["version"].is_number_integer()) throw Error(what + ": the style library has no version");
        if (j["version"].get<int>() != kLibraryVersion)
            throw Error(what + ": style library version " + std::to_string(j["version"].get<int>()) +
                        " is not supported (this Trephine reads version " + std::to_string(kLibraryVersion) + ")");
        lib.light = readVec(j.at("light"), what + ": 'light'");
        const float len = glm::length(lib.light);
        if (!(len > 0.0f)) throw Error(what + ": the light direction is zero");
        if (std::abs(len - 1.0f) > 1e-5f) lib.light /= len; // a unit light round-trips bit for bit
        for (const json& js : j.at("styles")) {
            Style s;
            s.name = js.at("name").get<std::string>();
            s.colour = readVec(js.at("colour"), what + ": style '" + s.name + "' colour");
            s.texturePath = js.value("texture", "");
            if (isBuiltinTexture(s.texturePath)) s.texture = builtinTexture(s.texturePath);
            s.ambient = js.value("ambient", s.ambient);
            s.diffuse = js.value("diffuse", s.diffuse);
            s.specular = js.value("specular", s.specular);
            s.shininess = js.value("shininess", s.shininess);
            s.shaded = js.value("shaded", true);
            if (js.contains("contour")) {
                s.contour.on = js["contour"].value("on", false);
                if (js["contour"].contains("colour")) s.contour.colour = readVec(js["contour"]["colour"], what + ": contour colour");
                s.contour.width = js["contour"].value("width", s.contour.width);
            }
            if (js.contains("centralTransparency")) {
                s.central.on = js["centralTransparency"].value("on", false);
                s.central.amount = js["centralTransparency"].value("amount", s.central.amount);
                s.central.softness = js["centralTransparency"].value("softness", s.central.softness);
            }
            lib.styles.push_back(s);
        }
        if (j.contains("transfer")) {
            lib.ct = readRanges(j["transfer"].value("ct", json()), what + ": CT transfer function");
            lib.mri = readRanges(j["transfer"].value("mri", json()), what + ": MRI transfer function");
        }
    } catch (const json::exception& e) {
        throw Error(what + ": malformed style library (" + std::string(e.what()) + ")");
    }
    lib.validate(what);
    return lib;
}

} // namespace trephine::stylefx
