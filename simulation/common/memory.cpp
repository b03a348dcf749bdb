// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/common/memory.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "simulation/common/error.h"

namespace trephine {

namespace {
std::atomic<std::size_t> g_budget{0};
constexpr std::size_t kQuiet = std::size_t(64) << 20;
} // namespace

std::size_t availableMemoryBytes() {
    std::ifstream f("/proc/meminfo");
    std::string key;
    std::size_t kb = 0;
    std::string unit;
    while (f >> key >> kb >> unit)
        if (key == "MemAvailable:") return kb * 1024;
    const long pages = sysconf(_SC_AVPHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    return pages > 0 && page > 0 ? std::size_t(pages) * std::size_t(page) : std::size_t(-1);
}

void setMemoryBudget(std::size_t bytes) { g_budget.store(bytes); }

std::string formatBytes(double b) {
    char buf[32];
    if (b >= double(1ull << 30)) std::snprintf(buf, sizeof buf, "%.1f GiB", b / double(1ull << 30));
    else if (b >= double(1ull << 20)) std::snprintf(buf, sizeof buf, "%.0f MiB", b / double(1ull << 20));
    else std::snprintf(buf, sizeof buf, "%.0f KiB", b / 1024.0);
    return buf;
}

void checkAllocation(std::size_t bytes, const std::string& what) {
    const std::size_t budget = g_budget.load();
    if (!budget && bytes < kQuiet) return;
    std::size_t avail = bytes < kQuiet ? std::size_t(-1) : availableMemoryBytes();
    if (budget) avail = std::min(avail, budget);
    if (bytes > avail)
        throw Error(what + " needs " + formatBytes(double(bytes)) + ", but only " + formatBytes(double(avail)) +
                    " of memory is available (close other programs, or crop or downsample the volume)");
}

} // namespace trephine
