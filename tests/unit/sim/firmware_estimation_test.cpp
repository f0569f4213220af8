// SPDX-License-Identifier: Apache-2.0
// The simulated firmware's attitude and sensor details that the emergency strategies rest on:
// the complementary filter, the gyro bias found at rest, the bumpless thrust transfer of the
// override states and the floor's jolt in the accelerometer.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cfguard/sim/complementary.hpp"
#include "cfguard/sim/controller.hpp"
#include "cfguard/sim/imu.hpp"
#include "cfguard/sim/quadrotor.hpp"

namespace cfguard::gateway::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The specific force a body at rest reads when rolled by `roll` [rad] about x.
Eigen::Vector3d gravity_seen_rolled(double roll) {
    return Eigen::Vector3d(0.0, std::sin(roll), std::cos(roll)) * core::kGravityMps2;
}

TEST(ComplementaryFilter, ConvergesOntoAStaticTiltAtItsProportionalRate) {
    // Truth rolled 10 deg and still; the filter starts level. The error decays as
    // exp(-2Kp t) with 2Kp = 0.8 /s (small angles): after 1.25 s to 1/e, after 10 s to 0.03 %.
    ComplementaryFilter f;
    const double roll = 10.0 * kDeg;
    const auto roll_of = [&] { return euler_deg(f.attitude()).x() * kDeg; };
    for (int i = 0; i < 312; ++i) {  // 1.248 s at 250 Hz
        f.update(Eigen::Vector3d::Zero(), gravity_seen_rolled(roll), 0.004);
    }
    EXPECT_NEAR(roll - roll_of(), roll * std::exp(-1.0), 0.1 * roll * std::exp(-1.0));
    for (int i = 0; i < 2188; ++i) {
        f.update(Eigen::Vector3d::Zero(), gravity_seen_rolled(roll), 0.004);
    }
    EXPECT_NEAR(roll_of(), roll, 0.05 * kDeg);
}

TEST(ComplementaryFilter, YawIsTheGyrosAlone) {
    // Level and still to the accelerometer, turning at 0.5 rad/s for 2 s: 1 rad of yaw, which
    // the accelerometer cannot see or correct.
    ComplementaryFilter f;
    for (int i = 0; i < 500; ++i) {
        f.update(Eigen::Vector3d(0.0, 0.0, 0.5), gravity_seen_rolled(0.0), 0.004);
    }
    EXPECT_NEAR(euler_deg(f.attitude()).z() * kDeg, 1.0, 1e-6);
    EXPECT_NEAR(euler_deg(f.attitude()).x(), 0.0, 1e-9);
}

TEST(ComplementaryFilter, AGyroBiasLeavesABoundedTiltError) {
    // A 0.5 deg/s roll-rate bias on a level, still body. Proportional correction alone would
    // hold the error at b / 2Kp = 0.625 deg; the integral term only shrinks it.
    ComplementaryFilter f;
    const double bias = 0.5 * kDeg;
    double worst = 0.0;
    for (int i = 0; i < 250 * 60; ++i) {
        f.update(Eigen::Vector3d(bias, 0.0, 0.0), gravity_seen_rolled(0.0), 0.004);
        worst = std::max(worst, std::abs(euler_deg(f.attitude()).x()));
    }
    EXPECT_LT(worst, 0.625 * 1.01);
    EXPECT_GT(worst, 0.3);  // the bias does tilt it: the test would notice a filter that ignores
                            // the gyro
    // The integral has absorbed part of the bias (toward -b).
    EXPECT_LT(f.gyro_correction().x(), 0.0);
}

TEST(Imu, FindsTheGyroBiasAtRestAndSubtractsIt) {
    ImuParams p;
    p.gyro_bias_dps = {0.4, -0.2, 0.1};
    Imu imu(p, 3);
    for (int i = 0; i + 1 < p.gyro_bias_samples; ++i) {
        imu.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d::Zero(), true);
        EXPECT_FALSE(imu.gyro_bias_found());
        EXPECT_EQ(imu.gyro_dps(), Eigen::Vector3d::Zero());  // nothing until the bias is known
    }
    imu.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d::Zero(), true);
    ASSERT_TRUE(imu.gyro_bias_found());
    // 500 samples of 0.3 deg/s noise: the estimate is within 4 sigma = 0.054 deg/s.
    EXPECT_NEAR(imu.gyro_bias_estimate_dps().x(), 0.4, 0.054);
    EXPECT_NEAR(imu.gyro_bias_estimate_dps().y(), -0.2, 0.054);
    // Turning at 10 deg/s about z afterwards reads 10 deg/s, not 10.1.
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i = 0; i < 4000; ++i) {
        imu.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d(0.0, 0.0, 10.0 * kDeg));
        if (i >= 1000) {
            sum += imu.gyro_dps();
        }
    }
    const Eigen::Vector3d mean = sum / 3000.0;
    EXPECT_NEAR(mean.z(), 10.0, 0.054);
    EXPECT_NEAR(mean.x(), 0.0, 0.054);
}

TEST(Imu, NoRestMeansNoCalibration) {
    ImuParams p;
    Imu imu(p, 3);
    imu.sample({0.0, 0.0, core::kGravityMps2}, Eigen::Vector3d::Zero(), false);
    EXPECT_TRUE(imu.gyro_bias_found());
    EXPECT_EQ(imu.gyro_bias_estimate_dps(), Eigen::Vector3d::Zero());
}

// Two seconds in abs mode at the setpoint altitude while the estimate sinks at 0.1 m/s, so the
// vz integral holds 15 * 0.1 * 2 = 3 (x1000 PWM); then one tick in velocity mode.
double thrust_after_switch(bool keep) {
    CascadedController c;
    RigidState est;
    est.pos_m = {0.0, 0.0, 1.0};
    est.vel_mps = {0.0, 0.0, -0.1};
    ControlSetpoint abs;
    abs.pos_m = {0.0, 0.0, 1.0};
    const Eigen::Vector3d acc(0.0, 0.0, core::kGravityMps2);
    for (int i = 0; i < 2000; ++i) {
        c.update(abs, est, Eigen::Vector3d::Zero(), acc);
    }
    ControlSetpoint vel;
    vel.x = vel.y = vel.z = ControlSetpoint::Mode::kVelocity;
    vel.keep_thrust_integral = keep;
    return c.update(vel, est, Eigen::Vector3d::Zero(), acc)[0];
}

TEST(CascadedController, OverrideModeChangeKeepsTheThrustTheIntegralCarried) {
    // thrust = 36000 + 1000 (25 * 0.1 + 15 * I); I = 0.2 (0.1 m/s for 2 s) or 0.001 after a
    // re-initialisation (one 10 ms step of the new mode).
    EXPECT_NEAR(thrust_after_switch(true), 36000.0 + 1000.0 * (2.5 + 15.0 * 0.201), 20.0);
    EXPECT_NEAR(thrust_after_switch(false), 36000.0 + 1000.0 * (2.5 + 15.0 * 0.001), 20.0);
}

TEST(Quadrotor, TheFloorsJoltReachesTheAccelerometer) {
    // Motors off from 0.2 m: the floor stops v = sqrt(2 g h) = 1.98 m/s within one 1 ms step,
    // a specific force of v / dt on top of the free fall's zero.
    QuadrotorParams p;
    p.drag_ns_per_m = 0.0;
    Quadrotor q{p};
    q.mutable_state().pos_m = {0.0, 0.0, 0.2};
    double peak = 0.0;
    for (int i = 0; i < 400; ++i) {
        q.step(0.001, {0, 0, 0, 0});
        peak = std::max(peak, q.specific_force_body().z());
    }
    const double v = std::sqrt(2.0 * core::kGravityMps2 * 0.2);
    EXPECT_EQ(q.impacts(), 1u);
    EXPECT_NEAR(q.last_impact_mps(), v, 0.01);
    EXPECT_NEAR(peak, v / 0.001, 0.01 * v / 0.001);
}

}  // namespace
}  // namespace cfguard::gateway::sim
