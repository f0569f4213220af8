// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>

#include "cfguard/core/biquad.hpp"
#include "cfguard/core/onboard_ekf.hpp"
#include "cfguard/core/pid.hpp"
#include "cfguard/sim/quadrotor.hpp"

namespace cfguard::gateway::sim {

/// What the controller tracks, per axis as the firmware's setpoint modes (thesis 2.4, Fig. 2.4):
/// x, y and z in position (abs, with velocity feed-forward), velocity, or disabled; with x/y
/// disabled, roll and pitch are absolute angles; z may instead be a raw thrust. The thesis'
/// acceleration strategy (4.3) adds an acceleration mode per axis, tracked on the accelerometer.
struct ControlSetpoint {
    enum class Mode { kAbs, kVelocity, kDisable, kAcceleration };
    Mode x = Mode::kAbs;
    Mode y = Mode::kAbs;
    Mode z = Mode::kAbs;
    bool z_raw = false;  // z is a raw thrust (PWM ratio) instead
    double raw_thrust = 0.0;
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();   // target (velocity) or feed-forward (abs)
    Eigen::Vector3d acc_mps2 = Eigen::Vector3d::Zero();  // world-frame target (acceleration)
    double roll_deg = 0.0;                               // with y disabled
    double pitch_deg = 0.0;                              // with x disabled (positive nose down)
    double yaw_deg = 0.0;
    /// Yaw in rate mode instead [deg/s]: the simulator integrates it into yaw_deg (a CRTP
    /// commander's yawrate; the firmware moves its yaw target the same way).
    std::optional<double> yaw_rate_dps;
    bool motors_off = false;  // thrust 0 resets every PID (reference §11.1)
    /// Bumpless transfer of the extended firmware's override states: a mode change keeps the
    /// vz integral while z stays on the velocity loop (abs or velocity), so the thrust that
    /// held the vehicle is not lost with the re-initialisation.
    bool keep_thrust_integral = false;
    /// Roll and pitch are held on the complementary filter's attitude instead of the EKF's
    /// (thesis 4.3: the roll/pitch-hold phases switch estimator); set by the supervisor.
    bool on_complementary = false;
};

/// The Crazyflie's cascaded PID controller with its default CF2.1 gains and rates (reference
/// §8, §11.1): position and velocity at 100 Hz, attitude and rate at 500 Hz, thrust =
/// vz PID * 1000 + base 36000 (minimum 20000), roll/pitch limited to 20 deg, and the legacy
/// mixer with its cap. Angles in degrees as on board. Internally the body frame is
/// right-handed (x forward, y left, z up), so the legacy mixer's pitch is -u_pitch / 2.
/// A change of any axis mode re-initialises every PID, as on board (HEAD's
/// setpointModeChanged), except the vz integral when the setpoint asks for a bumpless
/// transfer. Call update() at 1 kHz.
///
/// Acceleration mode (thesis 4.3, Fig. 4.10, Table 5.2): the accelerometer's specific force,
/// rotated to the world frame with the estimated attitude plus gravity, low-passed at 1.3 Hz
/// (2.5) at 1 kHz, is tracked by the Table 5.2 PIDs at 100 Hz. x/y: the PID output is the tilt
/// [deg] on top of the feed-forward tilt atan(a/g) that gives the wanted acceleration; z: the
/// output is thrust in units of 1000 PWM on top of a base, the vertical share of the thrust
/// that held the vehicle when z entered the mode (the thesis' "feed-forward as in the velocity
/// controller"; the firmware's fixed 36000 is far below this vehicle's hover). The
/// thesis does not state the units of its gains; these are our reading.
/// Not thread safe.
class CascadedController {
public:
    CascadedController();

    /// One 1 kHz tick: returns the four motor PWM commands. acc_mps2 is the accelerometer
    /// (specific force, body frame) as the firmware's sensor task delivers it.
    std::array<double, 4> update(const ControlSetpoint& sp, const RigidState& estimate,
                                 const Eigen::Vector3d& gyro_dps, const Eigen::Vector3d& acc_mps2);
    void reset();

    /// The collective thrust of the last update, before the mixer (PWM ratio): what the
    /// firmware logs as stabilizer.thrust.
    [[nodiscard]] double thrust() const { return thrust_; }
    /// The 1.3 Hz low-passed world-frame acceleration the acceleration mode tracks.
    [[nodiscard]] Eigen::Vector3d filtered_acceleration() const;

private:
    std::uint64_t tick_ = 0;
    // The firmware's pid.c form: core::Pid with the derivative on the measurement and limits.
    core::Pid pos_x_, pos_y_, pos_z_;
    core::Pid vel_x_, vel_y_, vel_z_;
    core::Pid att_roll_, att_pitch_, att_yaw_;
    core::Pid rate_roll_, rate_pitch_, rate_yaw_;
    core::Pid acc_x_, acc_y_, acc_z_;
    std::array<core::Biquad, 3> acc_lp_;
    double acc_z_base_ = 0.0;  // thrust when z entered acceleration mode
    Eigen::Vector3d vel_sp_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d att_sp_deg_ = Eigen::Vector3d::Zero();  // roll, pitch, yaw
    Eigen::Vector3d rate_sp_dps_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d torque_cmd_ = Eigen::Vector3d::Zero();
    double thrust_ = 0.0;
    std::array<int, 4> modes_{-1, -1, -1, -1};  // x, y, z, raw of the last update
};

/// The firmware's battery compensation (reference §11.2, CONFIG_ENABLE_THRUST_BAT_COMPENSATED,
/// on by default): a motor command is a force, command / 65535 * 0.12 N, below 0.0128 N none;
/// the motor gets the PWM that gives that force, here by inverting (3.13) (this vehicle's
/// motors have no battery voltage of their own). So the 34 g vehicle hovers at a command of
/// 45 540, as a real one does, and thrust is linear in the command.
std::array<double, 4> battery_compensated(const std::array<double, 4>& commands);

using core::euler_deg;
using core::logged_euler_deg;

}  // namespace cfguard::gateway::sim
