// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/quadrotor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cfguard/sim/controller.hpp"
#include "cfguard/sim/imu.hpp"

namespace cfguard::gateway::sim {
namespace {

// Inverse of (3.13), solved here from the quadratic: the PWM giving `grams` of thrust.
double pwm_for_grams(double grams) {
    return (-9.44e-5 + std::sqrt(9.44e-5 * 9.44e-5 + 4.0 * 1.65e-9 * grams)) / (2.0 * 1.65e-9);
}

TEST(Drag, TheDefaultIsLinearAndTheSameOnEveryAxis) {
    const QuadrotorParams p;
    const Eigen::Matrix3d yawed = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).matrix();
    EXPECT_EQ(drag_force(p, {1.0, -2.0, 0.5}, yawed), Eigen::Vector3d(-0.007, 0.014, -0.0035));
}

TEST(Drag, PerAxisAndQuadraticTermsActOnTheBodyFrameAirspeed) {
    QuadrotorParams p;
    p.drag_body_ns_per_m = Eigen::Vector3d(0.01, 0.02, 0.0);
    p.quadratic_drag_ns2_per_m2 = Eigen::Vector3d(0.001, 0.0, 0.0);
    // Yawed 90 deg left: world x is body -y, world y is body x.
    const Eigen::Matrix3d yaw90 =
        Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitZ()).matrix();
    // 2 m/s along world y = 2 m/s along body x: -(0.01 * 2 + 0.001 * 2 * 2) N on body x,
    // which is world y.
    const Eigen::Vector3d f = drag_force(p, {0.0, 2.0, 0.0}, yaw90);
    EXPECT_NEAR(f.x(), 0.0, 1e-12);
    EXPECT_NEAR(f.y(), -0.024, 1e-12);
    // 2 m/s along world x = -2 m/s along body y: +0.02 * 2 N on body y, i.e. -0.04 N world x.
    EXPECT_NEAR(drag_force(p, {2.0, 0.0, 0.0}, yaw90).x(), -0.04, 1e-12);
}

TEST(Drag, MovingWithTheWindThereIsNoneAndStillInItTheWindPushes) {
    QuadrotorParams p;
    p.wind_mps = Eigen::Vector3d(0.5, 0.0, 0.0);
    const Eigen::Matrix3d level = Eigen::Matrix3d::Identity();
    EXPECT_NEAR(drag_force(p, {0.5, 0.0, 0.0}, level).norm(), 0.0, 1e-12);
    EXPECT_NEAR(drag_force(p, Eigen::Vector3d::Zero(), level).x(), 0.007 * 0.5, 1e-12);
}

TEST(Quadrotor, QuarterWeightPerMotorHoldsItsAltitude) {
    Quadrotor q{QuadrotorParams{}};
    q.mutable_state().pos_m = {0.0, 0.0, 1.0};
    const double pwm = pwm_for_grams(34.0 / 4.0);  // ~48.66 k
    EXPECT_NEAR(pwm, 48660.0, 50.0);
    // Spin the motors up (lag) while held, then let go.
    for (int i = 0; i < 500; ++i) {
        q.step(0.001, {pwm, pwm, pwm, pwm});
        q.mutable_state().pos_m = {0.0, 0.0, 1.0};
        q.mutable_state().vel_mps.setZero();
    }
    for (int i = 0; i < 1000; ++i) {
        q.step(0.001, {pwm, pwm, pwm, pwm});
    }
    EXPECT_NEAR(q.state().pos_m.z(), 1.0, 1e-3);
    EXPECT_NEAR(q.specific_force_body().z(), core::kGravityMps2, 1e-3);
}

TEST(BatteryCompensation, ACommandIsAForceOfUpTo012NewtonPerMotor) {
    // 45 540 / 65 535 * 0.12 N = 0.0834 N = 8.5 g: a quarter of the 34 g vehicle, so the PWM
    // that hovers it by (3.13).
    const auto hover = battery_compensated({45540.0, 45540.0, 45540.0, 45540.0});
    EXPECT_NEAR(hover[0], pwm_for_grams(34.0 / 4.0), 3.0);  // 45 540 is 8.5003 g
    EXPECT_NEAR(hover[3], 48660.0, 5.0);
    // Full command: 0.12 N = 12.23 g, 62 124 of PWM; a motor command is linear in force.
    const auto full = battery_compensated({65535.0, 20000.0, 6000.0, 0.0});
    EXPECT_NEAR(full[0], 62123.7, 1.0);
    EXPECT_NEAR(core::pwm_to_thrust_g(full[1]), 20000.0 / 65535.0 * 0.12 / 9.81 * 1000.0, 1e-6);
    // Below 0.0128 N (a command of 7 000) the motor is off.
    EXPECT_EQ(full[2], 0.0);
    EXPECT_EQ(full[3], 0.0);
}

TEST(Quadrotor, MotorsOffFallsAtGravityAndStopsOnTheFloor) {
    QuadrotorParams p;
    p.drag_ns_per_m = 0.0;
    Quadrotor q{p};
    q.mutable_state().pos_m = {0.0, 0.0, 1.0};
    int steps = 0;
    do {  // on_ground() describes the last step
        q.step(0.001, {0, 0, 0, 0});
        ++steps;
    } while (!q.on_ground() && steps < 2000);
    // z = 1 - g t^2 / 2 reaches 0 at t = sqrt(2 / g) = 0.4515 s.
    EXPECT_NEAR(steps * 0.001, std::sqrt(2.0 / core::kGravityMps2), 0.003);
    for (int i = 0; i < 100; ++i) {
        q.step(0.001, {0, 0, 0, 0});
        EXPECT_GE(q.state().pos_m.z(), 0.0);
    }
    EXPECT_EQ(q.state().vel_mps.norm(), 0.0);
    EXPECT_NEAR(q.specific_force_body().z(), core::kGravityMps2, 1e-9);
}

TEST(Quadrotor, DifferentialThrustTurnsTheRightWay) {
    const double h = pwm_for_grams(8.5);
    const auto rate_after = [h](std::array<double, 4> delta) {
        Quadrotor q{QuadrotorParams{}};
        q.mutable_state().pos_m = {0.0, 0.0, 1.0};
        for (int i = 0; i < 50; ++i) {
            q.step(0.001, {h + delta[0], h + delta[1], h + delta[2], h + delta[3]});
        }
        return q.state().rate_rps;
    };
    // Left motors (m3, m4) up: positive roll (left side up, about +x forward).
    EXPECT_GT(rate_after({0, 0, 2000, 2000}).x(), 0.0);
    // Rear motors (m2, m3) up: nose down, positive rotation about +y (left).
    EXPECT_GT(rate_after({0, 2000, 2000, 0}).y(), 0.0);
    // m1 and m3 up: their reaction torque yaws positive (about +z).
    EXPECT_GT(rate_after({2000, 0, 2000, 0}).z(), 0.0);
}

TEST(Quadrotor, UnbalanceShakesAtItsForceOverMass) {
    QuadrotorParams p;
    p.unbalance_mg_mm = {0.0, 374.0, 0.0, 0.0};
    Quadrotor q{p};
    q.mutable_state().pos_m = {0.0, 0.0, 1.0};
    const double pwm = pwm_for_grams(8.5);
    double peak = 0.0;
    for (int i = 0; i < 600; ++i) {
        q.step(0.001, {pwm, pwm, pwm, pwm});
        if (i > 300) {
            peak = std::max(peak,
                            std::hypot(q.specific_force_body().x(), q.specific_force_body().y()));
        }
    }
    // (4.12): m r w^2 / m_b with w^2 = f / k_f, f = 8.5 g.
    const double f = 8.5 * core::kGravityMps2 / 1000.0;
    const double expected = 374e-9 * (f / core::kThrustCoefficient) / core::kCrazyflieMassKg;
    EXPECT_NEAR(peak, expected, 0.02 * expected);
}

TEST(Imu, AtRestReadsGravityPlusBiasAndIsDeterministic) {
    ImuParams p;
    Imu a(p, 7);
    Imu b(p, 7);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i = 0; i < 20000; ++i) {
        a.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d::Zero());
        b.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d::Zero());
        sum += a.acc_mps2();
        ASSERT_EQ(a.acc_mps2(), b.acc_mps2());
    }
    const Eigen::Vector3d mean = sum / 20000.0;
    EXPECT_NEAR(mean.x(), p.acc_bias_mps2.x(), 0.01);
    EXPECT_NEAR(mean.z(), core::kGravityMps2 + p.acc_bias_mps2.z(), 0.01);
}

}  // namespace
}  // namespace cfguard::gateway::sim
