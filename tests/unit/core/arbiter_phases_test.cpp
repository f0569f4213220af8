// SPDX-License-Identifier: Apache-2.0
// The phase machine of thesis 4.4 / Fig. 4.14 read as rules, each case worked out from the
// thesis' text, not from the table.
#include <gtest/gtest.h>

#include "cfguard/core/arbiter_phases.hpp"

namespace cfguard::core {
namespace {

namespace c = phase_condition;

Phase to(Phase from, std::uint32_t conditions) {
    const auto s = next(from, conditions);
    return s ? s->to : from;
}

TEST(ArbiterPhases, ATumbleIsAFreefallInEveryPhaseThatHasNotEndedTheFlight) {
    for (const Phase p :
         {Phase::kFlying, Phase::kLevelout, Phase::kDescent, Phase::kReleased, Phase::kLocked}) {
        const auto s = next(p, c::kTumbled | c::kAirborne);
        ASSERT_TRUE(s) << kPhaseNames[static_cast<std::size_t>(p)];
        EXPECT_EQ(s->to, Phase::kFreefall);
        EXPECT_EQ(s->effect, PhaseEffect::kFreefall);
    }
    EXPECT_FALSE(next(Phase::kLanded, c::kTumbled));
    EXPECT_FALSE(next(Phase::kFreefall, c::kTumbled));
}

TEST(ArbiterPhases, AControllingFaultStartsItsActionOnlyInTheAir) {
    EXPECT_EQ(to(Phase::kFlying, c::kControlWanted), Phase::kFlying);
    const auto s = next(Phase::kFlying, c::kControlWanted | c::kAirborne);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->to, Phase::kLevelout);
    EXPECT_EQ(s->effect, PhaseEffect::kStart);
    EXPECT_EQ(to(Phase::kReleased, c::kControlWanted | c::kAirborne), Phase::kLevelout);
}

TEST(ArbiterPhases, ADeckFaultOnTheGroundLocksUntilItClearsOrTheVehicleFlies) {
    EXPECT_EQ(to(Phase::kFlying, c::kOwActive), Phase::kLocked);
    EXPECT_EQ(to(Phase::kFlying, c::kOwActive | c::kAirborne), Phase::kFlying);
    EXPECT_EQ(to(Phase::kLocked, c::kOwActive), Phase::kLocked);
    EXPECT_EQ(to(Phase::kLocked, 0), Phase::kFlying);
    EXPECT_EQ(to(Phase::kLocked, c::kOwActive | c::kAirborne), Phase::kFlying);
}

TEST(ArbiterPhases, ALeveloutHoldsForItsTimeoutThenGivesControlBackOnceFaultsAreClear) {
    const std::uint32_t levelout = c::kAirborne | c::kRunsLevelout;
    EXPECT_EQ(to(Phase::kLevelout, levelout | c::kReleaseDue), Phase::kLevelout);
    EXPECT_EQ(
        to(Phase::kLevelout, levelout | c::kLeveloutOver | c::kControlWanted | c::kTransitionOver),
        Phase::kLevelout);  // a levelout alone never descends
    const auto s = next(Phase::kLevelout, levelout | c::kLeveloutOver | c::kReleaseDue);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->to, Phase::kReleased);
    EXPECT_EQ(s->effect, PhaseEffect::kRelease);
}

TEST(ArbiterPhases, LeveloutThenDescentDescendsOnlyWhenItsFaultOutlastsTheTransitionTimeout) {
    const std::uint32_t ltd = c::kAirborne | c::kRunsLeveloutThenDescent | c::kLeveloutOver;
    EXPECT_EQ(to(Phase::kLevelout, ltd | c::kControlWanted), Phase::kLevelout);
    EXPECT_EQ(to(Phase::kLevelout, ltd | c::kControlWanted | c::kTransitionOver), Phase::kDescent);
    EXPECT_EQ(to(Phase::kLevelout, ltd | c::kTransitionOver), Phase::kLevelout);  // hold
    EXPECT_EQ(to(Phase::kLevelout, ltd | c::kReleaseDue | c::kTransitionOver), Phase::kFlying);
}

TEST(ArbiterPhases, ADescentsLeveloutEndsInTheDescentAndTheDescentInLanded) {
    const auto s = next(Phase::kLevelout, c::kAirborne | c::kLeveloutOver | c::kControlWanted);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->to, Phase::kDescent);
    EXPECT_EQ(s->effect, PhaseEffect::kDescend);
    EXPECT_EQ(to(Phase::kDescent, c::kAirborne | c::kControlWanted), Phase::kDescent);
    EXPECT_EQ(to(Phase::kDescent, c::kAirborne | c::kDescentOver), Phase::kLanded);
    EXPECT_EQ(to(Phase::kDescent, c::kControlWanted), Phase::kLanded);  // touched down
    EXPECT_EQ(to(Phase::kDescent, c::kAirborne | c::kReleaseDue),
              Phase::kDescent);  // a descent is never given back
}

}  // namespace
}  // namespace cfguard::core
