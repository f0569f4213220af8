// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "cfguard/core/pid.hpp"
#include "cfguard/sim/quadrotor.hpp"

namespace cfguard::gateway::sim {

/// What the controller tracks, per axis as the firmware's setpoint modes (thesis 2.4, Fig. 2.4):
/// x, y and z in position (abs, with velocity feed-forward), velocity, or disabled; with x/y
/// disabled, roll and pitch are absolute angles; z may instead be a raw thrust.
struct ControlSetpoint {
    enum class Mode { kAbs, kVelocity, kDisable };
    Mode x = Mode::kAbs;
    Mode y = Mode::kAbs;
    Mode z = Mode::kAbs;
    bool z_raw = false;  // z is a raw thrust (PWM ratio) instead
    double raw_thrust = 0.0;
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();  // target (velocity) or feed-forward (abs)
    double roll_deg = 0.0;                              // with y disabled
    double pitch_deg = 0.0;                             // with x disabled (positive nose down)
    double yaw_deg = 0.0;
    bool motors_off = false;  // thrust 0 resets every PID (reference §11.1)
};

/// The Crazyflie's cascaded PID controller with its default CF2.1 gains and rates (reference
/// §8, §11.1): position and velocity at 100 Hz, attitude and rate at 500 Hz, thrust =
/// vz PID * 1000 + base 36000 (minimum 20000), roll/pitch limited to 20 deg, and the legacy
/// mixer with its cap. Angles in degrees as on board. Internally the body frame is
/// right-handed (x forward, y left, z up), so the legacy mixer's pitch is -u_pitch / 2.
/// A change of any axis mode re-initialises every PID, as on board. Call update() at 1 kHz.
/// Not thread safe.
class CascadedController {
public:
    CascadedController();

    /// One 1 kHz tick: returns the four motor PWM commands.
    std::array<double, 4> update(const ControlSetpoint& sp, const RigidState& estimate,
                                 const Eigen::Vector3d& gyro_dps);
    void reset();

private:
    std::uint64_t tick_ = 0;
    // The firmware's pid.c form: core::Pid with the derivative on the measurement and limits.
    core::Pid pos_x_, pos_y_, pos_z_;
    core::Pid vel_x_, vel_y_, vel_z_;
    core::Pid att_roll_, att_pitch_, att_yaw_;
    core::Pid rate_roll_, rate_pitch_, rate_yaw_;
    Eigen::Vector3d vel_sp_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d att_sp_deg_ = Eigen::Vector3d::Zero();  // roll, pitch, yaw
    Eigen::Vector3d rate_sp_dps_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d torque_cmd_ = Eigen::Vector3d::Zero();
    double thrust_ = 0.0;
    std::array<int, 4> modes_{-1, -1, -1, -1};  // x, y, z, raw of the last update
};

/// Roll, pitch, yaw [deg] of a body->world quaternion (ZYX; pitch positive nose down).
Eigen::Vector3d euler_deg(const Eigen::Quaterniond& q);

}  // namespace cfguard::gateway::sim
