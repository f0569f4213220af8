// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace cfguard::gateway::sim {

/// Supervisor states: the firmware's (reference §7.1, in its order) and the thesis' extension
/// (Fig. 4.14: levelout and descent driven by an override).
enum class SupervisorState : std::uint8_t {
    kNotInitialized,
    kPreFlChecksNotPassed,
    kPreFlChecksPassed,
    kArming,
    kReadyToFly,
    kFlying,
    kLanded,
    kReset,
    kWarningLevelOut,
    kExceptFreeFall,
    kLocked,
    kCrashed,
    kLevelout,  // thesis
    kDescent,   // thesis
};
inline constexpr std::array<std::string_view, 14> kSupervisorStateNames{
    "not_initialized",  "preflight_not_passed",
    "preflight_passed", "arming",
    "ready_to_fly",     "flying",
    "landed",           "reset",
    "warning_levelout", "except_freefall",
    "locked",           "crashed",
    "levelout",         "descent"};

/// Condition bits (reference §7.2, then the thesis' override conditions).
enum Condition : std::uint32_t {
    kArmed = 1u << 0,
    kIsFlying = 1u << 1,
    kIsTumbled = 1u << 2,
    kWdtWarning = 1u << 3,
    kWdtTimeout = 1u << 4,
    kEmergencyStop = 1u << 5,
    kIsCrashed = 1u << 6,
    kPreflightTimeout = 1u << 7,
    kLandingTimeout = 1u << 8,
    kDeckFault = 1u << 9,
    kRpmAtArmingValid = 1u << 10,
    kSpinupTimeout = 1u << 11,
    kMotorsNotResponding = 1u << 12,
    kOverrideLevelout = 1u << 13,  // an override asks for (or holds) a levelout
    kOverrideDescent = 1u << 14,   // its levelout is over: descend
    kOverrideRelease = 1u << 15,   // control goes back to the commander
    kDescentDone = 1u << 16,       // descent timeout reached
};

/// Whether motors may run in a state (reference §7.1, plus the thesis' states).
bool motors_allowed(SupervisorState s);

/// One step of the supervisor: the first transition of the state's ordered list whose trigger
/// holds and that no blocker stops (reference §7.3); the same state when none does. Pure.
SupervisorState next(SupervisorState s, std::uint32_t conditions);

/// Tumble detection of reference §7.4 on the accelerometer [g]: tilted (z < 0.5) for more than
/// 1000 ms or upside down (z < -0.2) for more than 100 ms, both timed from the moment the craft
/// first tilted; free fall (all axes below 0.1 g) resets the timer. Time is an argument.
class TumbleDetector {
public:
    bool update(std::int64_t t_ms, double ax_g, double ay_g, double az_g);
    [[nodiscard]] bool tumbled() const { return tumbled_; }

private:
    bool tilted_ = false;
    std::int64_t tilted_since_ms_ = 0;
    bool tumbled_ = false;
};

}  // namespace cfguard::gateway::sim
