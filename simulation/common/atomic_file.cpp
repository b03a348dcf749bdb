// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/common/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "simulation/common/error.h"

namespace trephine {
namespace fs = std::filesystem;

namespace {
std::atomic<int> g_counter{0};

/// Temporary files of writers that were killed (SIGKILL, power loss) before their rename: the
/// same target's ".tmp-<pid>-<n>-<name>" whose process is gone. Removed before the next write.
void removeStaleTemporaries(const fs::path& dir, const std::string& name) {
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string f = it->path().filename().string();
        if (f.rfind(".tmp-", 0) != 0 || f.size() <= name.size() || f.compare(f.size() - name.size(), name.size(), name) != 0) continue;
        const long pid = std::strtol(f.c_str() + 5, nullptr, 10);
        if (pid <= 0 || pid == long(::getpid())) continue;
        if (::kill(pid_t(pid), 0) != 0 && errno == ESRCH) fs::remove(it->path(), ec);
    }
}
} // namespace

void writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write) {
    const fs::path target(path);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw Error(path + ": cannot write: folder " + dir.string() + " does not exist");
    removeStaleTemporaries(dir, "-" + target.filename().string());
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
        if (!f) throw Error(path + ": cannot open for writing (" + std::strerror(errno) + ")");
        errno = 0;
        const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 &&
                        ::fsync(fileno(f)) == 0;
        const int err = errno;
        const bool closed = std::fclose(f) == 0;
        if (!ok || !closed)
            throw Error(path + ": write failed (" + std::string(err ? std::strerror(err) : "disk full?") +
                        "); the previous file is intact");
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
