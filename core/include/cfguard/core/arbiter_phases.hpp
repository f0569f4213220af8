// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace cfguard::core {

/// Supervisor phases (thesis Fig. 4.14). flying: the user is in control; released: control
/// given back after a levelout; landed and freefall end the flight (until a reboot).
enum class Phase : std::uint8_t {
    kFlying,
    kLevelout,
    kDescent,
    kLanded,
    kReleased,
    kFreefall,
    kLocked,
};
inline constexpr std::array<std::string_view, 7> kPhaseNames{
    "flying", "levelout", "descent", "landed", "released", "freefall", "locked"};

/// What the arbiter knows at an instant, as bits: the input of `next()`.
namespace phase_condition {
inline constexpr std::uint32_t kTumbled = 1u << 0;         // the vehicle reported a tumble
inline constexpr std::uint32_t kFreefallWanted = 1u << 1;  // the most severe fault: freefall
inline constexpr std::uint32_t kAirborne = 1u << 2;        // the vehicle says it flies
inline constexpr std::uint32_t kOwActive = 1u << 3;        // a deck (ow) fault is active
inline constexpr std::uint32_t kControlWanted = 1u << 4;   // an active fault >= levelout
inline constexpr std::uint32_t kLeveloutOver = 1u << 5;    // the levelout timeout passed
inline constexpr std::uint32_t kReleaseDue = 1u << 6;      // faults clear for the release hold
inline constexpr std::uint32_t kRunsLevelout = 1u << 7;    // the running action: levelout
inline constexpr std::uint32_t kRunsLeveloutThenDescent = 1u << 8;  // ... levelout_then_descent
inline constexpr std::uint32_t kTransitionOver = 1u << 9;           // the transition timeout passed
inline constexpr std::uint32_t kDescentOver = 1u << 10;             // the descent timeout passed
}  // namespace phase_condition

/// What a transition does beside changing the phase.
enum class PhaseEffect : std::uint8_t {
    kFreefall,  // the action becomes freefall, its reason the tumble or the fault
    kLock,      // a deck fault on the ground: nothing may take off
    kUnlock,
    kStart,    // plan the most severe fault's action from the latest state
    kRelease,  // control back to the user: no action
    kDescend,  // the descent's timeout starts now
    kLand,
};

struct PhaseStep {
    Phase to;
    PhaseEffect effect;
};

/// One step of the arbiter's phase machine: the first transition of the phase's ordered list
/// whose required conditions all hold and whose excluded ones are all clear; none when no
/// transition fires. Pure: the arbiter computes the conditions and applies the effect.
std::optional<PhaseStep> next(Phase from, std::uint32_t conditions);

}  // namespace cfguard::core
