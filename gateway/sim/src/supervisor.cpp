// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/supervisor.hpp"

#include <cmath>
#include <span>

namespace cfguard::gateway::sim {

namespace {

using S = SupervisorState;

/// A transition fires when its trigger holds and no blocker bit is set. The trigger is "any":
/// a set bit of `any_set` or a clear bit of `any_clear`; "all": every bit of `all_clear` clear;
/// or always.
struct Transition {
    enum class Kind { kAlways, kAny, kAllClear };
    S to;
    Kind kind;
    std::uint32_t any_set = 0;
    std::uint32_t any_clear = 0;
    std::uint32_t all_clear = 0;
    std::uint32_t blockers = 0;
};

constexpr Transition always(S to, std::uint32_t blockers = 0) {
    return {to, Transition::Kind::kAlways, 0, 0, 0, blockers};
}
constexpr Transition any(S to, std::uint32_t set, std::uint32_t clear = 0,
                         std::uint32_t blockers = 0) {
    return {to, Transition::Kind::kAny, set, clear, 0, blockers};
}
constexpr Transition all_clear(S to, std::uint32_t clear) {
    return {to, Transition::Kind::kAllClear, 0, 0, clear, 0};
}

// Reference §7.3, in order; the thesis' rows (Fig. 4.14) are marked.
constexpr std::array kNotInitialized{always(S::kPreFlChecksNotPassed)};
constexpr std::array kPreFlNotPassed{any(S::kExceptFreeFall, kEmergencyStop),
                                     always(S::kPreFlChecksPassed, kIsTumbled | kDeckFault)};
constexpr std::array kPreFlPassed{any(S::kExceptFreeFall, kEmergencyStop),
                                  any(S::kPreFlChecksNotPassed, kIsTumbled | kDeckFault),
                                  any(S::kArming, kArmed, 0, kIsTumbled)};
constexpr std::array kArming{any(S::kExceptFreeFall, kEmergencyStop),
                             any(S::kPreFlChecksNotPassed, kIsTumbled | kSpinupTimeout, kArmed),
                             any(S::kReadyToFly, kRpmAtArmingValid)};
constexpr std::array kReadyToFly{
    any(S::kExceptFreeFall, kEmergencyStop | kMotorsNotResponding),
    any(S::kPreFlChecksNotPassed, kIsTumbled | kPreflightTimeout | kDeckFault, kArmed),
    any(S::kFlying, kIsFlying)};
constexpr std::array kFlying{
    any(S::kExceptFreeFall, kWdtTimeout | kEmergencyStop | kDeckFault | kMotorsNotResponding),
    any(S::kCrashed, kIsTumbled),
    any(S::kReset, 0, kArmed),
    any(S::kLevelout, kOverrideLevelout),  // thesis
    any(S::kDescent, kOverrideDescent),    // thesis: a descent without a levelout
    any(S::kWarningLevelOut, kWdtWarning),
    any(S::kLanded, 0, kIsFlying)};
constexpr std::array kLanded{any(S::kReset, kLandingTimeout, kArmed),
                             any(S::kExceptFreeFall, kMotorsNotResponding),
                             any(S::kFlying, kIsFlying)};
constexpr std::array kReset{always(S::kPreFlChecksNotPassed)};
constexpr std::array kWarningLevelOut{
    any(S::kExceptFreeFall, kWdtTimeout | kIsTumbled | kEmergencyStop | kDeckFault),
    any(S::kExceptFreeFall, kMotorsNotResponding),
    all_clear(S::kFlying, kWdtWarning | kWdtTimeout)};
constexpr std::array kExceptFreeFall{always(S::kLocked)};
constexpr std::array<Transition, 0> kLocked{};
constexpr std::array kCrashed{all_clear(S::kPreFlChecksNotPassed, kIsCrashed | kIsTumbled),
                              any(S::kLocked, kEmergencyStop)};
// Thesis: a tumble in levelout or descent is a free fall; a descent is never given back.
constexpr std::array kLevelout{any(S::kExceptFreeFall, kIsTumbled | kEmergencyStop),
                               any(S::kDescent, kOverrideDescent),
                               any(S::kFlying, kOverrideRelease)};
constexpr std::array kDescent{any(S::kExceptFreeFall, kIsTumbled | kEmergencyStop),
                              any(S::kLanded, kDescentDone, kIsFlying)};

constexpr std::array<std::span<const Transition>, kSupervisorStateNames.size()> kTable{
    kNotInitialized, kPreFlNotPassed,  kPreFlPassed,    kArming, kReadyToFly, kFlying,   kLanded,
    kReset,          kWarningLevelOut, kExceptFreeFall, kLocked, kCrashed,    kLevelout, kDescent};

static_assert(kSupervisorStateNames.size() == static_cast<std::size_t>(S::kDescent) + 1,
              "one name per state");

bool fires(const Transition& t, std::uint32_t c) {
    if ((c & t.blockers) != 0) {
        return false;
    }
    switch (t.kind) {
        case Transition::Kind::kAlways:
            return true;
        case Transition::Kind::kAny:
            return (c & t.any_set) != 0 || (~c & t.any_clear) != 0;
        case Transition::Kind::kAllClear:
            return (c & t.all_clear) == 0;
    }
    return false;
}

}  // namespace

bool motors_allowed(SupervisorState s) {
    switch (s) {
        case S::kArming:
        case S::kReadyToFly:
        case S::kFlying:
        case S::kWarningLevelOut:
        case S::kLanded:
        case S::kLevelout:
        case S::kDescent:
            return true;
        default:
            return false;
    }
}

SupervisorState next(SupervisorState s, std::uint32_t conditions) {
    for (const Transition& t : kTable[static_cast<std::size_t>(s)]) {
        if (fires(t, conditions)) {
            return t.to;
        }
    }
    return s;
}

bool TumbleDetector::update(std::int64_t t_ms, double ax, double ay, double az) {
    constexpr double kFreeFallG = 0.1;
    constexpr double kTiltedG = 0.5;
    constexpr double kUpsideDownG = -0.2;
    constexpr std::int64_t kTiltedMs = 1000;
    constexpr std::int64_t kUpsideDownMs = 100;
    if (std::abs(ax) < kFreeFallG && std::abs(ay) < kFreeFallG && std::abs(az) < kFreeFallG) {
        tilted_ = false;  // free fall is acceptable
        tumbled_ = false;
        return false;
    }
    if (az < kTiltedG) {
        if (!tilted_) {
            tilted_ = true;
            tilted_since_ms_ = t_ms;
        }
        const std::int64_t held = t_ms - tilted_since_ms_;
        tumbled_ = held > kTiltedMs || (az < kUpsideDownG && held > kUpsideDownMs);
    } else {
        tilted_ = false;
        tumbled_ = false;
    }
    return tumbled_;
}

}  // namespace cfguard::gateway::sim
