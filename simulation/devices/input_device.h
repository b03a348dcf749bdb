// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Input devices for the simulation, polled by the haptic loop: a tool pose (patient mm), buttons,
/// and whether the device is there at all. Devices that take force get it through setForce().
#include <cstdint>
#include <memory>
#include <string>

#include "simulation/drill/trajectory.h"
#include "simulation/haptics/triple_buffer.h"

namespace trephine::devices {

/// Buttons as the haptic loop and recordings see them (a trajectory's `buttons` column).
/// LiftFlapButton: a rising edge lifts the bone flap (recorded, so replays lift it too).
enum Button : std::uint32_t { DrillButton = 1u, MenuButton = 2u, LiftFlapButton = 4u };

struct DeviceState {
    bool connected = true;
    drill::ToolPose pose;
    std::uint32_t buttons = 0;
    double twist = 0; ///< turn of the device's cap about its vertical axis (−1..1; the burr menu)
};

class InputDevice {
  public:
    virtual ~InputDevice() = default;
    /// The state at session time `t` (seconds); called from the haptic thread.
    virtual DeviceState poll(double t) = 0;
    /// Force for devices that render it (N, patient frame); others ignore it.
    virtual void setForce(const glm::dvec3& /*force*/) {}
    virtual std::string name() const = 0;
};

/// Replays a recorded trajectory; optionally disappears at `lostAt` seconds (device-loss tests).
class ScriptedDevice : public InputDevice {
  public:
    explicit ScriptedDevice(drill::Trajectory t, double lostAt = -1.0) : m_t(std::move(t)), m_lostAt(lostAt) {}
    DeviceState poll(double t) override {
        DeviceState s;
        if (m_lostAt >= 0 && t >= m_lostAt) {
            s.connected = false;
            return s;
        }
        const drill::TrajectorySample smp = m_t.at(m_t.samples.empty() ? 0.0 : m_t.samples.front().t + t);
        s.pose = smp.pose();
        s.buttons = smp.buttons;
        return s;
    }
    void setForce(const glm::dvec3& f) override { m_lastForce = f; }
    std::string name() const override { return "scripted trajectory"; }
    const drill::Trajectory& trajectory() const { return m_t; }
    glm::dvec3 lastForce() const { return m_lastForce; }

  private:
    drill::Trajectory m_t;
    double m_lostAt;
    glm::dvec3 m_lastForce{0.0};
};

/// A device driven by another thread (mouse and keyboard in the GUI, a test): set() publishes a
/// state, poll() returns the newest (lock-free); the force is kept for the overlay.
class ManualDevice : public InputDevice {
  public:
    void set(const DeviceState& s) { m_in.write(s); }
    DeviceState poll(double) override {
        DeviceState s;
        if (m_in.read(s)) m_last = s;
        return m_last;
    }
    void setForce(const glm::dvec3& f) override { m_force.write(f); }
    /// The newest force (UI thread); false when nothing new.
    bool force(glm::dvec3& f) { return m_force.read(f); }
    std::string name() const override { return "mouse and keyboard"; }

  private:
    haptics::TripleBuffer<DeviceState> m_in;
    haptics::TripleBuffer<glm::dvec3> m_force;
    DeviceState m_last;
};

} // namespace trephine::devices
