// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/common/atomic_file.h"

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "simulation/common/error.h"

namespace trephine {
namespace fs = std::filesystem;

namespace {
std::atomic<int> g_counter{0};
}

void writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write) {
    const fs::path target(path);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw Error(path + ": cannot write: folder " + dir.string() + " does not exist");
    const fs::path tmp =
        dir / (".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_counter++) + "-" + target.filename().string());
    try {
        write(tmp.string());
    } catch (...) {
        fs::remove(tmp, ec);
        throw;
    }
    if (!fs::exists(tmp, ec)) throw Error(path + ": cannot write: the writer produced no file");
    fs::rename(tmp, target, ec);
    if (ec) {
        fs::remove(tmp, ec);
        throw Error(path + ": cannot move the written file into place: " + ec.message());
    }
}

void writeTextAtomically(const std::string& path, const std::string& text) {
    writeAtomically(path, [&](const std::string& tmp) {
        std::FILE* f = std::fopen(tmp.c_str(), "wb");
        if (!f) throw Error(path + ": cannot open for writing");
        const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 &&
                        ::fsync(fileno(f)) == 0;
        const bool closed = std::fclose(f) == 0;
        if (!ok || !closed) throw Error(path + ": write failed (disk full?); the previous file is intact");
    });
}

std::string readTextFile(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(path + ": cannot open (not found or not readable)");
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

} // namespace trephine
