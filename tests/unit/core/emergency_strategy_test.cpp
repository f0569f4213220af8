// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/emergency_strategy.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace cfguard::core {
namespace {

StrategyConfig strategy(Strategy s) {
    StrategyConfig c;
    c.strategy = s;
    return c;
}

StateSnapshot moving(double vx, double vy, double vz, double z = 1.8) {
    return StateSnapshot{{vx, vy, vz}, z, std::nullopt};
}

void expect_axis(const Setpoints& s, Axis a, AxisMode m, double v) {
    ASSERT_TRUE(s.get(a).has_value()) << kAxisNames[static_cast<std::size_t>(a)];
    EXPECT_EQ(s.get(a)->mode, m) << kAxisNames[static_cast<std::size_t>(a)];
    EXPECT_DOUBLE_EQ(s.get(a)->value, v) << kAxisNames[static_cast<std::size_t>(a)];
}

void expect_free(const Setpoints& s, Axis a) {
    EXPECT_FALSE(s.get(a).has_value()) << kAxisNames[static_cast<std::size_t>(a)];
}

TEST(LeveloutTimeout, KalmanIsLinearInSpeedAndCappedAtTwoSeconds) {
    const auto c = strategy(Strategy::kKalman);
    EXPECT_EQ(levelout_timeout_ms(c, moving(0, 0, 0)), 300);      // 0.5 * 0 + 0.3
    EXPECT_EQ(levelout_timeout_ms(c, moving(0.6, 0.8, 0)), 800);  // ||v|| = 1
    EXPECT_EQ(levelout_timeout_ms(c, moving(3.4, 0, 0)), 2000);   // exactly at the cap
    EXPECT_EQ(levelout_timeout_ms(c, moving(0, -3.5, 0)), 2000);  // capped, not 2050
    EXPECT_EQ(levelout_timeout_ms(c, moving(30, 0, 0)), 2000);
    EXPECT_EQ(levelout_timeout_ms(strategy(Strategy::kPwm), moving(1, 0, 0)), 800);
}

TEST(LeveloutTimeout, AccelerationRoundsUpLargestAxisOverAmax) {
    const auto c = strategy(Strategy::kAcceleration);
    EXPECT_EQ(levelout_timeout_ms(c, moving(0, 0, 0)), 0);
    EXPECT_EQ(levelout_timeout_ms(c, moving(3.0, 1.0, 0)), 1000);   // ceil(3 / 3)
    EXPECT_EQ(levelout_timeout_ms(c, moving(3.01, 0, 0)), 2000);    // ceil(1.003)
    EXPECT_EQ(levelout_timeout_ms(c, moving(0.5, -6.5, 0)), 3000);  // |v_y| wins
}

TEST(DescentTimeout, KalmanIsAltitudeOverDescentVelocity) {
    auto c = strategy(Strategy::kKalman);
    c.descent_velocity_mps = 0.5;
    c.descent_timeout_margin = 0.0;
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kVelocity), 3600);
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kAbs), 3600);
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, -0.1), AxisMode::kVelocity), 0);
}

TEST(DescentTimeout, MarginLengthensOnlyTheModelledDescents) {
    auto c = strategy(Strategy::kKalman);
    c.descent_timeout_margin = 0.5;
    c.descent_timeout_us = 3500000;
    c.descent_velocity_mps = 1.0;
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kAbs), 2700);  // 1.8 s * 1.5
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kAcceleration),
              3450);                                                               // 2.3 s * 1.5
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kRaw), 3500);  // fixed
}

TEST(DescentTimeout, AccelerationProfileOfEquation410) {
    auto c = strategy(Strategy::kAcceleration);
    c.descent_timeout_margin = 0.0;
    // 1 m/s^2 for 1 s covers 0.5 m; below that, t = sqrt(2 z / a).
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 0.5), AxisMode::kAcceleration), 1000);
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 0.125), AxisMode::kAcceleration), 500);
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kAcceleration), 2300);
}

TEST(DescentTimeout, RawThrustDescentIsFixed) {
    auto c = strategy(Strategy::kKalman);
    c.descent_timeout_us = 3500000;
    EXPECT_EQ(descent_timeout_ms(c, moving(0, 0, 0, 1.8), AxisMode::kRaw), 3500);
}

TEST(Algorithm4, RunTestHoldsRollPitchAndDescendsOnBaseThrust) {
    auto c = strategy(Strategy::kKalman);
    c.base_thrust = 34000;
    const auto p = plan_emergency(FaultClass::kRunTest, c, moving(1, 0, 0));
    expect_axis(p.levelout, Axis::kRoll, AxisMode::kAbs, 0.0);
    expect_axis(p.levelout, Axis::kPitch, AxisMode::kAbs, 0.0);
    expect_free(p.levelout, Axis::kZ);
    expect_free(p.levelout, Axis::kX);
    expect_axis(p.descent, Axis::kRoll, AxisMode::kAbs, 0.0);
    expect_axis(p.descent, Axis::kPitch, AxisMode::kAbs, 0.0);
    expect_axis(p.descent, Axis::kZ, AxisMode::kRaw, 34000.0);
    EXPECT_EQ(p.descent_timeout_ms, c.descent_timeout_us / 1000);
    EXPECT_EQ(p.levelout_timeout_ms, 800);
}

StateSnapshot hovering(double hover_thrust, double z) {
    return StateSnapshot{{0, 0, 0}, z, hover_thrust};
}

TEST(Algorithm4, RunTestDescendsOnAFractionOfTheVehiclesHoverThrust) {
    auto c = strategy(Strategy::kKalman);
    c.base_thrust = 34000;
    c.base_thrust_fraction = 0.98;
    c.descent_timeout_margin = 0.5;
    // A 34 g vehicle hovering at 45 500: 0.98 * 45 500 = 44 590, whatever base_thrust says.
    const auto p = plan_emergency(FaultClass::kRunTest, c, hovering(45500, 1.8));
    expect_axis(p.descent, Axis::kZ, AxisMode::kRaw, 44590.0);
    EXPECT_EQ(p.hover_thrust, 45500.0);  // where it came from, for the operator
    // Modelled on half its sink, 9.81 * 0.02 / 2 = 0.0981 m/s^2: 1.8 m in sqrt(3.6 / 0.0981) =
    // 6.058 s, * 1.5.
    EXPECT_EQ(p.descent_timeout_ms, 9087);
    // A velocity descent does not use it.
    c.strategy = Strategy::kKalman;
    EXPECT_FALSE(plan_emergency(FaultClass::kScalarFreq, c, hovering(45500, 1.8)).hover_thrust);
    // The pwm strategy's descent is the same raw thrust.
    c.strategy = Strategy::kPwm;
    expect_axis(plan_emergency(FaultClass::kOther, c, hovering(45500, 1.8)).descent, Axis::kZ,
                AxisMode::kRaw, 44590.0);
}

TEST(Algorithm4, AbsoluteBaseThrustWithoutAHoverThrustOrAFraction) {
    auto c = strategy(Strategy::kKalman);
    c.base_thrust = 34000;
    c.descent_timeout_us = 3500000;
    c.base_thrust_fraction = 0.98;
    const auto unknown = plan_emergency(FaultClass::kRunTest, c, moving(0, 0, 0, 1.8));
    expect_axis(unknown.descent, Axis::kZ, AxisMode::kRaw, 34000.0);
    EXPECT_EQ(unknown.descent_timeout_ms, 3500);
    EXPECT_FALSE(unknown.hover_thrust);
    c.base_thrust_fraction = 0.0;
    const auto off = plan_emergency(FaultClass::kRunTest, c, hovering(45500, 1.8));
    expect_axis(off.descent, Axis::kZ, AxisMode::kRaw, 34000.0);
    EXPECT_EQ(off.descent_timeout_ms, 3500);
    EXPECT_FALSE(off.hover_thrust);
    // A vehicle that hovered on full thrust (a climb-corrected estimate can exceed it) is told
    // full thrust at most: the override packet carries 0..65535.
    c.base_thrust_fraction = 0.99;
    expect_axis(plan_emergency(FaultClass::kRunTest, c, hovering(68000, 1.0)).descent, Axis::kZ,
                AxisMode::kRaw, 65535.0);
    // A fraction that would not sink is never modelled (the configuration refuses it).
    c.base_thrust_fraction = 1.0;
    EXPECT_EQ(plan_emergency(FaultClass::kRunTest, c, hovering(45500, 1.8)).descent_timeout_ms,
              3500);
}

TEST(HoverThrust, MeanOfTheLastTwoSecondsOfFlight) {
    HoverThrustEstimate h;
    EXPECT_FALSE(h.value());
    // 100 Hz: 1 s at 30 000 while climbing, then 2 s alternating 44 000 / 46 000.
    std::int64_t t = 0;
    for (; t <= 1000000; t += 10000) {
        h.add(t, 30000.0, 0.0, true);
    }
    ASSERT_TRUE(h.value());  // 0 .. 1.0 s: half the window
    EXPECT_DOUBLE_EQ(*h.value(), 30000.0);
    for (int i = 0; t <= 3010000; t += 10000, ++i) {
        h.add(t, i % 2 == 0 ? 44000.0 : 46000.0, 0.0, true);
    }
    // The window holds 1.01 .. 3.01 s: 201 samples, 101 of 44 000 and 100 of 46 000.
    EXPECT_NEAR(*h.value(), (101.0 * 44000.0 + 100.0 * 46000.0) / 201.0, 1e-6);
}

TEST(HoverThrust, AClimbOrASinkIsTakenOutOfTheMean) {
    // A take-off climb from 0 to 0.5 m/s in 1 s on a vehicle that hovers at 45 000: it commands
    // 45 000 (9.81 + 0.5) / 9.81 = 47 294 all along.
    const double g = 9.81;
    HoverThrustEstimate h;
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        h.add(t, 45000.0 * (g + 0.5) / g, 0.5 * static_cast<double>(t) / 1e6, true);
    }
    ASSERT_TRUE(h.value());
    EXPECT_NEAR(*h.value(), 45000.0, 1e-6);
    // Then 1 s braking back to rest (0.5 m/s down to 0) at 45 000 (9.81 - 0.5) / 9.81: over the
    // 2 s window the climb and the braking balance, and vz is back where it began.
    for (std::int64_t t = 1010000; t <= 2010000; t += 10000) {
        h.add(t, 45000.0 * (g - 0.5) / g, 0.5 - 0.5 * static_cast<double>(t - 1010000) / 1e6, true);
    }
    EXPECT_NEAR(*h.value(), 45000.0, 45000.0 * 0.0015);
    // vz at each end is the mean of its 0.25 s: one sample of 10 m/s moves it by 10 / 26.
    HoverThrustEstimate spike;
    for (std::int64_t t = 0; t <= 2000000; t += 10000) {
        spike.add(t, 45000.0, t < 2000000 ? 0.0 : 10.0, true);
    }
    const double a = 10.0 / 26.0 / 1.75;  // over the 1.75 s between the two ends
    EXPECT_NEAR(*spike.value(), 45000.0 * g / (g + a), 1e-6);
    // An estimate that jumps by 10 m/s for good counts as 0.5 m/s^2 at most.
    HoverThrustEstimate jump;
    for (std::int64_t t = 0; t <= 2000000; t += 10000) {
        jump.add(t, 45000.0, t < 1700000 ? 0.0 : 10.0, true);
    }
    EXPECT_NEAR(*jump.value(), 45000.0 * g / (g + 0.5), 1e-6);
}

TEST(HoverThrust, UnknownUntilHalfAWindowOfFlightAndForgottenOnLanding) {
    HoverThrustEstimate h;
    for (std::int64_t t = 0; t < 990000; t += 10000) {
        h.add(t, 45000.0, 0.0, true);
    }
    EXPECT_FALSE(h.value());  // 0 .. 0.98 s
    h.add(1000000, 45000.0, 0.0, true);
    EXPECT_TRUE(h.value());
    h.add(1010000, 45000.0, 0.0, false);
    EXPECT_FALSE(h.value());
    // Samples that are no thrust at all do not count.
    for (std::int64_t t = 2000000; t <= 4000000; t += 10000) {
        h.add(t, t % 20000 == 0 ? 40000.0 : 0.0, 0.0, true);
        h.add(t, std::numeric_limits<double>::quiet_NaN(), 0.0, true);
        h.add(t, 40000.0, std::numeric_limits<double>::quiet_NaN(), true);
        h.add(t, -5.0, 0.0, true);
    }
    ASSERT_TRUE(h.value());
    EXPECT_DOUBLE_EQ(*h.value(), 40000.0);
}

TEST(Algorithm4, ScalarFreqLevelsOutOnVelocityAndDescendsOnZVelocityWithRollPitchHold) {
    const auto c = strategy(Strategy::kKalman);
    const auto p = plan_emergency(FaultClass::kScalarFreq, c, moving(2, 0, 0, 1.8));
    expect_axis(p.levelout, Axis::kX, AxisMode::kVelocity, 0.0);
    expect_axis(p.levelout, Axis::kY, AxisMode::kVelocity, 0.0);
    expect_axis(p.levelout, Axis::kZ, AxisMode::kVelocity, 0.0);
    expect_free(p.levelout, Axis::kRoll);
    expect_axis(p.descent, Axis::kZ, AxisMode::kVelocity, -0.7);  // the default descent speed
    expect_axis(p.descent, Axis::kRoll, AxisMode::kAbs, 0.0);
    expect_axis(p.descent, Axis::kPitch, AxisMode::kAbs, 0.0);
    expect_free(p.descent, Axis::kX);
    EXPECT_EQ(p.levelout_timeout_ms, 1300);
    EXPECT_EQ(p.descent_timeout_ms, 3857);  // 1.8 m at 0.7 m/s = 2.571 s, plus 50 %
}

TEST(Algorithm4, OtherFaultsDescendOnZVelocityWithXYVelocityHold) {
    auto c = strategy(Strategy::kKalman);
    c.descent_velocity_mps = 0.4;
    const auto p = plan_emergency(FaultClass::kOther, c, moving(0, 0, 0, 1.0));
    expect_axis(p.levelout, Axis::kZ, AxisMode::kVelocity, 0.0);
    expect_axis(p.descent, Axis::kZ, AxisMode::kVelocity, -0.4);
    EXPECT_EQ(p.descent_timeout_ms, 3750);  // 1.0 m at 0.4 m/s, plus 50 %
    expect_axis(p.descent, Axis::kX, AxisMode::kVelocity, 0.0);
    expect_axis(p.descent, Axis::kY, AxisMode::kVelocity, 0.0);
    expect_free(p.descent, Axis::kRoll);
}

TEST(Strategies, AccelerationLeveloutBringsEachAxisToRest) {
    const auto c = strategy(Strategy::kAcceleration);
    // max |v| = 2.4 -> t = ceil(0.8) = 1 s, a = v / -1 s.
    const auto p = plan_emergency(FaultClass::kScalarFreq, c, moving(2.4, -1.2, 0.3, 1.8));
    EXPECT_EQ(p.levelout_timeout_ms, 1000);
    expect_axis(p.levelout, Axis::kX, AxisMode::kAcceleration, -2.4);
    expect_axis(p.levelout, Axis::kY, AxisMode::kAcceleration, 1.2);
    expect_axis(p.levelout, Axis::kZ, AxisMode::kAcceleration, -0.3);
    expect_axis(p.descent, Axis::kRoll, AxisMode::kAbs, 0.0);
    expect_axis(p.descent, Axis::kZ, AxisMode::kAcceleration, -1.0);
    EXPECT_EQ(p.descent_timeout_ms, 3450);  // (4.10) 2.3 s, plus the default 50 % margin
    const auto zero = plan_emergency(FaultClass::kScalarFreq, strategy(Strategy::kAccelerationZero),
                                     moving(2.4, -1.2, 0.3, 1.8));
    expect_axis(zero.descent, Axis::kX, AxisMode::kAcceleration, 0.0);
    expect_axis(zero.descent, Axis::kY, AxisMode::kAcceleration, 0.0);
    expect_free(zero.descent, Axis::kRoll);
}

TEST(Strategies, ZeroLengthAccelerationLeveloutHasNoDivisionByZero) {
    const auto p =
        plan_emergency(FaultClass::kOther, strategy(Strategy::kAcceleration), moving(0, 0, 0));
    EXPECT_EQ(p.levelout_timeout_ms, 0);
    expect_axis(p.levelout, Axis::kX, AxisMode::kAcceleration, 0.0);
}

TEST(Strategies, PwmDescendsOnBaseThrustWithRollPitchHold) {
    auto c = strategy(Strategy::kPwm);
    c.base_thrust = 30000;
    const auto p = plan_emergency(FaultClass::kScalarFreq, c, moving(1, 0, 0));
    expect_axis(p.levelout, Axis::kX, AxisMode::kVelocity, 0.0);
    expect_axis(p.descent, Axis::kZ, AxisMode::kRaw, 30000.0);
    expect_axis(p.descent, Axis::kRoll, AxisMode::kAbs, 0.0);
    EXPECT_EQ(p.descent_timeout_ms, 4000);
}

}  // namespace
}  // namespace cfguard::core
