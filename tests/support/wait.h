// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Waiting for another thread in a test: on a condition, with a generous bound (a loaded
/// machine may give the threads a fraction of a core); a pass returns as soon as it holds.
#include <chrono>
#include <functional>
#include <thread>

namespace trephine::test {

inline bool waitFor(const std::function<bool()>& f, double seconds = 30.0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
        if (f()) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return f();
}

} // namespace trephine::test
