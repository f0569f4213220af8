// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/complementary.hpp"

namespace cfguard::gateway::sim {

void ComplementaryFilter::update(const Eigen::Vector3d& gyro_rps, const Eigen::Vector3d& acc,
                                 double dt) {
    Eigen::Vector3d w = gyro_rps;
    const double norm = acc.norm();
    if (norm > 0.0) {
        // Estimated "up" in the body frame against the measured one: their cross product is
        // the rotation (small-angle) that would bring the estimate onto the measurement.
        const Eigen::Vector3d up_est = q_.conjugate() * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d error = (acc / norm).cross(up_est);
        if (gains_.two_ki > 0.0) {
            integral_ += gains_.two_ki * error * dt;
            w += integral_;
        }
        w += gains_.two_kp * error;
    }
    const Eigen::Vector3d half = 0.5 * w * dt;
    q_ = (q_ * Eigen::Quaterniond(1.0, half.x(), half.y(), half.z())).normalized();
}

}  // namespace cfguard::gateway::sim
