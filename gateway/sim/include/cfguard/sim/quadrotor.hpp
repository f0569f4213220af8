// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>

#include "cfguard/core/crazyflie_model.hpp"

namespace cfguard::gateway::sim {

/// Physical constants of the simulated Crazyflie 2.1. Frames: world ENU (z up); body x forward,
/// y left, z up. Motors in X configuration: m1 front-right, m2 rear-right, m3 rear-left,
/// m4 front-left (reference §11.2); m1 and m3 react with +z torque.
struct QuadrotorParams {
    double mass_kg = core::kCrazyflieMassKg;                     // Table 3.1
    Eigen::Vector3d inertia_kgm2{1.395e-5, 1.436e-5, 2.173e-5};  // measured CF2 (Förster 2015)
    double arm_m = 0.046;                     // centre to motor (reference §11.2)
    double thrust_to_torque_m = 0.0069929;    // yaw reaction torque per newton (reference §11.2)
    double motor_tau_s = 0.02;                // first-order motor lag
    double drag_ns_per_m = 0.007;             // linear drag [N per m/s], the same on every axis
    std::array<double, 4> unbalance_mg_mm{};  // m*r of each propeller, (4.12)
    // What the drag observer and the detectors assume, varied (scenario `physics`):
    std::optional<Eigen::Vector3d> drag_body_ns_per_m;  // [N per m/s] per body axis
    Eigen::Vector3d quadratic_drag_ns2_per_m2 = Eigen::Vector3d::Zero();  // per body axis
    Eigen::Vector3d wind_mps = Eigen::Vector3d::Zero();  // steady, world frame: drag on airspeed
};

/// The aerodynamic drag on the vehicle in the world frame [N]: -d v with the isotropic default;
/// with per-axis, quadratic or wind terms, on the body-frame airspeed b = R'(v - wind):
/// R (-d_body * b - q * |b| * b).
Eigen::Vector3d drag_force(const QuadrotorParams& p, const Eigen::Vector3d& vel_mps,
                           const Eigen::Matrix3d& body_to_world);

/// True state.
struct RigidState {
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();
    Eigen::Quaterniond att = Eigen::Quaterniond::Identity();  // body -> world
    Eigen::Vector3d rate_rps = Eigen::Vector3d::Zero();       // body frame
};

/// Rigid-body 6-DoF dynamics of thesis (3.10)-(3.12) with per-motor thrust from PWM by (3.13)
/// behind a first-order lag, yaw reaction torque, linear drag, the rotating unbalance force of
/// (4.12) at each propeller's speed w = sqrt(f / k_f), and a floor at z = 0 that the vehicle
/// rests on (no bounce, no penetration). Fixed-step semi-implicit Euler. Not thread safe.
class Quadrotor {
public:
    explicit Quadrotor(const QuadrotorParams& params);

    /// Advances dt_s with commanded PWM ratios (0..65535).
    void step(double dt_s, const std::array<double, 4>& pwm_cmd);

    [[nodiscard]] const RigidState& state() const { return s_; }
    RigidState& mutable_state() { return s_; }
    /// The motors' actual PWM after the lag.
    [[nodiscard]] const std::array<double, 4>& pwm() const { return pwm_; }
    /// Specific force in the body frame [m/s^2]: what an ideal accelerometer reads (9.81 up
    /// at rest). A step that hits the floor adds the floor's impulse, spread over that step.
    [[nodiscard]] const Eigen::Vector3d& specific_force_body() const { return specific_force_; }
    /// Whether the last step ended resting on the floor (true before the first step).
    [[nodiscard]] bool on_ground() const { return on_ground_; }
    /// Downward speed [m/s] at the most recent contact with the floor (0 before any).
    [[nodiscard]] double last_impact_mps() const { return last_impact_mps_; }
    /// How many times the vehicle has hit the floor moving down (every touchdown, bounces too).
    [[nodiscard]] std::uint64_t impacts() const { return impacts_; }
    void set_unbalance(int propeller, double mg_mm) { params_.unbalance_mg_mm[propeller] = mg_mm; }
    void set_motor_failed(int propeller, bool failed) { failed_[propeller] = failed; }

private:
    QuadrotorParams params_;
    RigidState s_;
    std::array<double, 4> pwm_{};
    std::array<double, 4> rotor_angle_{};
    std::array<bool, 4> failed_{};
    Eigen::Vector3d specific_force_{0.0, 0.0, core::kGravityMps2};
    bool on_ground_ = true;
    double last_impact_mps_ = 0.0;
    std::uint64_t impacts_ = 0;
};

}  // namespace cfguard::gateway::sim
