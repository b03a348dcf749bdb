// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Estimate before allocating: large buffers (a CT, a mesh's arrays, GPU uploads) are checked
/// against the memory there is, so a volume that does not fit gives a clear Error instead of an
/// abort or the system swapping itself to death.
#include <cstddef>
#include <string>

namespace trephine {

/// Memory the system can give us now (MemAvailable of /proc/meminfo; physical pages otherwise).
std::size_t availableMemoryBytes();
/// A cap below the system's (0: none): what the process may use, counted as the memory
/// available (fuzzing under a 2 GB limit; tests that play a smaller machine).
void setMemoryBudget(std::size_t bytes);
/// Throws Error "<what> needs 1.2 GiB, only 0.8 GiB of memory is available" when `bytes` does
/// not fit the budget or the system's available memory. Cheap below 64 MiB (no system query).
void checkAllocation(std::size_t bytes, const std::string& what);
/// "1.2 GiB", "340 MiB", for messages.
std::string formatBytes(double bytes);

} // namespace trephine
