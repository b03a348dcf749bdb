// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Style library files: the JSON library with its textures (paths relative to the library file,
/// read as PNG), atomic saves, the built-in default library, and sphere maps exported as PNG in
/// the MatCap convention (opens in Blender's MatCap shading).
#include <string>

#include "stylefx/core/style.h"

namespace trephine::stylefx {

/// Reads a library and its textures. Throws Error naming the file (and the style) for bad JSON,
/// an unknown version, bad ranges, a missing or unreadable texture, or a texture that is not an
/// image. Nothing is returned on error, so a library already open stays as it was.
StyleLibrary loadLibrary(const std::string& path);
/// The default library shipped in resources/styles/default.json (skin, bone, brain, vessel,
/// tumour, metal tool).
StyleLibrary defaultLibrary();
/// Writes the library JSON atomically (textures stay where their paths point).
void saveLibrary(const StyleLibrary& lib, const std::string& path);
/// Reads a PNG as a style texture; throws Error naming the file when missing or not an image.
std::shared_ptr<const Texture> loadTexture(const std::string& path);
/// Writes one style's sphere map as a PNG (composited over black, as MatCaps are).
void writeSphereMapPng(const SphereMap& map, const std::string& path);

} // namespace trephine::stylefx
