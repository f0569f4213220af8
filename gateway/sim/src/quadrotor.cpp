// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/quadrotor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cfguard::gateway::sim {

namespace {
// Motor positions in the body frame, as multiples of arm / sqrt(2), and yaw-torque signs.
constexpr std::array<std::array<double, 2>, 4> kMotorXY{{{1, -1}, {-1, -1}, {-1, 1}, {1, 1}}};
constexpr std::array<double, 4> kYawSign{1.0, -1.0, 1.0, -1.0};
// Rotors spin in the direction that produces the reaction torque's opposite.
constexpr std::array<double, 4> kSpinSign{-1.0, 1.0, -1.0, 1.0};
}  // namespace

Eigen::Vector3d drag_force(const QuadrotorParams& p, const Eigen::Vector3d& vel_mps,
                           const Eigen::Matrix3d& body_to_world) {
    if (!p.drag_body_ns_per_m && p.quadratic_drag_ns2_per_m2.isZero() && p.wind_mps.isZero()) {
        return -p.drag_ns_per_m * vel_mps;  // the default, as it always was
    }
    const Eigen::Vector3d b = body_to_world.transpose() * (vel_mps - p.wind_mps);
    const Eigen::Vector3d linear =
        p.drag_body_ns_per_m.value_or(Eigen::Vector3d::Constant(p.drag_ns_per_m));
    const Eigen::Vector3d f = -linear.cwiseProduct(b) - p.quadratic_drag_ns2_per_m2.cwiseProduct(
                                                            b.cwiseAbs().cwiseProduct(b));
    return body_to_world * f;
}

Quadrotor::Quadrotor(const QuadrotorParams& params) : params_(params) {
    for (int i = 0; i < 4; ++i) {
        rotor_angle_[i] = 0.5 * std::numbers::pi * i;  // distinct, fixed starting phases
    }
}

void Quadrotor::step(double dt_s, const std::array<double, 4>& pwm_cmd) {
    const double alpha = dt_s / (params_.motor_tau_s + dt_s);
    const double lever = params_.arm_m / std::numbers::sqrt2;
    Eigen::Vector3d force_body = Eigen::Vector3d::Zero();
    Eigen::Vector3d torque = Eigen::Vector3d::Zero();
    for (int i = 0; i < 4; ++i) {
        const double target = failed_[i] ? 0.0 : std::clamp(pwm_cmd[i], 0.0, 65535.0);
        pwm_[i] += alpha * (target - pwm_[i]);
        const double f = core::pwm_to_thrust_n(pwm_[i]);
        const double x = kMotorXY[i][0] * lever;
        const double y = kMotorXY[i][1] * lever;
        force_body.z() += f;
        torque += Eigen::Vector3d(y * f, -x * f, kYawSign[i] * params_.thrust_to_torque_m * f);
        // (4.12): m r w^2 rotating in the propeller plane at w = sqrt(f / k_f).
        const double w = std::sqrt(std::max(f, 0.0) / core::kThrustCoefficient);
        rotor_angle_[i] =
            std::fmod(rotor_angle_[i] + kSpinSign[i] * w * dt_s, 2.0 * std::numbers::pi);
        const double fu = params_.unbalance_mg_mm[i] * 1e-9 * w * w;
        force_body.x() += fu * std::cos(rotor_angle_[i]);
        force_body.y() += fu * std::sin(rotor_angle_[i]);
    }

    const Eigen::Matrix3d r = s_.att.toRotationMatrix();
    const Eigen::Vector3d gravity(0.0, 0.0, -core::kGravityMps2);
    const Eigen::Vector3d drag = drag_force(params_, s_.vel_mps, r);
    Eigen::Vector3d accel = (r * force_body + drag) / params_.mass_kg + gravity;

    // The floor: resting on it, a net downward force is cancelled by the normal force.
    const bool touching = s_.pos_m.z() <= 0.0;
    if (touching && accel.z() <= 0.0 && s_.vel_mps.z() <= 0.0) {
        accel = Eigen::Vector3d::Zero();
        s_.vel_mps.setZero();
        s_.rate_rps.setZero();
        s_.pos_m.z() = 0.0;
        // Nearly level: it sits level, keeping its heading. Tilted more than 60 degrees it lies
        // on its side or back as it fell (what a tumble check sees).
        if (r(2, 2) > 0.5) {
            const Eigen::Vector3d fwd = r.col(0);
            const double yaw = std::atan2(fwd.y(), fwd.x());
            s_.att = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
        }
        on_ground_ = true;
        specific_force_ = s_.att.conjugate() * Eigen::Vector3d(0, 0, core::kGravityMps2);
        return;
    }
    on_ground_ = false;
    specific_force_ = r.transpose() * (accel - gravity);

    const Eigen::Vector3d& inertia = params_.inertia_kgm2;
    const Eigen::Vector3d iw = inertia.cwiseProduct(s_.rate_rps);
    const Eigen::Vector3d wdot = (torque - s_.rate_rps.cross(iw)).cwiseQuotient(inertia);  // (3.12)
    s_.rate_rps += wdot * dt_s;
    s_.vel_mps += accel * dt_s;  // (3.11)
    s_.pos_m += s_.vel_mps * dt_s;
    if (s_.pos_m.z() < 0.0) {
        const double impact = std::max(-s_.vel_mps.z(), 0.0);
        last_impact_mps_ = impact;
        impacts_ += impact > 0.0 ? 1 : 0;
        s_.pos_m.z() = 0.0;
        s_.vel_mps.z() = std::max(s_.vel_mps.z(), 0.0);
        // The floor stops the fall within this step: the accelerometer feels that force.
        specific_force_ += r.transpose() * Eigen::Vector3d(0.0, 0.0, impact / dt_s);
    }
    const Eigen::Vector3d half = 0.5 * s_.rate_rps * dt_s;
    const Eigen::Quaterniond dq(1.0, half.x(), half.y(), half.z());
    s_.att = (s_.att * dq).normalized();
}

}  // namespace cfguard::gateway::sim
