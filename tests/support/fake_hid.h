// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
// A scripted HID bus for device tests: devices come and go, opening can be denied, reports are
// queued and read by the device's reader thread.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "simulation/devices/hid_device.h"

namespace trephine::testing_support {

struct FakeBus {
    std::mutex m;
    std::vector<devices::HidDeviceInfo> devices;
    std::string openError;
    bool unplugged = false;
    std::deque<std::vector<std::uint8_t>> reports;
    void push(std::vector<std::uint8_t> r) {
        std::lock_guard<std::mutex> l(m);
        reports.push_back(std::move(r));
    }
};
class FakeHandle : public devices::HidHandle {
  public:
    explicit FakeHandle(std::shared_ptr<FakeBus> b) : m_b(std::move(b)) {}
    int read(std::uint8_t* buf, std::size_t size, int timeoutMs) override {
        {
            std::lock_guard<std::mutex> l(m_b->m);
            if (m_b->unplugged) return -1;
            if (!m_b->reports.empty()) {
                const std::vector<std::uint8_t> r = m_b->reports.front();
                m_b->reports.pop_front();
                std::copy(r.begin(), r.begin() + std::ptrdiff_t(std::min(size, r.size())), buf);
                return int(r.size());
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeoutMs, 2)));
        return 0;
    }

  private:
    std::shared_ptr<FakeBus> m_b;
};
class FakeBackend : public devices::HidBackend {
  public:
    explicit FakeBackend(std::shared_ptr<FakeBus> b) : m_b(std::move(b)) {}
    std::vector<devices::HidDeviceInfo> enumerate() override {
        std::lock_guard<std::mutex> l(m_b->m);
        return m_b->unplugged ? std::vector<devices::HidDeviceInfo>{} : m_b->devices;
    }
    std::unique_ptr<devices::HidHandle> open(const devices::HidDeviceInfo&, std::string& error) override {
        std::lock_guard<std::mutex> l(m_b->m);
        if (!m_b->openError.empty()) {
            error = m_b->openError;
            return nullptr;
        }
        return std::make_unique<FakeHandle>(m_b);
    }

  private:
    std::shared_ptr<FakeBus> m_b;
};
inline std::vector<std::uint8_t> sixAxis(int tx, int ty, int tz, int rx, int ry, int rz) {
    std::vector<std::uint8_t> r{1};
    for (int v : {tx, ty, tz, rx, ry, rz}) {
        r.push_back(std::uint8_t(std::uint16_t(std::int16_t(v)) & 0xff));
        r.push_back(std::uint8_t(std::uint16_t(std::int16_t(v)) >> 8));
    }
    return r;
}

inline const devices::HidDeviceInfo kSpaceMouse{"/dev/hidraw7", 0x256f, 0xc635, "SpaceMouse Compact"};

} // namespace trephine::testing_support
