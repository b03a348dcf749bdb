// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/io/library_io.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "resources/resources.h"
#include "simulation/common/atomic_file.h"
#include "viewer/core/offscreen.h"

namespace trephine::stylefx {
namespace {

void loadTextures(StyleLibrary& lib, const std::filesystem::path& base, const std::string& what) {
    for (Style& s : lib.styles) {
        if (s.texturePath.empty() || isBuiltinTexture(s.texturePath)) continue; // resolved by the reader
        const std::filesystem::path p = std::filesystem::path(s.texturePath).is_absolute() ? std::filesystem::path(s.texturePath)
                                                                                            : base / s.texturePath;
        try {
            s.texture = loadTexture(p.string());
        } catch (const std::exception& e) {
            throw Error(what + ": style '" + s.name + "': " + e.what());
        }
    }
}

} // namespace

std::shared_ptr<const Texture> loadTexture(const std::string& path) {
    if (!std::filesystem::exists(path)) throw Error("texture " + path + " not found");
    viewer::RgbImage img;
    try {
        img = viewer::readPng(path);
    } catch (const std::exception& e) {
        throw Error("texture " + path + " is not a readable PNG image (" + e.what() + ")");
    }
    auto t = std::make_shared<Texture>();
    t->width = img.width;
    t->height = img.height;
    t->rgb.resize(std::size_t(img.width) * std::size_t(img.height));
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const std::uint8_t* q = img.px(x, y);
            t->rgb[std::size_t(y) * std::size_t(img.width) + std::size_t(x)] = glm::vec3(q[0], q[1], q[2]) / 255.0f;
        }
    return t;
}

StyleLibrary loadLibrary(const std::string& path) {
    StyleLibrary lib = fromJson(readTextFile(path), path);
    loadTextures(lib, std::filesystem::path(path).parent_path(), path);
    return lib;
}

StyleLibrary defaultLibrary() {
    const auto text = resources::find("styles/default.json");
    if (!text) throw Error("the built-in style library (resources/styles/default.json) is missing from this build");
    return fromJson(std::string(*text), "built-in styles/default.json");
}

void saveLibrary(const StyleLibrary& lib, const std::string& path) {
    lib.validate(path);
    writeTextAtomically(path, toJson(lib));
}

void writeSphereMapPng(const SphereMap& map, const std::string& path) {
    viewer::RgbImage img;
    img.width = img.height = map.size;
    img.rgb.resize(std::size_t(map.size) * std::size_t(map.size) * 3);
    for (int y = 0; y < map.size; ++y)
        for (int x = 0; x < map.size; ++x) {
            const glm::vec4 c = map.at(x, y); // premultiplied: over black is the colour itself
            for (int k = 0; k < 3; ++k)
                img.rgb[(std::size_t(y) * std::size_t(map.size) + std::size_t(x)) * 3 + std::size_t(k)] =
                    std::uint8_t(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
        }
    viewer::writePng(img, path);
}

} // namespace trephine::stylefx
