// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/supervisor.hpp"

#include <gtest/gtest.h>

namespace cfguard::gateway::sim {
namespace {

using S = SupervisorState;

// A flying vehicle's usual conditions.
constexpr std::uint32_t kAirborne = kArmed | kIsFlying | kRpmAtArmingValid;

struct Case {
    S from;
    std::uint32_t conditions;
    S to;
    const char* what;
};

class SupervisorTransition : public ::testing::TestWithParam<Case> {};

TEST_P(SupervisorTransition, FollowsReferenceTable) {
    const Case& c = GetParam();
    EXPECT_EQ(next(c.from, c.conditions), c.to)
        << c.what << ": got "
        << kSupervisorStateNames[static_cast<std::size_t>(next(c.from, c.conditions))];
}

// Reference §7.3, row by row, and the thesis' rows (Fig. 4.14).
INSTANTIATE_TEST_SUITE_P(
    Table, SupervisorTransition,
    ::testing::Values(
        Case{S::kNotInitialized, 0, S::kPreFlChecksNotPassed, "always"},
        Case{S::kPreFlChecksNotPassed, kEmergencyStop, S::kExceptFreeFall, "e-stop"},
        Case{S::kPreFlChecksNotPassed, 0, S::kPreFlChecksPassed, "checks pass"},
        Case{S::kPreFlChecksNotPassed, kIsTumbled, S::kPreFlChecksNotPassed, "tumbled blocks"},
        Case{S::kPreFlChecksNotPassed, kDeckFault, S::kPreFlChecksNotPassed, "deck fault blocks"},
        Case{S::kPreFlChecksPassed, kEmergencyStop, S::kExceptFreeFall, "e-stop"},
        Case{S::kPreFlChecksPassed, kDeckFault, S::kPreFlChecksNotPassed, "deck fault"},
        Case{S::kPreFlChecksPassed, kArmed, S::kArming, "armed"},
        Case{S::kPreFlChecksPassed, 0, S::kPreFlChecksPassed, "not armed: stays"},
        Case{S::kArming, kArmed | kEmergencyStop, S::kExceptFreeFall, "e-stop"},
        Case{S::kArming, 0, S::kPreFlChecksNotPassed, "not armed"},
        Case{S::kArming, kArmed | kSpinupTimeout, S::kPreFlChecksNotPassed, "spin-up timeout"},
        Case{S::kArming, kArmed | kRpmAtArmingValid, S::kReadyToFly, "rpm valid"},
        Case{S::kReadyToFly, kArmed | kMotorsNotResponding, S::kExceptFreeFall, "motors"},
        Case{S::kReadyToFly, kArmed | kPreflightTimeout, S::kPreFlChecksNotPassed, "timeout"},
        Case{S::kReadyToFly, 0, S::kPreFlChecksNotPassed, "not armed"},
        Case{S::kReadyToFly, kArmed | kIsFlying, S::kFlying, "is flying"},
        Case{S::kFlying, kAirborne | kWdtTimeout, S::kExceptFreeFall, "watchdog timeout"},
        Case{S::kFlying, kAirborne | kDeckFault, S::kExceptFreeFall, "deck fault"},
        Case{S::kFlying, kAirborne | kIsTumbled, S::kCrashed, "tumbled"},
        Case{S::kFlying, kIsFlying, S::kReset, "not armed"},
        Case{S::kFlying, kAirborne | kWdtWarning, S::kWarningLevelOut, "watchdog warning"},
        Case{S::kFlying, kArmed, S::kLanded, "not flying"},
        Case{S::kFlying, kAirborne, S::kFlying, "nominal"},
        Case{S::kFlying, kAirborne | kOverrideLevelout, S::kLevelout, "thesis: override"},
        Case{S::kFlying, kAirborne | kOverrideDescent, S::kDescent, "thesis: descent at once"},
        Case{S::kFlying, kAirborne | kOverrideLevelout | kIsTumbled, S::kCrashed,
             "tumble wins over an override"},
        Case{S::kLanded, kArmed | kLandingTimeout, S::kReset, "landing timeout"},
        Case{S::kLanded, kArmed | kMotorsNotResponding, S::kExceptFreeFall, "motors"},
        Case{S::kLanded, kArmed | kIsFlying, S::kFlying, "flies again"},
        Case{S::kReset, 0, S::kPreFlChecksNotPassed, "always"},
        Case{S::kWarningLevelOut, kAirborne | kWdtWarning | kWdtTimeout, S::kExceptFreeFall,
             "watchdog timeout"},
        Case{S::kWarningLevelOut, kAirborne | kWdtWarning | kIsTumbled, S::kExceptFreeFall,
             "tumbled"},
        Case{S::kWarningLevelOut, kAirborne | kWdtWarning, S::kWarningLevelOut, "still stale"},
        Case{S::kWarningLevelOut, kAirborne, S::kFlying, "setpoints again"},
        Case{S::kExceptFreeFall, 0, S::kLocked, "always"},
        Case{S::kLocked, 0, S::kLocked, "reboot required"},
        Case{S::kCrashed, kIsCrashed, S::kCrashed, "still crashed"},
        Case{S::kCrashed, 0, S::kPreFlChecksNotPassed, "recovered"},
        Case{S::kCrashed, kIsCrashed | kEmergencyStop, S::kLocked, "e-stop"},
        Case{S::kLevelout, kAirborne | kOverrideLevelout, S::kLevelout, "thesis: holds"},
        Case{S::kLevelout, kAirborne | kOverrideDescent, S::kDescent, "thesis: descend"},
        Case{S::kLevelout, kAirborne | kOverrideRelease, S::kFlying, "thesis: transition back"},
        Case{S::kLevelout, kAirborne | kIsTumbled, S::kExceptFreeFall, "thesis: tumble"},
        Case{S::kDescent, kAirborne | kOverrideRelease, S::kDescent, "thesis: never given back"},
        Case{S::kDescent, kAirborne | kDescentDone, S::kLanded, "thesis: timeout"},
        Case{S::kDescent, kArmed, S::kLanded, "thesis: touchdown"},
        Case{S::kDescent, kAirborne | kIsTumbled, S::kExceptFreeFall, "thesis: tumble"}));

TEST(Supervisor, MotorsRunOnlyInFlyableStates) {
    for (const S s : {S::kArming, S::kReadyToFly, S::kFlying, S::kWarningLevelOut, S::kLanded,
                      S::kLevelout, S::kDescent}) {
        EXPECT_TRUE(motors_allowed(s)) << kSupervisorStateNames[static_cast<std::size_t>(s)];
    }
    for (const S s : {S::kNotInitialized, S::kPreFlChecksNotPassed, S::kPreFlChecksPassed,
                      S::kReset, S::kExceptFreeFall, S::kLocked, S::kCrashed}) {
        EXPECT_FALSE(motors_allowed(s)) << kSupervisorStateNames[static_cast<std::size_t>(s)];
    }
}

TEST(TumbleDetector, TiltedForMoreThanOneSecond) {
    TumbleDetector d;
    EXPECT_FALSE(d.update(0, 0.0, 0.8, 0.4));     // about 66 degrees: tilted from now
    EXPECT_FALSE(d.update(1000, 0.0, 0.8, 0.4));  // exactly 1 s: not yet
    EXPECT_TRUE(d.update(1001, 0.0, 0.8, 0.4));
    EXPECT_FALSE(d.update(1002, 0.0, 0.0, 1.0));  // level again
}

TEST(TumbleDetector, UpsideDownForMoreThanATenthOfASecond) {
    TumbleDetector d;
    EXPECT_FALSE(d.update(0, 0.0, 0.3, -0.5));
    EXPECT_FALSE(d.update(100, 0.0, 0.3, -0.5));
    EXPECT_TRUE(d.update(101, 0.0, 0.3, -0.5));
}

TEST(TumbleDetector, TimedFromTheFirstTiltAndResetByFreeFall) {
    TumbleDetector d;
    d.update(0, 0.0, 0.9, 0.3);                  // tilted at 0
    EXPECT_TRUE(d.update(150, 0.0, 0.3, -0.5));  // upside down, 150 ms after the first tilt
    TumbleDetector f;
    f.update(0, 0.0, 0.9, 0.3);
    EXPECT_FALSE(f.update(500, 0.05, 0.05, 0.05));  // free fall: acceptable, timer reset
    EXPECT_FALSE(f.update(1200, 0.0, 0.9, 0.3));    // tilted again from 1200 ms
    EXPECT_TRUE(f.update(2201, 0.0, 0.9, 0.3));
}

}  // namespace
}  // namespace cfguard::gateway::sim
