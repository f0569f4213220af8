// SPDX-License-Identifier: Apache-2.0
// The unbalance EKF on synthetic flights built from thesis (4.14)-(4.15): each propeller's
// unbalance force m r w^2 rotates at its own speed w = sqrt(f / k_f), the motors' thrusts vary
// as in manoeuvres, and the accelerometer adds noise, bias and slow manoeuvre accelerations.
#include "cfguard/core/unbalance_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numbers>
#include <random>

namespace cfguard::core {
namespace {

constexpr double kPi = std::numbers::pi;

// Inverse of (3.13): the PWM ratio that gives `force_n`.
double thrust_n_to_pwm(double force_n) {
    const double grams = force_n * 1000.0 / kGravityMps2;
    const double a = 1.65e-9;
    const double b = 9.44e-5;
    return (-b + std::sqrt(b * b + 4.0 * a * grams)) / (2.0 * a);
}

struct Flight {
    std::array<double, 4> mr_mg_mm{10.0, 10.0, 10.0, 10.0};  // a balanced set is not perfect
    double seconds = 60.0;
    double imu_hz = 1000.0;
    double noise_mps2 = 0.3;
    unsigned seed = 1;
};

UnbalanceEstimate fly(const Flight& fl, UnbalanceEkf& ekf) {
    std::mt19937_64 rng(fl.seed);
    std::normal_distribution<double> noise(0.0, fl.noise_mps2);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
    std::array<double, 4> angle{};
    std::array<double, 4> manoeuvre_phase{};
    for (int i = 0; i < 4; ++i) {
        angle[i] = phase(rng);
        manoeuvre_phase[i] = phase(rng);
    }
    const double hover_n = kCrazyflieMassKg * kGravityMps2 / 4.0;
    const double dt = 1.0 / fl.imu_hz;
    const auto steps = static_cast<int>(fl.seconds * fl.imu_hz);
    for (int k = 0; k < steps; ++k) {
        const double t = k * dt;
        std::array<double, 4> pwm{};
        double ax = 0.2 + 0.5 * std::sin(2.0 * kPi * 0.4 * t);  // bias + manoeuvre
        double ay = -0.1 + 0.4 * std::cos(2.0 * kPi * 0.3 * t);
        // Manoeuvres through the Crazyflie's legacy mixer (m1 = T - r + p + y,
        // m2 = T - r - p - y, m3 = T + r - p + y, m4 = T + r + p - y): collective, roll, pitch
        // and yaw commands at unrelated frequencies, as when tracking random points.
        const double thrust = 1.0 + 0.15 * std::sin(2.0 * kPi * 0.23 * t + manoeuvre_phase[0]);
        const double roll = 0.25 * std::sin(2.0 * kPi * 0.41 * t + manoeuvre_phase[1]);
        const double pitch = 0.25 * std::sin(2.0 * kPi * 0.53 * t + manoeuvre_phase[2]);
        const double yaw = 0.15 * std::sin(2.0 * kPi * 0.31 * t + manoeuvre_phase[3]);
        const std::array<double, 4> mix{thrust - roll + pitch + yaw, thrust - roll - pitch - yaw,
                                        thrust + roll - pitch + yaw, thrust + roll + pitch - yaw};
        for (int i = 0; i < 4; ++i) {
            const double f = hover_n * mix[i];
            const double w = std::sqrt(f / kThrustCoefficient);
            angle[i] += w * dt;
            const double force = fl.mr_mg_mm[i] * 1e-9 * w * w;  // m r w^2, (4.12)
            ax += force * std::cos(angle[i]) / kCrazyflieMassKg;
            ay += force * std::sin(angle[i]) / kCrazyflieMassKg;
            pwm[i] = thrust_n_to_pwm(f);
        }
        ekf.update(static_cast<std::int64_t>(std::llround(t * 1e6)),
                   {ax + noise(rng), ay + noise(rng), kGravityMps2 + noise(rng)}, pwm);
    }
    return ekf.estimate();
}

TEST(UnbalanceEkf, PwmToThrustInverseRoundTrips) {
    EXPECT_NEAR(pwm_to_thrust_n(thrust_n_to_pwm(0.0834)), 0.0834, 1e-12);
    // (3.13) at D = 40000: 1.65e-9 * 1.6e9 + 9.44e-5 * 4e4 = 2.64 + 3.776 = 6.416 g.
    EXPECT_NEAR(pwm_to_thrust_g(40000.0), 6.416, 1e-9);
}

class DamagedPropeller : public ::testing::TestWithParam<int> {};

TEST_P(DamagedPropeller, IsNamedAndItsUnbalanceEstimatedWithinAFactorOfThree) {
    const int damaged = GetParam();
    Flight fl;
    fl.seed = 100 + static_cast<unsigned>(damaged);
    const double truth = 17.0 * 22.0;  // a 17 mg tip mass at 22 mm: 374 mg mm
    fl.mr_mg_mm[damaged - 1] = truth;
    UnbalanceEkf ekf{UnbalanceConfig{}};
    const auto e = fly(fl, ekf);
    EXPECT_EQ(e.damaged, damaged) << e.unbalance_mg_mm[0] << " " << e.unbalance_mg_mm[1] << " "
                                  << e.unbalance_mg_mm[2] << " " << e.unbalance_mg_mm[3]
                                  << " noise " << e.noise_std_mps2 << " conf " << e.confidence;
    EXPECT_GT(e.confidence, 0.9);
    EXPECT_GT(e.unbalance_mg_mm[damaged - 1], truth / 3.0);
    EXPECT_LT(e.unbalance_mg_mm[damaged - 1], truth * 3.0);
    // The noise estimate is of the order of the injected 0.3 m/s^2.
    EXPECT_GT(e.noise_std_mps2, 0.1);
    EXPECT_LT(e.noise_std_mps2, 0.9);
}

INSTANTIATE_TEST_SUITE_P(EachPropeller, DamagedPropeller, ::testing::Values(1, 2, 3, 4));

TEST(UnbalanceEkf, FifteenMilligramTipIsFoundToo) {
    Flight fl;
    fl.mr_mg_mm[1] = 15.0 * 22.0;
    fl.seed = 7;
    UnbalanceEkf ekf{UnbalanceConfig{}};
    EXPECT_EQ(fly(fl, ekf).damaged, 2);
}

TEST(UnbalanceEkf, BalancedPropellersNameNone) {
    for (const unsigned seed : {1u, 2u, 3u}) {
        Flight fl;
        fl.seed = seed;
        UnbalanceEkf ekf{UnbalanceConfig{}};
        const auto e = fly(fl, ekf);
        EXPECT_EQ(e.damaged, 0) << "seed " << seed << ": " << e.unbalance_mg_mm[0] << " "
                                << e.unbalance_mg_mm[1] << " " << e.unbalance_mg_mm[2] << " "
                                << e.unbalance_mg_mm[3];
        for (const double u : e.unbalance_mg_mm) {
            EXPECT_LT(u, UnbalanceConfig{}.flag_mg_mm);
        }
    }
}

TEST(UnbalanceEkf, RunsAtItsOwnRateWhateverTheImuRate) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    Flight fl;
    fl.seconds = 2.0;
    fl.imu_hz = 1000.0;
    EXPECT_EQ(fly(fl, ekf).steps, 1000u);  // 2 s at 500 Hz
}

TEST(UnbalanceEkf, CovarianceStaysSymmetricPositiveAndNothingNonFiniteEscapes) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    const std::array<double, 4> f{0.08, 0.09, 0.07, 0.085};
    for (int k = 0; k < 20000; ++k) {
        // Wild measurements: huge, zero, and non-finite ones in between.
        const double y = (k % 3 == 0) ? 1e12 : (k % 3 == 1 ? 0.0 : 5.0);
        ekf.step(y, f);
        if (k % 1000 == 0) {
            ekf.step(std::numeric_limits<double>::quiet_NaN(), f);
        }
    }
    const auto& p = ekf.covariance();
    EXPECT_TRUE(p.allFinite());
    EXPECT_TRUE(ekf.state().allFinite());
    EXPECT_NEAR((p - p.transpose()).cwiseAbs().maxCoeff(), 0.0, 1e-15);
    const Eigen::SelfAdjointEigenSolver<UnbalanceEkf::Matrix> eig(p);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    EXPECT_EQ(ekf.skipped(), 20u);
    const auto e = ekf.estimate();
    for (const double u : e.unbalance_mg_mm) {
        EXPECT_TRUE(std::isfinite(u));
    }
    EXPECT_TRUE(std::isfinite(e.confidence));
}

}  // namespace
}  // namespace cfguard::core
