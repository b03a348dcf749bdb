// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Crash-safe file writing: write a temporary name in the target's folder, then rename over the
/// target, so a crash or a failed write never leaves half a file where a good one was.
#include <functional>
#include <string>

namespace trephine {

/// Calls `write(tmpPath)` (tmpPath keeps the target's file name as suffix, so extension-driven
/// writers still work), then renames tmpPath over `path`. If `write` throws, the temporary file
/// is removed and the exception propagates; the old `path` is untouched. Throws Error naming
/// `path` when the folder is missing or the rename fails.
void writeAtomically(const std::string& path, const std::function<void(const std::string& tmpPath)>& write);

/// Writes `text` to `path` atomically (flushes and checks the stream; a full disk is an Error).
void writeTextAtomically(const std::string& path, const std::string& text);
/// The whole file as text; throws Error naming the path when it cannot be opened.
std::string readTextFile(const std::string& path);

} // namespace trephine
