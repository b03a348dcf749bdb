// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// Text resources (presets, GLSL snippets) embedded at build time from resources/.
#include <optional>
#include <string_view>
#include <vector>

namespace trephine::resources {
/// The resource at `path` relative to resources/ (e.g. "presets/ct_bone.json"), or nullopt.
std::optional<std::string_view> find(std::string_view path);
/// Every embedded resource path.
std::vector<std::string_view> list();
} // namespace trephine::resources
