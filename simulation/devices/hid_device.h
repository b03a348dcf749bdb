// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A live 3Dconnexion SpaceMouse / SpaceNavigator as an InputDevice: a reader thread takes the
/// HID reports (hidapi, or any HidBackend: tests script one), the haptic thread integrates them
/// into a tool pose (rate control) without waiting. Hot-plug: while no device is open the reader
/// looks again every half second; a device that disappears reads as disconnected in the next
/// haptic tick (the loop zeroes the force and pauses) and is reopened when it comes back.
/// Access denied (no udev rule) and "no device" give messages that say what to do.
///
/// Buttons: the left button is a dead-man switch for the drill (it runs while held), the right
/// button holds the burr menu open (twist the cap to choose, release to take it); while the menu
/// is open the tool does not move.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "simulation/devices/input_device.h"
#include "simulation/devices/spacemouse.h"

namespace trephine::devices {

struct HidDeviceInfo {
    std::string path;
    std::uint16_t vendor = 0, product = 0;
    std::string name;
};

class HidHandle {
  public:
    virtual ~HidHandle() = default;
    /// Reads one input report into `buf`: its size, 0 on timeout, < 0 when the device is gone.
    virtual int read(std::uint8_t* buf, std::size_t size, int timeoutMs) = 0;
};

class HidBackend {
  public:
    virtual ~HidBackend() = default;
    virtual std::vector<HidDeviceInfo> enumerate() = 0;
    /// Opens a device; nullptr with `error` set when it cannot (e.g. permission denied).
    virtual std::unique_ptr<HidHandle> open(const HidDeviceInfo& d, std::string& error) = 0;
};

/// The system's HID devices through hidapi (hidraw); nullptr when Trephine was built without it.
std::unique_ptr<HidBackend> makeHidapiBackend();

/// Where the udev rule that gives users access to 3Dconnexion devices is documented.
constexpr const char* kUdevRuleHelp = "docs/udev/70-trephine-spacemouse.rules (see docs/devices.md)";

struct SpaceMouseConfig {
    double mmPerS = 40.0, degPerS = 60.0; ///< at full deflection
    int deadZone = 12;
    int rescanMs = 500;                   ///< how often to look for a device while none is open
    /// Device axes → patient frame: columns are where the device's x (right), y (away from the
    /// user) and z (up) point in patient LPS mm; the GUI sets them from the view.
    glm::dmat3 toPatient{1.0};
};

class SpaceMouseDevice : public InputDevice {
  public:
    SpaceMouseDevice(std::unique_ptr<HidBackend> backend, const drill::ToolPose& start, const SpaceMouseConfig& c = {});
    ~SpaceMouseDevice() override;
    DeviceState poll(double t) override;
    std::string name() const override;
    /// What the trainee should know about the device (found, missing, access denied, lost…).
    std::string status() const;
    bool connected() const { return m_connected.load(); }
    /// Any 3Dconnexion device on the system (e.g. to choose it over the mouse).
    static std::vector<HidDeviceInfo> find(HidBackend& backend);
    void setFrame(const glm::dmat3& deviceToPatient) { m_frame.write(deviceToPatient); }
    /// Moves the tool (e.g. to the view's aim at the start); applied at the next poll.
    void setPose(const drill::ToolPose& p) { m_poseIn.write(p); }

  private:
    void readLoop();
    void setStatus(const std::string& s);
    std::unique_ptr<HidBackend> m_backend;
    SpaceMouseConfig m_cfg;
    std::thread m_thread;
    std::atomic<bool> m_stop{false}, m_connected{false};
    haptics::TripleBuffer<SpaceMouseState> m_state;
    haptics::TripleBuffer<glm::dmat3> m_frame;
    haptics::TripleBuffer<drill::ToolPose> m_poseIn;
    mutable std::mutex m_statusMutex; // UI only, never the haptic thread
    std::string m_status, m_name;
    // Haptic thread only:
    SpaceMouseState m_last;
    drill::ToolPose m_pose;
    glm::dmat3 m_toPatient{1.0};
    double m_lastT = -1;
};

} // namespace trephine::devices
