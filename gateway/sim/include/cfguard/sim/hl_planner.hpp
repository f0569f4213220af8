// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <optional>

namespace cfguard::gateway::sim {

/// Where the high-level commander wants the vehicle: position, velocity (feed-forward) and yaw.
struct HlGoal {
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();
    double yaw_deg = 0.0;
};

/// The high-level commander's planner (reference §6.4): takeoff, land and go-to each plan a
/// 7th-order "no jerk" polynomial, at rest at both ends (zero velocity, acceleration and jerk),
/// from the current goal, or from where the vehicle is when the planner is idle. Its states:
/// idle (no goal: the commander submits a null setpoint, motors off), flying, landing (idle
/// again when the landing trajectory ends). Times in seconds of vehicle time.
class HlPlanner {
public:
    enum class State { kIdle, kFlying, kLanding };

    /// Refused (false) unless idle, as the firmware's planner.
    bool takeoff(const HlGoal& from, double height_m, double yaw_deg, double duration_s,
                 double t_s);
    /// Refused when idle or already landing; lands at the current x, y.
    bool land(const HlGoal& from, double height_m, double yaw_deg, double duration_s, double t_s);
    /// Allowed from idle (then flying); refused while landing (this simulator's choice: a
    /// landing is not redirected).
    bool go_to(const HlGoal& from, const Eigen::Vector3d& target_m, double yaw_deg,
               double duration_s, double t_s);
    /// STOP, and what a CRTP setpoint does to the planner: idle at once.
    void stop() { state_ = State::kIdle; }

    /// The goal at t_s, nullopt when idle. A landing whose trajectory has ended turns idle here.
    std::optional<HlGoal> goal(double t_s);
    [[nodiscard]] State state() const { return state_; }

    /// The rest-to-rest polynomial: s(0) = 0, s(1) = 1, its first three derivatives 0 at both
    /// ends. s_dot is ds/dtau.
    static double smooth_step(double tau);
    static double smooth_step_rate(double tau);

private:
    void plan(const HlGoal& from, const Eigen::Vector3d& to, double yaw_deg, double duration_s,
              double t_s);

    State state_ = State::kIdle;
    Eigen::Vector3d from_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d to_ = Eigen::Vector3d::Zero();
    double yaw_from_deg_ = 0.0;
    double yaw_to_deg_ = 0.0;
    double start_s_ = 0.0;
    double duration_s_ = 1.0;
};

}  // namespace cfguard::gateway::sim
