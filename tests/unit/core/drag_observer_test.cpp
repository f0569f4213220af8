// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/drag_observer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace cfguard::core {
namespace {

constexpr double kDrag = 0.2;                    // drag over mass [1/s]
constexpr double kBiasX = 0.05, kBiasY = -0.03;  // accelerometer bias [m/s^2]

struct Motion {
    double yaw_rad = 0.0;
    // Body velocity as a function of time [s].
    double vx(double t) const { return 1.0 * std::sin(0.7 * t); }
    double vy(double t) const { return 0.8 * std::cos(0.5 * t); }
    std::array<double, 3> world(double bx, double by) const {
        const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
        return {c * bx - s * by, s * bx + c * by, 0.0};
    }
};

/// Feeds `seconds` of level flight from `t0`: accelerometer at 500 Hz reading the drag of the
/// body velocity, state at 100 Hz, position updates at 50 Hz when `positions`. `estimate_offset`
/// is added to the world velocity the state reports (an estimate that drifted).
void fly(DragVelocityObserver& o, const Motion& m, double t0, double seconds, bool positions,
         std::array<double, 2> estimate_offset = {}) {
    for (int i = 0; i <= static_cast<int>(seconds * 1000.0); ++i) {
        const double t = t0 + i / 1000.0;
        const auto t_us = static_cast<std::int64_t>(std::llround(t * 1e6));
        if (i % 2 == 0) {
            o.on_accelerometer(t_us, {-kDrag * m.vx(t) + kBiasX, -kDrag * m.vy(t) + kBiasY, 9.81});
        }
        if (positions && i % 20 == 0) {
            o.on_position_update(t_us);
        }
        if (i % 10 == 0) {
            auto v = m.world(m.vx(t), m.vy(t));
            v[0] += estimate_offset[0];
            v[1] += estimate_offset[1];
            o.on_state(t_us, v, {0.0, 0.0, m.yaw_rad});
        }
    }
}

TEST(DragVelocityObserver, FitsTheDragAndTheBiasFromFlightWithPositions) {
    DragVelocityObserver o;
    Motion m;
    m.yaw_rad = 0.5;
    fly(o, m, 0.0, 20.0, true);
    const auto c = o.calibration();
    ASSERT_TRUE(c.has_value());
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(c->axes[i].drag_per_s, kDrag, 0.01) << i;
    }
    EXPECT_NEAR(c->axes[0].bias_mps2, kBiasX, 0.005);
    EXPECT_NEAR(c->axes[1].bias_mps2, kBiasY, 0.005);
    EXPECT_TRUE(o.positioned());
}

TEST(DragVelocityObserver, TellsTheTrueVelocityWhenTheEstimateDriftsInAnOutage) {
    DragVelocityObserver o;
    Motion m;
    m.yaw_rad = std::numbers::pi / 2;  // body x is world y
    fly(o, m, 0.0, 20.0, true);
    // Positions stop; the estimate is off by (0.4, -0.3) m/s in the world frame.
    fly(o, m, 20.001, 2.0, false, {0.4, -0.3});
    EXPECT_FALSE(o.positioned());
    const double t = 22.001;
    const auto truth = m.world(m.vx(t), m.vy(t));
    const auto v = o.velocity_world_xy();
    ASSERT_TRUE(v.has_value());
    // The 50 ms low-pass lags a velocity that changes at under 0.7 m/s^2 by under 0.04 m/s.
    EXPECT_NEAR((*v)[0], truth[0], 0.05);
    EXPECT_NEAR((*v)[1], truth[1], 0.05);
    const auto e = o.estimate_error_xy();
    ASSERT_TRUE(e.has_value());
    EXPECT_NEAR((*e)[0], 0.4, 0.05);
    EXPECT_NEAR((*e)[1], -0.3, 0.05);
}

TEST(DragVelocityObserver, FollowsAnErrorThatGrowsWithoutLagAndIsZeroWhilePositioned) {
    DragVelocityObserver o;
    Motion m;
    fly(o, m, 0.0, 20.0, true);
    ASSERT_TRUE(o.estimate_error_xy().has_value());
    EXPECT_EQ(*o.estimate_error_xy(), (std::array<double, 2>{0.0, 0.0}));
    // The outage: the estimate drifts away at 0.5 m/s per second in x, -0.25 in y.
    for (int k = 1; k <= 30; ++k) {
        const double t0 = 20.0 + 0.1 * k;
        fly(o, m, t0, 0.099, false, {0.5 * (t0 - 20.0), -0.25 * (t0 - 20.0)});
    }
    const auto e = o.estimate_error_xy();
    ASSERT_TRUE(e.has_value());
    EXPECT_NEAR((*e)[0], 0.5 * 3.0, 0.03);  // a first-order filter would lag by 0.08
    EXPECT_NEAR((*e)[1], -0.25 * 3.0, 0.03);
}

TEST(DragVelocityObserver, AGapInTheStateSamplesHoldsTheErrorInsteadOfDroppingIt) {
    DragVelocityObserver o;
    Motion m;
    fly(o, m, 0.0, 20.0, true);
    fly(o, m, 20.001, 1.0, false, {0.4, -0.3});
    const auto before = o.estimate_error_xy();
    ASSERT_TRUE(before.has_value());
    // 300 ms without a state sample (a radio dropout), then the outage goes on.
    fly(o, m, 21.3, 1.0, false, {0.4, -0.3});
    const auto after = o.estimate_error_xy();
    ASSERT_TRUE(after.has_value());
    EXPECT_NEAR((*after)[0], 0.4, 0.05);
    EXPECT_NEAR((*after)[1], -0.3, 0.05);
}

TEST(DragVelocityObserver, IsNotTrustedAfterOnlyHovering) {
    DragVelocityObserver o;
    for (int i = 0; i < 20000; ++i) {
        const std::int64_t t = i * 1000;
        o.on_accelerometer(t, {kBiasX, kBiasY, 9.81});
        o.on_position_update(t);
        if (i % 10 == 0) {
            o.on_state(t, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0});
        }
    }
    EXPECT_FALSE(o.calibration().has_value());
    EXPECT_FALSE(o.estimate_error_xy().has_value());
}

TEST(DragVelocityObserver, DoesNotCalibrateOnAnEstimateWithoutPositions) {
    DragVelocityObserver o;
    fly(o, Motion{}, 0.0, 20.0, false);
    EXPECT_FALSE(o.calibration().has_value());
    EXPECT_FALSE(o.positioned());
}

TEST(DragVelocityObserver, RefusesADragOfTheWrongSign) {
    DragVelocityObserver o;
    const Motion m;
    for (int i = 0; i <= 20000; ++i) {
        const double t = i / 1000.0;
        const auto t_us = static_cast<std::int64_t>(i) * 1000;
        o.on_accelerometer(t_us, {kDrag * m.vx(t), kDrag * m.vy(t), 9.81});  // pushes forward
        o.on_position_update(t_us);
        if (i % 10 == 0) {
            o.on_state(t_us, m.world(m.vx(t), m.vy(t)), {0.0, 0.0, 0.0});
        }
    }
    EXPECT_FALSE(o.calibration().has_value());
}

TEST(DragVelocityObserver, IgnoresNonFiniteAndOutOfOrderSamples) {
    DragVelocityObserver clean;
    DragVelocityObserver fed;
    Motion m;
    fly(clean, m, 0.0, 20.0, true);
    fly(fed, m, 0.0, 20.0, true);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    fed.on_accelerometer(20000000, {nan, 0.0, 9.81});
    fed.on_accelerometer(1000, {5.0, 5.0, 9.81});  // older than the last
    fed.on_state(20000000, {nan, 0.0, 0.0}, {0.0, 0.0, 0.0});
    fed.on_state(1000, {9.0, 9.0, 0.0}, {0.0, 0.0, 0.0});
    fed.on_state(20000000, {0.0, 0.0, 0.0}, {0.0, std::numeric_limits<double>::infinity(), 0.0});
    ASSERT_TRUE(fed.calibration().has_value());
    EXPECT_EQ(fed.calibration()->axes[0].drag_per_s, clean.calibration()->axes[0].drag_per_s);
    EXPECT_EQ(fed.velocity_world_xy(), clean.velocity_world_xy());
}

TEST(DragVelocityObserver, DisabledItTellsNothing) {
    DragObserverConfig c;
    c.enabled = false;
    DragVelocityObserver o(c);
    fly(o, Motion{}, 0.0, 20.0, true);
    EXPECT_FALSE(o.calibration().has_value());
    EXPECT_FALSE(o.estimate_error_xy().has_value());
}

TEST(PlanCorrector, CorrectsWhilePositionsAreLostThenRestoresThePlanTheGivenNumberOfTimes) {
    EmergencyPlan plan{};
    plan.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    plan.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
    PlanCorrector c(plan, 2);
    DragVelocityObserver o;
    Motion m;
    fly(o, m, 0.0, 20.0, true);
    EXPECT_EQ(c.step(o), PlanCorrector::Send::kNothing);  // positioned, nothing corrected yet
    fly(o, m, 20.001, 2.0, false, {0.4, -0.3});
    ASSERT_EQ(c.step(o), PlanCorrector::Send::kCorrected);
    EXPECT_TRUE(c.correcting());
    EXPECT_NEAR(c.setpoints().levelout.get(Axis::kX)->value, 0.4, 0.05);
    EXPECT_NEAR(c.setpoints().levelout.get(Axis::kY)->value, -0.3, 0.05);
    fly(o, m, 22.002, 0.5, true);  // positions back
    EXPECT_EQ(c.step(o), PlanCorrector::Send::kRestored);
    EXPECT_FALSE(c.correcting());
    EXPECT_EQ(c.setpoints(), plan);
    EXPECT_EQ(c.step(o), PlanCorrector::Send::kRestored);
    EXPECT_EQ(c.restores_left(), 0);
    EXPECT_EQ(c.step(o), PlanCorrector::Send::kNothing);
}

TEST(PlanCorrector, SendsNothingWithoutATrustedFit) {
    EmergencyPlan plan{};
    plan.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    PlanCorrector c(plan, 10);
    DragVelocityObserver o;
    fly(o, Motion{}, 0.0, 2.0, false);  // never positioned: no fit
    EXPECT_EQ(c.step(o), PlanCorrector::Send::kNothing);
    EXPECT_FALSE(c.correcting());
}

TEST(VelocityCorrected, AddsTheErrorToVelocitySetpointsAndHoldsVelocityInsteadOfLevel) {
    EmergencyPlan p{};
    p.levelout_timeout_ms = 800;
    p.descent_timeout_ms = 3900;
    p.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    p.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
    p.levelout.set(Axis::kZ, AxisMode::kVelocity, 0.0);
    p.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    p.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    p.descent.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    const EmergencyPlan c = velocity_corrected(p, {0.4, -0.3});
    EXPECT_EQ(c.levelout.get(Axis::kX), (AxisSetpoint{AxisMode::kVelocity, 0.4}));
    EXPECT_EQ(c.levelout.get(Axis::kY), (AxisSetpoint{AxisMode::kVelocity, -0.3}));
    EXPECT_EQ(c.levelout.get(Axis::kZ), (AxisSetpoint{AxisMode::kVelocity, 0.0}));  // z: its own
    EXPECT_FALSE(c.descent.get(Axis::kRoll).has_value());
    EXPECT_FALSE(c.descent.get(Axis::kPitch).has_value());
    EXPECT_EQ(c.descent.get(Axis::kX), (AxisSetpoint{AxisMode::kVelocity, 0.4}));
    EXPECT_EQ(c.descent.get(Axis::kY), (AxisSetpoint{AxisMode::kVelocity, -0.3}));
    EXPECT_EQ(c.descent.get(Axis::kZ), (AxisSetpoint{AxisMode::kVelocity, -0.7}));
    EXPECT_EQ(c.levelout_timeout_ms, 800);
    EXPECT_EQ(c.descent_timeout_ms, 3900);
}

TEST(VelocityCorrected, LeavesAttitudeRawThrustAndAccelerationHoldsAlone) {
    EmergencyPlan run_test{};  // Algorithm 4 for a run test: level hold, raw thrust
    run_test.levelout.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    run_test.levelout.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    run_test.descent = run_test.levelout;
    run_test.descent.set(Axis::kZ, AxisMode::kRaw, 0.6);
    EXPECT_EQ(velocity_corrected(run_test, {0.4, -0.3}), run_test);

    EmergencyPlan pwm{};  // a velocity levelout, then a level hold on raw thrust
    pwm.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    pwm.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
    pwm.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    pwm.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    pwm.descent.set(Axis::kZ, AxisMode::kRaw, 0.6);
    const EmergencyPlan c = velocity_corrected(pwm, {0.4, -0.3});
    EXPECT_EQ(c.descent, pwm.descent);
    EXPECT_EQ(c.levelout.get(Axis::kX), (AxisSetpoint{AxisMode::kVelocity, 0.4}));

    EmergencyPlan acceleration{};
    acceleration.levelout.set(Axis::kX, AxisMode::kAcceleration, -1.0);
    acceleration.levelout.set(Axis::kY, AxisMode::kAcceleration, 0.5);
    acceleration.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    acceleration.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    acceleration.descent.set(Axis::kZ, AxisMode::kAcceleration, -1.0);
    EXPECT_EQ(velocity_corrected(acceleration, {0.4, -0.3}), acceleration);
}

}  // namespace
}  // namespace cfguard::core
