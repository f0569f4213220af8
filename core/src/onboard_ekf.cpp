// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/onboard_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cfguard/core/crazyflie_model.hpp"

namespace cfguard::core {

namespace {
// Reference §9.2 defaults.
constexpr double kInitialStdPosXy = 100.0;
constexpr double kInitialStdPosZ = 1.0;
constexpr double kInitialStdVel = 0.01;
constexpr double kInitialStdAtt = 0.01;
constexpr double kProcNoiseAccXy = 0.5;
constexpr double kProcNoiseAccZ = 1.0;
constexpr double kProcNoiseGyro = 0.1;
constexpr double kNoiseStepS = 0.001;  // process noise is added every 1 kHz iteration on board
constexpr double kMinCovariance = 1e-6;
constexpr double kMaxCovariance = 100.0;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
    return m;
}
}  // namespace

OnboardEkf::OnboardEkf(const Eigen::Vector3d& initial_pos_m, double initial_yaw_rad)
    : pos_(initial_pos_m), att_(Eigen::AngleAxisd(initial_yaw_rad, Eigen::Vector3d::UnitZ())) {
    Vector9 d;
    d << kInitialStdPosXy, kInitialStdPosXy, kInitialStdPosZ, kInitialStdVel, kInitialStdVel,
        kInitialStdVel, kInitialStdAtt, kInitialStdAtt, kInitialStdAtt;
    p_ = d.cwiseProduct(d).asDiagonal();
    clamp_covariance();
}

void OnboardEkf::predict(double dt, const Eigen::Vector3d& acc, const Eigen::Vector3d& gyro,
                         bool flying) {
    const Eigen::Matrix3d r = att_.toRotationMatrix();
    const Eigen::Vector3d g_body = r.transpose() * Eigen::Vector3d(0, 0, -kGravityMps2);
    const Eigen::Vector3d a = flying ? Eigen::Vector3d(0.0, 0.0, acc.z()) : acc;

    // Error-state Jacobian of p' = R v, v' = a - w x v + R^T g, attitude error in the body frame.
    Matrix9 f = Matrix9::Identity();
    f.block<3, 3>(0, 3) = r * dt;
    f.block<3, 3>(0, 6) = -r * skew(vel_body_) * dt;
    f.block<3, 3>(3, 3) = Eigen::Matrix3d::Identity() - skew(gyro) * dt;
    f.block<3, 3>(3, 6) = skew(g_body) * dt;
    f.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() - skew(gyro) * dt;

    // Nominal state.
    pos_ += r * vel_body_ * dt + 0.5 * r * (a + g_body) * dt * dt;
    vel_body_ += (a - gyro.cross(vel_body_) + g_body) * dt;
    const Eigen::Vector3d half = 0.5 * gyro * dt;
    att_ = (att_ * Eigen::Quaterniond(1.0, half.x(), half.y(), half.z())).normalized();

    p_ = f * p_ * f.transpose();
    // Process noise as the firmware adds it per 1 ms step, summed over dt.
    const double steps = dt / kNoiseStepS;
    const double axy = kProcNoiseAccXy * kNoiseStepS;
    const double az = kProcNoiseAccZ * kNoiseStepS;
    const double pxy = kProcNoiseAccXy * kNoiseStepS * kNoiseStepS;
    const double pz = kProcNoiseAccZ * kNoiseStepS * kNoiseStepS;
    const double att = kProcNoiseGyro * kNoiseStepS;
    Vector9 q;
    q << pxy * pxy, pxy * pxy, pz * pz, axy * axy, axy * axy, az * az, att * att, att * att,
        att * att;
    p_ += (q * steps).asDiagonal();
    p_ = 0.5 * (p_ + p_.transpose());
    clamp_covariance();
}

ScalarUpdate OnboardEkf::update(double innovation, const Vector9& h, double std_dev) {
    const double r = std_dev * std_dev;
    const Vector9 ph = p_ * h;
    const double s = h.dot(ph) + r;
    const Vector9 k = ph / s;
    const Vector9 dx = k * innovation;
    pos_ += dx.segment<3>(0);
    vel_body_ += dx.segment<3>(3);
    const Eigen::Vector3d half = 0.5 * dx.segment<3>(6);
    att_ = (att_ * Eigen::Quaterniond(1.0, half.x(), half.y(), half.z())).normalized();
    const Matrix9 ikh = Matrix9::Identity() - k * h.transpose();
    p_ = ikh * p_ * ikh.transpose() + k * r * k.transpose();  // Joseph form
    p_ = 0.5 * (p_ + p_.transpose());
    clamp_covariance();
    return {innovation, s};
}

void OnboardEkf::clamp_covariance() {
    for (int i = 0; i < 9; ++i) {
        p_(i, i) = std::clamp(p_(i, i), kMinCovariance, kMaxCovariance);
    }
}

Eigen::Vector3d euler_deg(const Eigen::Quaterniond& q) {
    const double roll = std::atan2(2.0 * (q.w() * q.x() + q.y() * q.z()),
                                   1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()));
    const double pitch = std::asin(std::clamp(2.0 * (q.w() * q.y() - q.z() * q.x()), -1.0, 1.0));
    const double yaw = std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()),
                                  1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
    return Eigen::Vector3d(roll, pitch, yaw) * (180.0 / std::numbers::pi);
}

Eigen::Vector3d logged_euler_deg(const Eigen::Quaterniond& q) {
    const Eigen::Vector3d e = euler_deg(q);
    return {e.x(), -e.y(), e.z()};
}

}  // namespace cfguard::core
