// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A lock-free triple buffer: one writer thread, one reader thread.
#include <array>
#include <atomic>

namespace trephine::haptics {

/// Single producer, single consumer; the writer never blocks, the reader gets the newest.
template <class T> class TripleBuffer {
  public:
    void write(const T& v) {
        m_slots[std::size_t(m_back)] = v;
        const int prev = m_middle.exchange(m_back | kFresh, std::memory_order_acq_rel);
        m_back = prev & kIndex;
    }
    /// True (and `out` set) when something new was written since the last read.
    bool read(T& out) {
        if (!(m_middle.load(std::memory_order_acquire) & kFresh)) return false;
        const int prev = m_middle.exchange(m_front, std::memory_order_acq_rel);
        m_front = prev & kIndex;
        out = m_slots[std::size_t(m_front)];
        return true;
    }

  private:
    static constexpr int kFresh = 4, kIndex = 3;
    std::array<T, 3> m_slots{};
    std::atomic<int> m_middle{1};
    int m_back = 0, m_front = 2;
};

} // namespace trephine::haptics
