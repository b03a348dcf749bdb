// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/devices/hid_device.h"

#include <algorithm>
#include <cerrno>
#include <chrono>

#include <unistd.h>

#ifdef TREPHINE_HAVE_HIDAPI
#include <hidapi.h>
#endif

namespace trephine::devices {

#ifdef TREPHINE_HAVE_HIDAPI
namespace {
std::string narrow(const wchar_t* w) {
    std::string s;
    for (; w && *w; ++w) s += *w < 128 ? char(*w) : '?';
    return s;
}

class HidapiHandle : public HidHandle {
  public:
    explicit HidapiHandle(hid_device* d) : m_d(d) {}
    ~HidapiHandle() override { hid_close(m_d); }
    int read(std::uint8_t* buf, std::size_t size, int timeoutMs) override { return hid_read_timeout(m_d, buf, size, timeoutMs); }

  private:
    hid_device* m_d;
};

class HidapiBackend : public HidBackend {
  public:
    HidapiBackend() { m_ok = hid_init() == 0; }
    ~HidapiBackend() override {
        if (m_ok) hid_exit();
    }
    std::vector<HidDeviceInfo> enumerate() override {
        std::vector<HidDeviceInfo> out;
        if (!m_ok) return out;
        hid_device_info* list = hid_enumerate(0, 0);
        for (hid_device_info* d = list; d; d = d->next)
            out.push_back({d->path ? d->path : "", d->vendor_id, d->product_id, narrow(d->product_string)});
        hid_free_enumeration(list);
        return out;
    }
    std::unique_ptr<HidHandle> open(const HidDeviceInfo& d, std::string& error) override {
        if (!m_ok) {
            error = "hidapi could not be initialised";
            return nullptr;
        }
        // hidraw nodes are root's unless a udev rule says otherwise: say so plainly.
        if (::access(d.path.c_str(), R_OK) != 0 && errno == EACCES) {
            error = "access to " + d.path + " is denied: install the udev rule " + kUdevRuleHelp + ", then replug the device";
            return nullptr;
        }
        hid_device* h = hid_open_path(d.path.c_str());
        if (!h) {
            error = "cannot open " + d.path + ": " + narrow(hid_error(nullptr));
            return nullptr;
        }
        hid_set_nonblocking(h, 0);
        return std::make_unique<HidapiHandle>(h);
    }

  private:
    bool m_ok = false;
};
} // namespace

std::unique_ptr<HidBackend> makeHidapiBackend() { return std::make_unique<HidapiBackend>(); }
#else
std::unique_ptr<HidBackend> makeHidapiBackend() { return nullptr; }
#endif

std::vector<HidDeviceInfo> SpaceMouseDevice::find(HidBackend& backend) {
    std::vector<HidDeviceInfo> out;
    for (const HidDeviceInfo& d : backend.enumerate())
        if (isSpaceMouse(d.vendor, d.product)) out.push_back(d);
    return out;
}

SpaceMouseDevice::SpaceMouseDevice(std::unique_ptr<HidBackend> backend, const drill::ToolPose& start, const SpaceMouseConfig& c)
    : m_backend(std::move(backend)), m_cfg(c), m_pose(start), m_toPatient(c.toPatient) {
    m_status = m_backend ? "looking for a SpaceMouse…" : "this build has no HID support (hidapi)";
    if (m_backend) m_thread = std::thread([this] { readLoop(); });
}

SpaceMouseDevice::~SpaceMouseDevice() {
    m_stop.store(true);
    if (m_thread.joinable()) m_thread.join();
}

std::string SpaceMouseDevice::name() const {
    std::lock_guard<std::mutex> lock(m_statusMutex);
    return m_name.empty() ? std::string("SpaceMouse") : m_name;
}

std::string SpaceMouseDevice::status() const {
    std::lock_guard<std::mutex> lock(m_statusMutex);
    return m_status;
}

void SpaceMouseDevice::setStatus(const std::string& s) {
    std::lock_guard<std::mutex> lock(m_statusMutex);
    m_status = s;
}

void SpaceMouseDevice::readLoop() {
    std::unique_ptr<HidHandle> h;
    SpaceMouseState st;
    bool everOpened = false;
    std::uint8_t buf[64];
    while (!m_stop.load()) {
        if (!h) {
            const std::vector<HidDeviceInfo> found = find(*m_backend);
            std::string why;
            for (const HidDeviceInfo& d : found) {
                std::string err;
                h = m_backend->open(d, err);
                if (h) {
                    {
                        std::lock_guard<std::mutex> lock(m_statusMutex);
                        m_name = d.name.empty() ? "SpaceMouse" : d.name;
                        m_status = (everOpened ? "reconnected: " : "using ") + m_name + " (" + d.path + ")";
                    }
                    everOpened = true;
                    st = SpaceMouseState{}; // no stale deflection from before a replug
                    m_state.write(st);
                    m_connected.store(true);
                    break;
                }
                why = err;
            }
            if (!h) {
                if (found.empty())
                    setStatus(everOpened ? "the SpaceMouse was unplugged: force is off and the session paused; plug it in again"
                                         : "no SpaceMouse found (3Dconnexion, USB or its receiver): using mouse and keyboard");
                else
                    setStatus("a SpaceMouse is there but " + why);
                for (int w = 0; w < m_cfg.rescanMs && !m_stop.load(); w += 10) std::this_thread::sleep_for(std::chrono::milliseconds(10));
            }
            continue;
        }
        const int n = h->read(buf, sizeof buf, 20);
        if (n < 0) { // gone: disconnected from the next haptic tick on
            m_connected.store(false);
            h.reset();
            setStatus("the SpaceMouse was unplugged: force is off and the session paused; plug it in again");
            continue;
        }
        if (n > 0 && parseSpaceMouseReport(buf, std::size_t(n), st)) m_state.write(st);
    }
    m_connected.store(false);
}

DeviceState SpaceMouseDevice::poll(double t) {
    DeviceState s;
    s.connected = m_connected.load(std::memory_order_acquire);
    SpaceMouseState in;
    if (m_state.read(in)) m_last = in;
    glm::dmat3 f;
    if (m_frame.read(f)) m_toPatient = f;
    drill::ToolPose p;
    if (m_poseIn.read(p)) m_pose = p;
    const double dt = m_lastT < 0 ? 0.0 : std::clamp(t - m_lastT, 0.0, 0.05);
    m_lastT = t;
    const bool menu = (m_last.buttons & 2u) != 0;
    if (s.connected && !menu && dt > 0) {
        // Rate control in the device frame, then into the patient frame the view gives.
        const drill::ToolPose local{glm::transpose(m_toPatient) * m_pose.tip, glm::transpose(m_toPatient) * m_pose.axis};
        const drill::ToolPose moved = integrateRate(local, m_last, dt, m_cfg.mmPerS, m_cfg.degPerS, m_cfg.deadZone);
        m_pose = {m_toPatient * moved.tip, glm::normalize(m_toPatient * moved.axis)};
    }
    s.pose = m_pose;
    s.buttons = (m_last.buttons & 1u ? DrillButton : 0u) | (menu ? MenuButton : 0u);
    s.twist = std::clamp(m_last.rotation.z / 350.0, -1.0, 1.0);
    if (!s.connected) s.buttons = 0;
    return s;
}

} // namespace trephine::devices
