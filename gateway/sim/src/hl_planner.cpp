// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/hl_planner.hpp"

#include <algorithm>
#include <cmath>

namespace cfguard::gateway::sim {

namespace {
bool usable(double duration_s) { return std::isfinite(duration_s) && duration_s > 0.0; }

/// Yaw change the short way round, in degrees.
double wrapped(double deg) { return std::remainder(deg, 360.0); }
}  // namespace

double HlPlanner::smooth_step(double tau) {
    const double t = std::clamp(tau, 0.0, 1.0);
    const double t4 = t * t * t * t;
    return t4 * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)));
}

double HlPlanner::smooth_step_rate(double tau) {
    if (tau <= 0.0 || tau >= 1.0) {
        return 0.0;
    }
    const double t3 = tau * tau * tau;
    return t3 * (140.0 + tau * (-420.0 + tau * (420.0 - 140.0 * tau)));
}

void HlPlanner::plan(const HlGoal& from, const Eigen::Vector3d& to, double yaw_deg,
                     double duration_s, double t_s) {
    from_ = from.pos_m;
    to_ = to;
    yaw_from_deg_ = from.yaw_deg;
    yaw_to_deg_ = from.yaw_deg + wrapped(yaw_deg - from.yaw_deg);
    start_s_ = t_s;
    duration_s_ = duration_s;
}

bool HlPlanner::takeoff(const HlGoal& from, double height_m, double yaw_deg, double duration_s,
                        double t_s) {
    if (state_ != State::kIdle || !usable(duration_s)) {
        return false;
    }
    plan(from, {from.pos_m.x(), from.pos_m.y(), height_m}, yaw_deg, duration_s, t_s);
    state_ = State::kFlying;
    return true;
}

bool HlPlanner::land(const HlGoal& from, double height_m, double yaw_deg, double duration_s,
                     double t_s) {
    if (state_ != State::kFlying || !usable(duration_s)) {
        return false;
    }
    plan(from, {from.pos_m.x(), from.pos_m.y(), height_m}, yaw_deg, duration_s, t_s);
    state_ = State::kLanding;
    return true;
}

bool HlPlanner::go_to(const HlGoal& from, const Eigen::Vector3d& target_m, double yaw_deg,
                      double duration_s, double t_s) {
    if (state_ == State::kLanding || !usable(duration_s)) {
        return false;
    }
    plan(from, target_m, yaw_deg, duration_s, t_s);
    state_ = State::kFlying;
    return true;
}

std::optional<HlGoal> HlPlanner::goal(double t_s) {
    if (state_ == State::kIdle) {
        return std::nullopt;
    }
    const double tau = (t_s - start_s_) / duration_s_;
    if (state_ == State::kLanding && tau >= 1.0) {
        state_ = State::kIdle;  // landed: the null setpoint from now on
        return std::nullopt;
    }
    HlGoal g;
    const double s = smooth_step(tau);
    g.pos_m = from_ + s * (to_ - from_);
    g.vel_mps = (to_ - from_) * (smooth_step_rate(tau) / duration_s_);
    g.yaw_deg = yaw_from_deg_ + s * (yaw_to_deg_ - yaw_from_deg_);
    return g;
}

}  // namespace cfguard::gateway::sim
