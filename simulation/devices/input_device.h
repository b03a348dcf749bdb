// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Input devices for the simulation, polled by the haptic loop: a tool pose (patient mm), buttons,
/// and whether the device is there at all. Devices that take force get it through setForce().
#include <cstdint>
#include <memory>
#include <algorithm>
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
/// The mouse and keyboard: the UI thread sets where the pointer aims; the haptic thread polls.
/// A hand, unlike a pointer, does not jump: with a speed set, the tool follows the aimed pose at
/// most that fast (slower while the drill runs, as a burr is led through bone), so a pointer that
/// moves in steps between frames still cuts a continuous path and the force has no spikes.
class ManualDevice : public InputDevice {
  public:
    struct HandSpeed {
        double drillingMmPerS = 0; ///< with the drill on; 0: the tool goes where the pointer aims at once
        double movingMmPerS = 0;   ///< with the drill off
    };
    ManualDevice() = default;
    explicit ManualDevice(HandSpeed hand) : m_hand(hand) {}
    void set(const DeviceState& s) { m_in.write(s); }
    DeviceState poll(double t) override {
        DeviceState s;
        if (m_in.read(s)) m_aim = s;
        const double dt = m_polled ? std::max(0.0, t - m_t) : 0.0;
        const glm::dvec3 from = m_last.pose.tip;
        m_last = m_aim;
        const double v = (m_aim.buttons & DrillButton) ? m_hand.drillingMmPerS : m_hand.movingMmPerS;
        if (m_polled && v > 0) {
            const glm::dvec3 d = m_aim.pose.tip - from;
            const double len = glm::length(d), step = v * dt;
            if (len > step) m_last.pose.tip = from + d * (step / len);
        }
        m_polled = true;
        m_t = t;
        return m_last;
    }
    void setForce(const glm::dvec3& f) override { m_force.write(f); }
    /// The newest force (UI thread); false when nothing new.
    bool force(glm::dvec3& f) { return m_force.read(f); }
    std::string name() const override { return "mouse and keyboard"; }

  private:
    haptics::TripleBuffer<DeviceState> m_in;
    haptics::TripleBuffer<glm::dvec3> m_force;
    HandSpeed m_hand;
    DeviceState m_aim, m_last;
    bool m_polled = false;
    double m_t = 0;
};

} // namespace trephine::devices
