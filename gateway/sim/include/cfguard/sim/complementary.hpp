// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cfguard::gateway::sim {

/// The firmware's complementary attitude filter (thesis 2.6; the Mahony form of its
/// sensfusion6 with the default gains 2Kp = 0.8, 2Ki = 0.002): the gyro is integrated, and the
/// angle between the measured specific force and the estimated "up" turns the estimate toward
/// the accelerometer, proportionally and through a slowly integrated gyro correction. There is
/// no magnetometer, so yaw is the gyro's alone. In flight the accelerometer of a quadrotor
/// reads thrust plus drag rather than gravity, so "level" for this filter is "specific force
/// along body z": what a roll/pitch hold on it does to a moving vehicle is part of the model.
/// Not thread safe.
class ComplementaryFilter {
public:
    struct Gains {
        double two_kp = 2.0 * 0.4;
        double two_ki = 2.0 * 0.001;
    };
    ComplementaryFilter() = default;
    explicit ComplementaryFilter(const Gains& gains) : gains_(gains) {}

    /// One step: gyro [rad/s] and accelerometer (any unit; only its direction counts), body
    /// frame. dt > 0.
    void update(const Eigen::Vector3d& gyro_rps, const Eigen::Vector3d& acc, double dt);

    /// Body -> world attitude.
    [[nodiscard]] const Eigen::Quaterniond& attitude() const { return q_; }
    /// The accumulated gyro correction [rad/s] (the integral term).
    [[nodiscard]] const Eigen::Vector3d& gyro_correction() const { return integral_; }

private:
    Gains gains_;
    Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
    Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
};

}  // namespace cfguard::gateway::sim
