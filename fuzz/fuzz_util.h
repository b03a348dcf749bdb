// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
// Shared by the fuzz targets: a per-process scratch file for parsers that take paths, and the
// rule every target follows — a parser may reject input only with trephine::Error (a clear
// message); any other exception, a crash, a leak or a sanitizer report is a bug.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include <unistd.h>

#include "simulation/common/error.h"
#include "simulation/common/memory.h"

namespace trephine::fuzz {

/// A scratch folder of this process (removed at exit by the OS's tmp cleanup; reused per input).
inline const std::filesystem::path& scratch() {
    static const std::filesystem::path p = [] {
        const std::filesystem::path d = std::filesystem::temp_directory_path() / ("trephine-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    return p;
}

inline std::string writeScratch(const std::string& name, const std::uint8_t* data, std::size_t size) {
    const std::string path = (scratch() / name).string();
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return path;
}

/// Under libFuzzer's default 2 GB limit, volumes the input claims may not all be allocated:
/// the same memory check users get, with a smaller budget.
inline void limitMemory() {
    static const bool once = [] {
        setMemoryBudget(std::size_t(256) << 20);
        return true;
    }();
    (void)once;
}

template <class F> void expectOnlyErrors(F&& f) {
    try {
        f();
    } catch (const trephine::Error&) {
        // a clear rejection: fine
    }
}

} // namespace trephine::fuzz
