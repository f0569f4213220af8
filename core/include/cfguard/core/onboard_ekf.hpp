// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cfguard::core {

/// What one scalar update did: innovation eps, its variance s = H P H' + R.
struct ScalarUpdate {
    double innovation;
    double variance;
};

/// The on-board 9-state error-state EKF of thesis 2.7 (after Mueller et al.; reference §9):
/// position (world), velocity (body) and an attitude error about a nominal quaternion. Predict
/// at 100 Hz on the averaged IMU: in flight only the body-z accelerometer drives the velocity
/// (thrust acts along z), on the ground the whole vector. Process noise per reference §9.2
/// (acceleration 0.5 xy / 1.0 z, gyro 0.1 rad/s, added as at 1 kHz). Scalar updates in Joseph
/// form with symmetry enforced; corrections are folded into the nominal state at once; the
/// covariance diagonal is clamped to [1e-6, 100] (reference §9.1). Not thread safe.
class OnboardEkf {
public:
    using Vector9 = Eigen::Matrix<double, 9, 1>;
    using Matrix9 = Eigen::Matrix<double, 9, 9>;

    explicit OnboardEkf(const Eigen::Vector3d& initial_pos_m, double initial_yaw_rad = 0.0);

    /// Propagates dt_s with the mean body specific force [m/s^2] and rate [rad/s].
    void predict(double dt_s, const Eigen::Vector3d& acc_mps2, const Eigen::Vector3d& gyro_rps,
                 bool flying);
    /// Scalar update y = h(x) + v with Jacobian h (row, 9) and noise std; returns eps and s.
    ScalarUpdate update(double innovation, const Vector9& h, double std_dev);

    [[nodiscard]] const Eigen::Vector3d& position() const { return pos_; }
    [[nodiscard]] Eigen::Vector3d velocity_world() const { return att_ * vel_body_; }
    [[nodiscard]] const Eigen::Vector3d& velocity_body() const { return vel_body_; }
    [[nodiscard]] const Eigen::Quaterniond& attitude() const { return att_; }
    [[nodiscard]] const Matrix9& covariance() const { return p_; }

private:
    void clamp_covariance();

    Eigen::Vector3d pos_;
    Eigen::Vector3d vel_body_ = Eigen::Vector3d::Zero();
    Eigen::Quaterniond att_;
    Matrix9 p_;
};

/// Roll, pitch, yaw [deg] of a body->world quaternion (ZYX; pitch positive nose down).
Eigen::Vector3d euler_deg(const Eigen::Quaterniond& q);
/// The same as the firmware logs stateEstimate.roll/pitch/yaw (pitch with its legacy sign,
/// reference §10.4).
Eigen::Vector3d logged_euler_deg(const Eigen::Quaterniond& q);

}  // namespace cfguard::core
