// SPDX-License-Identifier: Apache-2.0
// Synthetic IMU flights for the unbalance estimator, built from thesis (4.12)-(4.15) and not
// from the estimator: each propeller's unbalance force m r w^2 rotates at its own speed
// w = sqrt(f / k_f); the motors' thrusts vary through the Crazyflie's legacy mixer as in
// manoeuvres; the accelerometer adds white noise, a bias and slow manoeuvre accelerations.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

#include "cfguard/core/crazyflie_model.hpp"

namespace cfguard::testing {

/// Inverse of (3.13): the PWM ratio that gives `force_n`.
inline double thrust_n_to_pwm(double force_n) {
    const double grams = force_n * 1000.0 / core::kGravityMps2;
    const double a = 1.65e-9;
    const double b = 9.44e-5;
    return (-b + std::sqrt(b * b + 4.0 * a * grams)) / (2.0 * a);
}

struct SyntheticFlight {
    std::array<double, 4> mr_mg_mm{10.0, 10.0, 10.0, 10.0};  // a balanced set is not perfect
    double seconds = 60.0;
    double imu_hz = 1000.0;
    double noise_mps2 = 0.3;
    unsigned seed = 1;
};

struct ImuSample {
    std::int64_t t_us;
    std::array<double, 3> acc_mps2;
    std::array<double, 4> pwm;
};

/// Calls `sink(const ImuSample&)` for every sample of the flight.
template <typename Sink>
void generate_flight(const SyntheticFlight& fl, Sink&& sink) {
    constexpr double kPi = std::numbers::pi;
    std::mt19937_64 rng(fl.seed);
    std::normal_distribution<double> noise(0.0, fl.noise_mps2);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
    std::array<double, 4> angle{};
    std::array<double, 4> manoeuvre_phase{};
    for (int i = 0; i < 4; ++i) {
        angle[i] = phase(rng);
        manoeuvre_phase[i] = phase(rng);
    }
    const double hover_n = core::kCrazyflieMassKg * core::kGravityMps2 / 4.0;
    const double dt = 1.0 / fl.imu_hz;
    const auto steps = static_cast<std::int64_t>(fl.seconds * fl.imu_hz);
    for (std::int64_t k = 0; k < steps; ++k) {
        const double t = static_cast<double>(k) * dt;
        double ax = 0.2 + 0.5 * std::sin(2.0 * kPi * 0.4 * t);  // bias + manoeuvre
        double ay = -0.1 + 0.4 * std::cos(2.0 * kPi * 0.3 * t);
        // Legacy mixer (m1 = T - r + p + y, m2 = T - r - p - y, m3 = T + r - p + y,
        // m4 = T + r + p - y) with collective, roll, pitch and yaw at unrelated frequencies.
        // Peaks stay within 1.5x hover thrust: (3.13) reaches only ~1.56x at PWM 65535.
        const double thrust = 1.0 + 0.1 * std::sin(2.0 * kPi * 0.23 * t + manoeuvre_phase[0]);
        const double roll = 0.15 * std::sin(2.0 * kPi * 0.41 * t + manoeuvre_phase[1]);
        const double pitch = 0.15 * std::sin(2.0 * kPi * 0.53 * t + manoeuvre_phase[2]);
        const double yaw = 0.1 * std::sin(2.0 * kPi * 0.31 * t + manoeuvre_phase[3]);
        const std::array<double, 4> mix{thrust - roll + pitch + yaw, thrust - roll - pitch - yaw,
                                        thrust + roll - pitch + yaw, thrust + roll + pitch - yaw};
        ImuSample s{};
        for (int i = 0; i < 4; ++i) {
            const double f = hover_n * mix[i];
            const double w = std::sqrt(f / core::kThrustCoefficient);
            angle[i] += w * dt;
            const double force = fl.mr_mg_mm[i] * 1e-9 * w * w;  // m r w^2, (4.12)
            ax += force * std::cos(angle[i]) / core::kCrazyflieMassKg;
            ay += force * std::sin(angle[i]) / core::kCrazyflieMassKg;
            s.pwm[i] = thrust_n_to_pwm(f);
        }
        s.t_us = static_cast<std::int64_t>(std::llround(t * 1e6));
        s.acc_mps2 = {ax + noise(rng), ay + noise(rng), core::kGravityMps2 + noise(rng)};
        sink(s);
    }
}

}  // namespace cfguard::testing
