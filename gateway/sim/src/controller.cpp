// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cfguard::gateway::sim {

namespace {
constexpr double kRad2Deg = 180.0 / std::numbers::pi;
constexpr double kPositionHz = 100.0;
constexpr double kAttitudeHz = 500.0;
constexpr double kThrustBase = 36000.0;
constexpr double kThrustMin = 20000.0;
constexpr double kRollPitchMaxDeg = 20.0;
constexpr double kVelocityMax = 1.0 * 1.1;  // position-loop output limit per axis
constexpr double kNoLimit = 0.0;
constexpr double kGravity = 9.81;
constexpr double kAccCutoffHz = 1.3;  // thesis 4.3: the accelerometer low-pass
constexpr double kTickHz = 1000.0;

// A pid.c controller: P on the error, D on the measurement, clamped integral and output.
core::Pid firmware_pid(double kp, double ki, double kd, double i_limit, double output_limit,
                       double rate_hz) {
    return core::Pid(core::PidGains{kp, ki, kd, 0.0}, rate_hz,
                     core::PidOptions{i_limit, output_limit, true});
}

double wrap180(double deg) {
    deg = std::fmod(deg + 180.0, 360.0);
    return (deg < 0.0 ? deg + 360.0 : deg) - 180.0;
}
}  // namespace

std::array<double, 4> battery_compensated(const std::array<double, 4>& commands) {
    constexpr double kThrustMaxN = 0.12;       // per motor, reference §11.2
    constexpr double kThrustMinN = 0.0128176;  // below: motor off
    // (3.13) in grams: a p^2 + b p = f, so p = (sqrt(b^2 + 4 a f) - b) / (2 a).
    constexpr double a = 1.65e-9;
    constexpr double b = 9.44e-5;
    std::array<double, 4> pwm{};
    for (std::size_t i = 0; i < 4; ++i) {
        const double force_n = std::clamp(commands[i], 0.0, 65535.0) / 65535.0 * kThrustMaxN;
        if (force_n < kThrustMinN) {
            continue;
        }
        const double grams = force_n / core::kGravityMps2 * 1000.0;
        pwm[i] = std::min((std::sqrt(b * b + 4.0 * a * grams) - b) / (2.0 * a), 65535.0);
    }
    return pwm;
}

// Gains and integral limits: reference §11.1 (platform_defaults_cf2.h).
CascadedController::CascadedController()
    : pos_x_(firmware_pid(2.0, 0.0, 0.0, 5000.0, kVelocityMax, kPositionHz)),
      pos_y_(firmware_pid(2.0, 0.0, 0.0, 5000.0, kVelocityMax, kPositionHz)),
      pos_z_(firmware_pid(2.0, 0.5, 0.0, 5000.0, kVelocityMax, kPositionHz)),
      vel_x_(firmware_pid(25.0, 1.0, 0.0, 5000.0, kRollPitchMaxDeg * 1.1, kPositionHz)),
      vel_y_(firmware_pid(25.0, 1.0, 0.0, 5000.0, kRollPitchMaxDeg * 1.1, kPositionHz)),
      vel_z_(firmware_pid(25.0, 15.0, 0.0, 5000.0, 65535.0 / 2.0 / 1000.0, kPositionHz)),
      att_roll_(firmware_pid(6.0, 3.0, 0.0, 20.0, kNoLimit, kAttitudeHz)),
      att_pitch_(firmware_pid(6.0, 3.0, 0.0, 20.0, kNoLimit, kAttitudeHz)),
      att_yaw_(firmware_pid(6.0, 1.0, 0.35, 360.0, kNoLimit, kAttitudeHz)),
      rate_roll_(firmware_pid(250.0, 500.0, 2.5, 33.3, 32767.0, kAttitudeHz)),
      rate_pitch_(firmware_pid(250.0, 500.0, 2.5, 33.3, 32767.0, kAttitudeHz)),
      rate_yaw_(firmware_pid(120.0, 16.7, 0.0, 166.7, 32767.0, kAttitudeHz)),
      acc_x_(core::kAccelerationPidX, kPositionHz),
      acc_y_(core::kAccelerationPidY, kPositionHz),
      acc_z_(core::kAccelerationPidZ, kPositionHz),
      acc_lp_{core::Biquad(core::FilterKind::kLowPass, kAccCutoffHz, kTickHz),
              core::Biquad(core::FilterKind::kLowPass, kAccCutoffHz, kTickHz),
              core::Biquad(core::FilterKind::kLowPass, kAccCutoffHz, kTickHz)} {}

Eigen::Vector3d CascadedController::filtered_acceleration() const {
    return {acc_lp_[0].value(), acc_lp_[1].value(), acc_lp_[2].value()};
}

void CascadedController::reset() {
    for (core::Pid* p :
         {&pos_x_, &pos_y_, &pos_z_, &vel_x_, &vel_y_, &vel_z_, &att_roll_, &att_pitch_, &att_yaw_,
          &rate_roll_, &rate_pitch_, &rate_yaw_, &acc_x_, &acc_y_, &acc_z_}) {
        p->reset();
    }
    vel_sp_.setZero();
    att_sp_deg_.setZero();
    rate_sp_dps_.setZero();
    torque_cmd_.setZero();
    thrust_ = 0.0;
}

std::array<double, 4> CascadedController::update(const ControlSetpoint& sp, const RigidState& est,
                                                 const Eigen::Vector3d& gyro_dps,
                                                 const Eigen::Vector3d& acc_mps2) {
    using Mode = ControlSetpoint::Mode;
    const std::uint64_t tick = tick_++;
    // The accelerometer filter runs all the time, so that it is settled when a mode needs it.
    const Eigen::Vector3d acc_world =
        est.att.toRotationMatrix() * acc_mps2 - Eigen::Vector3d(0.0, 0.0, kGravity);
    for (int i = 0; i < 3; ++i) {
        acc_lp_[static_cast<std::size_t>(i)].update(acc_world[i]);
    }
    if (sp.motors_off) {
        reset();
        return {0.0, 0.0, 0.0, 0.0};
    }
    const std::array<int, 4> modes{static_cast<int>(sp.x), static_cast<int>(sp.y),
                                   static_cast<int>(sp.z), sp.z_raw ? 1 : 0};
    if (modes != modes_) {
        const bool z_enters_acceleration =
            sp.z == Mode::kAcceleration && !sp.z_raw &&
            (modes_[2] != static_cast<int>(Mode::kAcceleration) || modes_[3] != 0);
        const double thrust_before = thrust_;
        const auto on_velocity_loop = [](int z, int raw) {
            return raw == 0 &&
                   (z == static_cast<int>(Mode::kAbs) || z == static_cast<int>(Mode::kVelocity));
        };
        const bool keep_vz = sp.keep_thrust_integral && on_velocity_loop(modes_[2], modes_[3]) &&
                             on_velocity_loop(modes[2], modes[3]);
        const double vz_integral = vel_z_.integral();
        reset();
        if (keep_vz) {
            vel_z_.set_integral(vz_integral);
        }
        if (z_enters_acceleration) {
            // What held the vehicle up, counted vertically: level, it needs only that part.
            const Eigen::Vector3d body_z = est.att * Eigen::Vector3d::UnitZ();
            acc_z_base_ = thrust_before * std::clamp(body_z.z(), 0.5, 1.0);
        }
        modes_ = modes;
    }
    const Eigen::Vector3d att = euler_deg(est.att);
    if (tick % 10 == 0) {
        // Position loop -> velocity setpoint (world), velocity loop -> attitude and thrust.
        const auto outer = [](Mode m, core::Pid& pid, double pos_sp, double pos, double vel_sp) {
            return m == Mode::kAbs ? vel_sp + pid.update(pos_sp, pos) : vel_sp;
        };
        vel_sp_.x() = outer(sp.x, pos_x_, sp.pos_m.x(), est.pos_m.x(), sp.vel_mps.x());
        vel_sp_.y() = outer(sp.y, pos_y_, sp.pos_m.y(), est.pos_m.y(), sp.vel_mps.y());
        vel_sp_.z() = outer(sp.z, pos_z_, sp.pos_m.z(), est.pos_m.z(), sp.vel_mps.z());
        const double yaw = att.z() / kRad2Deg;
        const double c = std::cos(yaw);
        const double s = std::sin(yaw);
        // (2.3): velocity errors in the yaw frame.
        const double vx_b = c * est.vel_mps.x() + s * est.vel_mps.y();
        const double vy_b = -s * est.vel_mps.x() + c * est.vel_mps.y();
        const double vx_sp_b = c * vel_sp_.x() + s * vel_sp_.y();
        const double vy_sp_b = -s * vel_sp_.x() + c * vel_sp_.y();
        // Acceleration mode: targets and the filtered measurement in the yaw frame too.
        const Eigen::Vector3d a = filtered_acceleration();
        const double ax_b = c * a.x() + s * a.y();
        const double ay_b = -s * a.x() + c * a.y();
        const double ax_sp_b = c * sp.acc_mps2.x() + s * sp.acc_mps2.y();
        const double ay_sp_b = -s * sp.acc_mps2.x() + c * sp.acc_mps2.y();
        const auto feed_forward_deg = [](double acc) {
            return std::atan2(acc, kGravity) * kRad2Deg;
        };
        // Forward needs nose down (+pitch); left needs left side down (-roll).
        double pitch = sp.pitch_deg;
        if (sp.x == Mode::kAcceleration) {
            pitch = feed_forward_deg(ax_sp_b) + acc_x_.update(ax_sp_b, ax_b);
        } else if (sp.x != Mode::kDisable) {
            pitch = vel_x_.update(vx_sp_b, vx_b);
        }
        double roll = sp.roll_deg;
        if (sp.y == Mode::kAcceleration) {
            roll = -(feed_forward_deg(ay_sp_b) + acc_y_.update(ay_sp_b, ay_b));
        } else if (sp.y != Mode::kDisable) {
            roll = -vel_y_.update(vy_sp_b, vy_b);
        }
        att_sp_deg_.y() =
            sp.x == Mode::kDisable ? pitch : std::clamp(pitch, -kRollPitchMaxDeg, kRollPitchMaxDeg);
        att_sp_deg_.x() =
            sp.y == Mode::kDisable ? roll : std::clamp(roll, -kRollPitchMaxDeg, kRollPitchMaxDeg);
        att_sp_deg_.z() = sp.yaw_deg;
        if (sp.z_raw) {
            thrust_ = std::clamp(sp.raw_thrust, 0.0, 65535.0);
        } else if (sp.z == Mode::kAcceleration) {
            thrust_ = std::clamp(acc_z_.update(sp.acc_mps2.z(), a.z()) * 1000.0 + acc_z_base_,
                                 kThrustMin, 65535.0);
        } else {
            thrust_ = std::clamp(vel_z_.update(vel_sp_.z(), est.vel_mps.z()) * 1000.0 + kThrustBase,
                                 kThrustMin, 65535.0);
        }
    }
    if (tick % 2 == 0) {
        rate_sp_dps_.x() = att_roll_.update(att_sp_deg_.x(), att.x());
        rate_sp_dps_.y() = att_pitch_.update(att_sp_deg_.y(), att.y());
        // Yaw error wrapped to +-180 (reference §11.1).
        rate_sp_dps_.z() = att_yaw_.update(att.z() + wrap180(att_sp_deg_.z() - att.z()), att.z());
        torque_cmd_.x() = rate_roll_.update(rate_sp_dps_.x(), gyro_dps.x());
        torque_cmd_.y() = rate_pitch_.update(rate_sp_dps_.y(), gyro_dps.y());
        torque_cmd_.z() = rate_yaw_.update(rate_sp_dps_.z(), gyro_dps.z());
    }
    // Legacy mixer (reference §11.2) with r = u_roll / 2, p = -u_pitch / 2, y = u_yaw.
    const double r = torque_cmd_.x() / 2.0;
    const double p = -torque_cmd_.y() / 2.0;
    const double y = torque_cmd_.z();
    std::array<double, 4> m{thrust_ - r + p + y, thrust_ - r - p - y, thrust_ + r - p + y,
                            thrust_ + r + p - y};
    const double excess = *std::max_element(m.begin(), m.end()) - 65535.0;
    for (double& v : m) {
        v = std::clamp(excess > 0.0 ? v - excess : v, 0.0, 65535.0);
    }
    return m;
}

}  // namespace cfguard::gateway::sim
