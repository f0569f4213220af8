// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <random>

#include "cfguard/core/biquad.hpp"

namespace cfguard::gateway::sim {

struct ImuParams {
    double rate_hz = 1000.0;      // IMU read rate (reference §8)
    double acc_noise_mps2 = 0.2;  // white noise per axis before the low-pass
    double gyro_noise_dps = 0.3;
    Eigen::Vector3d acc_bias_mps2{0.05, -0.03, 0.02};
    Eigen::Vector3d gyro_bias_dps{0.2, -0.1, 0.05};
    double acc_lowpass_hz = 30.0;  // firmware software LPF (reference §8)
    double gyro_lowpass_hz = 80.0;
    int gyro_bias_samples = 500;  // at rest, averaged into the bias the firmware subtracts
};

/// BMI088-like IMU: the true specific force and body rates plus bias and Gaussian noise,
/// through the firmware's second-order low-passes (accelerometer 30 Hz, gyro 80 Hz). Outputs
/// m/s^2 and deg/s in the body frame. Like the firmware's sensor task, it measures the gyro
/// bias while the vehicle is at rest (the mean of the first gyro_bias_samples samples taken
/// with `at_rest`, or of those it had when the rest ended) and subtracts it from then on;
/// until then the gyro reads 0. gyro_bias_samples 0: no calibration.
/// Deterministic for a given seed. Not thread safe.
class Imu {
public:
    Imu(const ImuParams& params, std::uint64_t seed);

    void sample(const Eigen::Vector3d& specific_force_mps2, const Eigen::Vector3d& rate_rps,
                bool at_rest = false);
    [[nodiscard]] bool gyro_bias_found() const { return bias_found_; }
    /// The bias being subtracted [deg/s] (zero until found).
    [[nodiscard]] Eigen::Vector3d gyro_bias_estimate_dps() const;

    [[nodiscard]] const Eigen::Vector3d& acc_mps2() const { return acc_; }
    /// The accelerometer before the 30 Hz low-pass (bias and noise included): what cfguard's
    /// IMU stream carries, since the unbalance estimator needs the rotor-rate band.
    [[nodiscard]] const Eigen::Vector3d& acc_raw_mps2() const { return acc_raw_; }
    [[nodiscard]] const Eigen::Vector3d& gyro_dps() const { return gyro_; }

private:
    ImuParams params_;
    std::mt19937_64 rng_;
    std::normal_distribution<double> unit_{0.0, 1.0};
    std::array<core::Biquad, 3> acc_lp_;
    std::array<core::Biquad, 3> gyro_lp_;
    Eigen::Vector3d acc_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_raw_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyro_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_sum_ = Eigen::Vector3d::Zero();
    int bias_count_ = 0;
    bool bias_found_ = false;
};

}  // namespace cfguard::gateway::sim
