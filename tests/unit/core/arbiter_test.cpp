// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/arbiter.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;

ArbiterConfig config() {
    ArbiterConfig c = default_arbiter_config();
    c.actions.push_back({"hover_fault", Action::kLevelout});
    c.actions.push_back({"lost_fault", Action::kLeveloutThenDescent});
    c.actions.push_back({"ignored", Action::kNone});
    c.actions.push_back({"crash_fault", Action::kFreefall});
    c.release_hold_us = 500 * kMs;
    c.transition_timeout_us = 3000 * kMs;
    return c;
}

struct ArbiterTest : ::testing::Test {
    ArbiterConfig cfg = config();
    VehicleArbiter arb{cfg};
    std::vector<TimedDecision> out;

    // Hovering at 1.8 m at rest: Kalman levelout 300 ms, descent 1.8 s (1 m/s).
    void fly(std::int64_t t, double vx = 0.0, double z = 1.8) {
        ArbiterStateSample s;
        s.vel_mps = {vx, 0.0, 0.0};
        s.pos_m = {0.0, 0.0, z};
        s.flying = true;
        arb.on_state(t, s, out);
    }
    void ground(std::int64_t t) {
        ArbiterStateSample s;
        s.flying = false;
        arb.on_state(t, s, out);
    }
    void tumble(std::int64_t t) {
        ArbiterStateSample s;
        s.flying = true;
        s.pos_m = {0, 0, 1};
        s.tumbled = true;
        arb.on_state(t, s, out);
    }
    void fault(std::int64_t t, const char* kind, bool active = true) {
        arb.on_fault(t, kind, active, out);
    }
    const Decision& last() const { return out.back().decision; }
};

TEST_F(ArbiterTest, DescentActionLevelsOutThenDescendsThenLandsAtTimeouts) {
    fly(0);
    fault(100 * kMs, "scalar_freq");
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 100 * kMs);
    EXPECT_EQ(last().action, Action::kDescent);
    EXPECT_EQ(last().reason, "scalar_freq");
    EXPECT_EQ(last().phase, Phase::kLevelout);
    EXPECT_EQ(last().plan.levelout_timeout_ms, 300);
    EXPECT_EQ(last().plan.descent_timeout_ms, 3857);  // 1.8 m / 0.7 m/s, plus 50 %
    // The next input comes late; both timeouts take effect at their exact instants.
    fly(5000 * kMs);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[1].t_us, 400 * kMs);
    EXPECT_EQ(out[1].decision.phase, Phase::kDescent);
    EXPECT_EQ(out[2].t_us, 4257 * kMs);  // 400 ms + 3857 ms
    EXPECT_EQ(out[2].decision.phase, Phase::kLanded);
}

TEST_F(ArbiterTest, TouchdownEndsDescentEarly) {
    fly(0);
    fault(0, "scalar_freq");
    fly(500 * kMs);  // in descent since 300 ms
    ground(900 * kMs);
    EXPECT_EQ(last().phase, Phase::kLanded);
    EXPECT_EQ(out.back().t_us, 900 * kMs);
}

TEST_F(ArbiterTest, DescentOnceBegunIsNeverGivenBack) {
    fly(0);
    fault(0, "run_test");
    fly(400 * kMs);
    EXPECT_EQ(last().phase, Phase::kDescent);
    fault(500 * kMs, "run_test", false);
    fly(2000 * kMs);
    EXPECT_EQ(last().phase, Phase::kDescent);  // 4 s raw-thrust descent, not released
    EXPECT_EQ(last().action, Action::kDescent);
}

TEST_F(ArbiterTest, MoreSevereFaultEscalatesAndSetpointsFollowIt) {
    fly(0, 1.0);  // ||v|| = 1: levelout 800 ms
    fault(0, "hover_fault");
    EXPECT_EQ(last().action, Action::kLevelout);
    fault(200 * kMs, "run_test");
    EXPECT_EQ(last().action, Action::kDescent);
    EXPECT_EQ(last().reason, "run_test");
    EXPECT_EQ(last().phase, Phase::kLevelout);
    EXPECT_EQ(last().plan.levelout.get(Axis::kRoll)->mode, AxisMode::kAbs);  // Algorithm 4
    EXPECT_EQ(last().plan.descent.get(Axis::kZ)->mode, AxisMode::kRaw);
    fly(800 * kMs);  // the levelout timeout of the original start
    EXPECT_EQ(last().phase, Phase::kDescent);
}

TEST_F(ArbiterTest, LessSevereFaultNeverDeescalates) {
    fly(0);
    fault(0, "scalar_freq");          // descent
    fault(100 * kMs, "hover_fault");  // levelout: lower
    EXPECT_EQ(last().action, Action::kDescent);
    EXPECT_EQ(last().reason, "scalar_freq");
    fault(150 * kMs, "scalar_freq", false);
    fly(350 * kMs);
    EXPECT_EQ(last().action, Action::kDescent);
    EXPECT_EQ(last().phase, Phase::kDescent);
}

TEST_F(ArbiterTest, LeveloutReleasesExactlyHoldAfterLastClear) {
    fly(0);
    fault(0, "hover_fault");
    fault(1000 * kMs, "hover_fault", false);  // levelout timeout (300 ms) long over
    const auto n = out.size();
    fly(1499 * kMs);
    EXPECT_EQ(out.size(), n);  // 499 ms after the clear: still levelled out
    fly(1600 * kMs);
    ASSERT_EQ(out.size(), n + 1);
    EXPECT_EQ(out.back().t_us, 1500 * kMs);
    EXPECT_EQ(last().phase, Phase::kReleased);
    EXPECT_EQ(last().action, Action::kNone);
}

TEST_F(ArbiterTest, LeveloutHoversWhileAnyFaultIsActive) {
    fly(0);
    fault(0, "hover_fault");
    fault(100 * kMs, "lost_fault");  // escalates to levelout_then_descent
    fault(200 * kMs, "lost_fault", false);
    fault(2000 * kMs, "hover_fault", false);
    fly(2400 * kMs);
    EXPECT_EQ(last().phase, Phase::kLevelout);
    fly(2600 * kMs);
    // levelout_then_descent returns to flying once every fault has been clear for the hold.
    EXPECT_EQ(last().phase, Phase::kFlying);
    EXPECT_EQ(out.back().t_us, 2500 * kMs);
}

TEST_F(ArbiterTest, ReleaseNeverBeforeLeveloutTimeout) {
    fly(0, 3.4);  // levelout 2 s (at the cap)
    fault(0, "hover_fault");
    fault(10 * kMs, "hover_fault", false);
    fly(1900 * kMs);
    EXPECT_EQ(last().phase, Phase::kLevelout);
    fly(2100 * kMs);
    EXPECT_EQ(last().phase, Phase::kReleased);
    EXPECT_EQ(out.back().t_us, 2000 * kMs);
}

TEST_F(ArbiterTest, TransitionBackToFlyingWhenClearedWithinTransitionTimeout) {
    fly(0);
    fault(0, "lost_fault");
    EXPECT_EQ(last().action, Action::kLeveloutThenDescent);
    fault(2000 * kMs, "lost_fault", false);
    fly(3000 * kMs);
    EXPECT_EQ(last().phase, Phase::kFlying);
    EXPECT_EQ(out.back().t_us, 2500 * kMs);
}

TEST_F(ArbiterTest, DescentWhenNotClearedWithinTransitionTimeout) {
    fly(0);
    fault(0, "lost_fault");
    fly(2999 * kMs);
    EXPECT_EQ(last().phase, Phase::kLevelout);
    fly(3100 * kMs);
    EXPECT_EQ(last().phase, Phase::kDescent);
    EXPECT_EQ(out.back().t_us, 3000 * kMs);
    fault(3200 * kMs, "lost_fault", false);  // too late: a descent is never given back
    fly(3300 * kMs);
    EXPECT_EQ(last().phase, Phase::kDescent);
}

TEST_F(ArbiterTest, TumbleInAnyPhaseIsFreefall) {
    tumble(0);
    EXPECT_EQ(last().phase, Phase::kFreefall);
    EXPECT_EQ(last().reason, "tumble");
    VehicleArbiter other(cfg);
    std::vector<TimedDecision> o;
    ArbiterStateSample s;
    s.flying = true;
    s.pos_m = {0, 0, 1};
    other.on_state(0, s, o);
    other.on_fault(0, "scalar_freq", true, o);
    other.on_state(500 * kMs, s, o);
    EXPECT_EQ(other.decision().phase, Phase::kDescent);
    s.tumbled = true;
    other.on_state(600 * kMs, s, o);
    EXPECT_EQ(other.decision().phase, Phase::kFreefall);
    EXPECT_EQ(other.decision().action, Action::kFreefall);
    EXPECT_EQ(other.decision().plan, EmergencyPlan{});  // motors cut: no setpoints
}

TEST_F(ArbiterTest, FreefallFaultCutsAtOnce) {
    fly(0);
    fault(10 * kMs, "crash_fault");
    EXPECT_EQ(last().phase, Phase::kFreefall);
    EXPECT_EQ(last().reason, "crash_fault");
}

TEST_F(ArbiterTest, DeckFaultOnTheGroundLocksUntilCleared) {
    ground(0);
    fault(100 * kMs, "ow");
    EXPECT_EQ(last().phase, Phase::kLocked);
    EXPECT_EQ(last().reason, "ow");
    fault(900 * kMs, "ow", false);
    EXPECT_EQ(last().phase, Phase::kFlying);
    EXPECT_EQ(last().action, Action::kNone);
}

TEST_F(ArbiterTest, DeckFaultInFlightTakesItsAction) {
    fly(0);
    fault(100 * kMs, "ow");
    EXPECT_EQ(last().phase, Phase::kLevelout);
    EXPECT_EQ(last().action, Action::kDescent);
    // Algorithm 4, "other" branch: descend on z position with x, y velocity held.
    EXPECT_EQ(last().plan.descent.get(Axis::kX)->mode, AxisMode::kVelocity);
}

TEST_F(ArbiterTest, AlertIsReportedButTakesNoControl) {
    fly(0);
    fault(0, "unbalance");
    EXPECT_EQ(last().action, Action::kAlert);
    EXPECT_EQ(last().phase, Phase::kFlying);
    EXPECT_EQ(last().plan, EmergencyPlan{});
    fault(100 * kMs, "unbalance", false);
    EXPECT_EQ(last().action, Action::kNone);
}

TEST_F(ArbiterTest, AlertDoesNotHoldALevelout) {
    fly(0);
    fault(0, "unbalance");
    fault(0, "hover_fault");
    fault(400 * kMs, "hover_fault", false);
    fly(1000 * kMs);
    EXPECT_EQ(last().phase, Phase::kReleased);
}

TEST_F(ArbiterTest, NoneActionIsIgnoredAndUnknownKindsAlert) {
    fly(0);
    fault(0, "ignored");
    EXPECT_TRUE(out.empty());
    fault(10 * kMs, "brand_new_kind");
    EXPECT_EQ(last().action, Action::kAlert);
    EXPECT_EQ(last().reason, "brand_new_kind");
}

TEST_F(ArbiterTest, FaultsOnTheGroundStartNothingUntilTakeOff) {
    ground(0);
    fault(0, "scalar_freq");
    EXPECT_TRUE(out.empty());
    fly(1000 * kMs);
    EXPECT_EQ(last().phase, Phase::kLevelout);
    EXPECT_EQ(out.back().t_us, 1000 * kMs);
}

TEST_F(ArbiterTest, MostSevereOfSeveralActiveFaultsWinsAtStart) {
    ground(0);
    fault(0, "hover_fault");
    fault(0, "lost_fault");
    fault(0, "unbalance");
    fly(100 * kMs);
    EXPECT_EQ(last().action, Action::kLeveloutThenDescent);
    EXPECT_EQ(last().reason, "lost_fault");
}

TEST_F(ArbiterTest, RunTestDescendsOnTheThrustTheVehicleHoveredOn) {
    // 2.5 s of flight at 100 Hz, the controller alternating 45 000 / 46 000, climbing at first
    // (50 000 in the first 0.5 s, which falls out of the 2 s window).
    cfg.strategy.base_thrust = 34000;
    cfg.strategy.base_thrust_fraction = 0.98;
    for (std::int64_t t = 0; t <= 2500 * kMs; t += 10 * kMs) {
        ArbiterStateSample s;
        s.pos_m = {0.0, 0.0, 1.0};
        s.flying = true;
        const std::int64_t i = t / (10 * kMs);
        s.thrust = t < 500 * kMs ? 50000.0 : (i % 2 == 0 ? 45000.0 : 46000.0);
        arb.on_state(t, s, out);
    }
    fault(2500 * kMs, "run_test");
    ASSERT_FALSE(out.empty());
    ASSERT_EQ(last().action, Action::kDescent);
    const auto& z = last().plan.descent.get(Axis::kZ);
    ASSERT_TRUE(z.has_value());
    EXPECT_EQ(z->mode, AxisMode::kRaw);
    // Window 0.5 .. 2.5 s: samples 50..250, 101 even (45 000) and 100 odd (46 000).
    const double hover = (101.0 * 45000.0 + 100.0 * 46000.0) / 201.0;
    EXPECT_NEAR(z->value, 0.98 * hover, 1e-6);
    // 1 m at half of 9.81 * 0.02 m/s^2: sqrt(2 / 0.0981) = 4.515 s, plus 50 %.
    EXPECT_EQ(last().plan.descent_timeout_ms, 6773);
}

TEST_F(ArbiterTest, RunTestFallsBackToBaseThrustWithoutThrustTelemetry) {
    cfg.strategy.base_thrust = 34000;
    for (std::int64_t t = 0; t <= 2500 * kMs; t += 10 * kMs) {
        fly(t);
    }
    fault(2500 * kMs, "run_test");
    ASSERT_FALSE(out.empty());
    EXPECT_DOUBLE_EQ(last().plan.descent.get(Axis::kZ)->value, 34000.0);
    EXPECT_EQ(last().plan.descent_timeout_ms, cfg.strategy.descent_timeout_us / 1000);
}

TEST(ArbiterBank, TimeRulesMatchTheDetectorEngine) {
    ArbiterBank bank(default_arbiter_config());
    std::vector<ArbiterBank::Output> out;
    ArbiterStateSample s;
    s.flying = true;
    s.pos_m = {0, 0, 1};
    EXPECT_TRUE(bank.process_state(5000 * kMs, "cf1", s, out));
    EXPECT_TRUE(bank.process_fault(5000 * kMs, "cf1", "scalar_freq", true, out));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_FALSE(bank.process_state(4500 * kMs, "cf1", s, out));  // 0.5 s back: rejected
    EXPECT_EQ(bank.rejected(RejectReason::kTimeBackwards), 1u);
    s.vel_mps[0] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(bank.process_state(5100 * kMs, "cf1", s, out));
    EXPECT_EQ(bank.rejected(RejectReason::kNonFinite), 1u);
    s.vel_mps[0] = 0.0;
    // Reboot: the arbiter starts afresh and says so.
    EXPECT_TRUE(bank.process_state(100 * kMs, "cf1", s, out));
    EXPECT_EQ(bank.reboots(), 1u);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[1].decision.phase, Phase::kFlying);
    EXPECT_EQ(out[1].decision.action, Action::kNone);
    EXPECT_EQ(out[1].decision.reason, "reboot");
    EXPECT_EQ(out[1].vehicle, "cf1");
}

}  // namespace
}  // namespace cfguard::core
