// SPDX-License-Identifier: Apache-2.0
#pragma once

// What a fault action asks of a vehicle: the action and the setpoints of its phases. Shared by
// the arbiter that decides it, the codec that carries it and the executors that fly it, so
// none of them depends on another's library for the vocabulary.

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace cfguard::core {

/// Fault actions of thesis 4.4, in ascending severity: with several active faults the largest
/// wins, and a running action is only ever replaced by a larger one.
enum class Action : std::uint8_t {
    kNone,
    kAlert,
    kLevelout,
    kLeveloutThenDescent,  // the thesis' "Levelout & (Descent or Transition)"
    kDescent,
    kFreefall,
};
inline constexpr std::array<std::string_view, 6> kActionNames{
    "none", "alert", "levelout", "levelout_then_descent", "descent", "freefall"};

/// Axes a setpoint override can take over (yaw is never overridden).
enum class Axis : std::uint8_t { kRoll, kPitch, kX, kY, kZ };
inline constexpr std::array<std::string_view, 5> kAxisNames{"roll", "pitch", "x", "y", "z"};

/// Controller mode of one overridden axis (thesis 2.4, Fig. 2.4): abs = position or angle,
/// velocity, raw = thrust as a PWM ratio, acceleration = the acceleration PID of 4.3.
enum class AxisMode : std::uint8_t { kAbs, kVelocity, kRaw, kAcceleration };
inline constexpr std::array<std::string_view, 4> kAxisModeNames{"abs", "velocity", "raw",
                                                                "acceleration"};

struct AxisSetpoint {
    AxisMode mode;
    double value;  // rad (roll, pitch abs), m, m/s, m/s^2, or PWM ratio (raw)

    bool operator==(const AxisSetpoint&) const = default;
};

/// The setpoint structure of a levelout or descent phase: only the axes that are set are
/// overridden.
struct Setpoints {
    std::array<std::optional<AxisSetpoint>, kAxisNames.size()> axes{};

    void set(Axis a, AxisMode m, double v) { axes[static_cast<std::size_t>(a)] = {m, v}; }
    [[nodiscard]] const std::optional<AxisSetpoint>& get(Axis a) const {
        return axes[static_cast<std::size_t>(a)];
    }
    bool operator==(const Setpoints&) const = default;
};

}  // namespace cfguard::core
