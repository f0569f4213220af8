// SPDX-License-Identifier: Apache-2.0
// The supervisor and commanders around the controller: overrides (the extension's and
// scripted), CRTP setpoints, the high-level commander, the supervisor's state and bits.
#include "cfguard/sim/simulator.hpp"

#include <cmath>
#include <numbers>

#include "cfguard/crtp/commands.hpp"

namespace cfguard::gateway::sim {

namespace {

constexpr std::int64_t kDescentAccelerationUs = 1000000;  // (4.10): 1 m/s^2 for 1 s

}  // namespace

bool holds_roll_pitch(const core::Setpoints& s) {
    return s.get(core::Axis::kRoll).has_value() || s.get(core::Axis::kPitch).has_value();
}

ControlSetpoint apply_override(const core::Setpoints& s, ControlSetpoint base) {
    using core::Axis;
    using core::AxisMode;
    using Mode = ControlSetpoint::Mode;
    constexpr double kRad2Deg = 180.0 / std::numbers::pi;
    if (const auto& r = s.get(Axis::kRoll)) {
        base.y = Mode::kDisable;
        base.roll_deg = r->value * kRad2Deg;
    }
    if (const auto& p = s.get(Axis::kPitch)) {
        base.x = Mode::kDisable;
        base.pitch_deg = p->value * kRad2Deg;
    }
    const auto axis = [](const std::optional<core::AxisSetpoint>& a, Mode& mode, double& pos,
                         double& vel, double& acc) {
        if (!a) {
            return;
        }
        switch (a->mode) {
            case AxisMode::kAbs:
                mode = Mode::kAbs;
                pos = a->value;
                vel = 0.0;
                break;
            case AxisMode::kVelocity:
                mode = Mode::kVelocity;
                vel = a->value;
                break;
            case AxisMode::kAcceleration:
                mode = Mode::kAcceleration;
                acc = a->value;
                break;
            case AxisMode::kRaw:
                break;  // z only, below
        }
    };
    axis(s.get(Axis::kX), base.x, base.pos_m.x(), base.vel_mps.x(), base.acc_mps2.x());
    axis(s.get(Axis::kY), base.y, base.pos_m.y(), base.vel_mps.y(), base.acc_mps2.y());
    if (const auto& z = s.get(Axis::kZ); z && z->mode == AxisMode::kRaw) {
        base.z_raw = true;
        base.raw_thrust = z->value;
    } else {
        axis(z, base.z, base.pos_m.z(), base.vel_mps.z(), base.acc_mps2.z());
    }
    return base;
}

bool Simulator::command_override(core::Action action, std::string_view reason,
                                 const std::optional<core::EmergencyPlan>& plan) {
    if (override_started_ || action < core::Action::kLevelout) {
        return false;
    }
    FaultInjection f;
    f.type = FaultInjection::Type::kOverride;
    f.action = action;
    f.reason = std::string(reason);
    start_override(f);
    if (plan && action != core::Action::kFreefall) {
        plan_ = *plan;
    }
    active_faults_ = active_faults_ == "none" ? "override" : active_faults_ + "+override";
    return true;
}

bool Simulator::retarget_override(const core::Setpoints& levelout, const core::Setpoints& descent) {
    if (!override_started_ || override_action_ == core::Action::kFreefall) {
        return false;
    }
    plan_.levelout = levelout;
    plan_.descent = descent;
    return true;
}

bool Simulator::release_override() {
    if (!override_started_ || override_landed_ || supervisor_ != SupervisorState::kLevelout) {
        return false;
    }
    override_released_ = true;
    return true;
}

void Simulator::emergency_stop() { emergency_stopped_ = true; }

void Simulator::command_setpoint(const ControlSetpoint& sp) {
    hl_.stop();  // an accepted setpoint of higher priority stops the planner (reference §6.3)
    if (!external_ || (sp.yaw_rate_dps && !external_->yaw_rate_dps)) {
        external_yaw_deg_ = euler_deg(ekf_.attitude()).z();  // rate mode starts where it points
    }
    external_ = sp;
    external_at_us_ = t_us_;
}

void Simulator::release_setpoint() { external_.reset(); }

std::uint8_t Simulator::high_level(const HlRequest& r) {
    if (supervisor_ == SupervisorState::kLocked || supervisor_ == SupervisorState::kCrashed ||
        supervisor_ == SupervisorState::kExceptFreeFall || emergency_stopped_) {
        return 16;  // EBUSY: the supervisor blocks the commander
    }
    const double t_s = static_cast<double>(t_us_) / 1e6;
    HlGoal from;
    bool held = false;
    if (auto g = hl_.goal(t_s)) {
        from = *g;
    } else if (!hl_in_control_ && !external_ && !quad_.on_ground()) {
        // The scenario's trajectory was the high-level commander: a plan starts where it is.
        const ControlSetpoint sp = setpoint_at(scenario_.trajectory, t_s);
        from.pos_m = sp.pos_m;
        from.yaw_deg = sp.yaw_deg;
        held = hl_.go_to(from, from.pos_m, from.yaw_deg, 1.0, t_s);  // flying, holding there
    } else {
        from.pos_m = ekf_.position();
        from.yaw_deg = euler_deg(ekf_.attitude()).z();
    }
    const double yaw = r.yaw_deg.value_or(from.yaw_deg);
    bool ok = true;
    switch (r.kind) {
        case HlRequest::Kind::kTakeoff:
            ok = hl_.takeoff(from, r.target_m.z(), yaw, r.duration_s, t_s);
            break;
        case HlRequest::Kind::kLand:
            ok = hl_.land(from, r.target_m.z(), yaw, r.duration_s, t_s);
            break;
        case HlRequest::Kind::kGoTo:
            ok = hl_.go_to(from, r.relative ? Eigen::Vector3d(from.pos_m + r.target_m) : r.target_m,
                           r.relative ? from.yaw_deg + r.yaw_deg.value_or(0.0) : yaw, r.duration_s,
                           t_s);
            break;
        case HlRequest::Kind::kStop:
            hl_.stop();
            break;
    }
    if (ok) {
        hl_in_control_ = true;
    } else if (held) {
        hl_.stop();  // refused: the scenario flies on as if nothing was asked
    }
    return ok ? 0 : 1;
}

std::uint16_t Simulator::supervisor_bits() const {
    namespace bit = gateway::crtp::supervisor_info;
    const SupervisorState s = supervisor_;
    unsigned b = 0;
    b |= s == SupervisorState::kPreFlChecksPassed ? bit::kCanBeArmed : 0u;
    b |= armed_ ? bit::kIsArmed : 0u;
    b |= bit::kAutoArm;  // the CF2.x default
    b |= s == SupervisorState::kReadyToFly || s == SupervisorState::kFlying ? bit::kCanFly : 0u;
    b |= flying() ? bit::kIsFlying : 0u;
    b |= tumble_.tumbled() ? bit::kIsTumbled : 0u;
    b |= s == SupervisorState::kLocked ? bit::kIsLocked : 0u;
    b |= s == SupervisorState::kCrashed ? bit::kIsCrashed : 0u;
    b |= decks_ < scenario_.decks ? bit::kDeckFault : 0u;
    return static_cast<std::uint16_t>(b);
}

void Simulator::start_override(const FaultInjection& f) {
    if (override_started_ || f.action < core::Action::kLevelout) {
        return;  // a running override is not replaced by a scripted one
    }
    override_started_ = true;
    override_action_ = f.action;
    override_start_us_ = t_us_;
    override_start_pos_ = quad_.state().pos_m;
    if (f.action == core::Action::kFreefall) {
        return;
    }
    // The snapshot is the vehicle's own estimate when the override arrives (thesis 4.3).
    core::StateSnapshot snapshot;
    const Eigen::Vector3d v = ekf_.velocity_world();
    snapshot.vel_mps = {v.x(), v.y(), v.z()};
    snapshot.altitude_m = ekf_.position().z();
    snapshot.hover_thrust = hover_.value();
    plan_ = core::plan_emergency(core::classify_fault(f.reason), scenario_.strategy, snapshot);
}

void Simulator::run_supervisor() {
    const std::int64_t levelout_end = override_start_us_ + plan_.levelout_timeout_ms * 1000;
    const std::int64_t descent_end = levelout_end + plan_.descent_timeout_ms * 1000;
    const Eigen::Vector3d acc_g = imu_.acc_mps2() / core::kGravityMps2;
    std::uint32_t c = kRpmAtArmingValid;
    c |= armed_ ? kArmed : 0u;
    // Any motor above idle within the last 2 s (reference §7.2).
    c |= motors_last_on_us_ >= 0 && t_us_ - motors_last_on_us_ <= 2000000 ? kIsFlying : 0u;
    c |= tumble_.update(t_us_ / 1000, acc_g.x(), acc_g.y(), acc_g.z()) ? kIsTumbled : 0u;
    c |= crashed_flag_ ? kIsCrashed : 0u;
    c |= emergency_stopped_ ? kEmergencyStop : 0u;
    const std::int64_t in_state = t_us_ - state_entered_us_;
    if (external_) {  // the commander watchdog (reference §7.2 bits 3, 4)
        // Its timeout is no emergency stop (bit 5 is the e-stop watchdog's): on the floor a
        // stale setpoint, as cflib's zero RPYT at disconnect, locks nothing; in flight the
        // timeout itself ends the flight (supervisor_state_machine.c).
        const std::int64_t age = t_us_ - external_at_us_;
        c |= age > 500000 ? kWdtWarning : 0u;
        c |= age > 2000000 ? kWdtTimeout : 0u;
    }
    c |=
        supervisor_ == SupervisorState::kReadyToFly && in_state > 30000000 ? kPreflightTimeout : 0u;
    c |= supervisor_ == SupervisorState::kLanded && in_state > 3000000 ? kLandingTimeout : 0u;
    if (override_landed_) {
        c &= ~kIsFlying;  // the motors are off for good: the hysteresis must not re-fly it
    } else if (override_released_) {
        c |= kOverrideRelease;
    } else if (override_started_) {
        if (override_action_ == core::Action::kFreefall) {
            c |= kEmergencyStop;
        } else if (override_action_ == core::Action::kLevelout || t_us_ < levelout_end) {
            c |= kOverrideLevelout;
        } else {
            c |= kOverrideDescent;
        }
        // The touchdown bump ends a descent as its timeout does.
        c |= t_us_ >= descent_end || touchdown_bump_ ? kDescentDone : 0u;
    }
    const SupervisorState next_state = next(supervisor_, c);
    if (next_state == supervisor_) {
        return;
    }
    supervisor_ = next_state;
    state_entered_us_ = t_us_;
    // Post-transition actions (reference §7.3): states outside the flyable set disarm; with
    // auto-arm (the CF2.x default) entering PreFlChecksPassed then requests arming.
    if (!motors_allowed(next_state)) {
        armed_ = false;
    }
    if (next_state == SupervisorState::kPreFlChecksPassed) {
        armed_ = true;
    }
    if (next_state == SupervisorState::kCrashed) {
        crashed_flag_ = true;
    }
    if (next_state == SupervisorState::kLanded && override_started_) {
        override_landed_ = true;
    }
    if (next_state == SupervisorState::kFlying && override_released_) {
        override_started_ = false;  // given back: the next fault may take control again
        override_released_ = false;
        override_action_ = core::Action::kNone;
    }
}

ControlSetpoint Simulator::supervise(const ControlSetpoint& commander) {
    ControlSetpoint sp = commander;
    switch (supervisor_) {
        case SupervisorState::kLevelout:
            sp = apply_override(plan_.levelout, commander);
            sp.keep_thrust_integral = true;
            sp.on_complementary = holds_roll_pitch(plan_.levelout);
            break;
        case SupervisorState::kDescent: {
            sp = apply_override(plan_.descent, commander);
            sp.keep_thrust_integral = true;
            sp.on_complementary = holds_roll_pitch(plan_.descent);
            // (4.10): the acceleration descent accelerates down for its first second, then
            // holds the speed it reached.
            const auto& z = plan_.descent.get(core::Axis::kZ);
            if (z && z->mode == core::AxisMode::kAcceleration &&
                t_us_ - state_entered_us_ >= kDescentAccelerationUs) {
                sp.acc_mps2.z() = 0.0;
            }
            break;
        }
        case SupervisorState::kWarningLevelOut:
            // Reference §7.3: x/y disabled with roll and pitch at 0, yaw rate 0; z as it was.
            sp.x = ControlSetpoint::Mode::kDisable;
            sp.y = ControlSetpoint::Mode::kDisable;
            sp.roll_deg = 0.0;
            sp.pitch_deg = 0.0;
            break;
        case SupervisorState::kFlying:
        case SupervisorState::kReadyToFly:
        case SupervisorState::kArming:
        case SupervisorState::kLanded:  // reference §7.3: passes through, a takeoff may follow
            break;
        default:
            // Every other state runs no motors.
            sp.motors_off = true;
            break;
    }
    if (override_landed_) {
        sp.motors_off = true;  // an emergency landing ends the flight: nobody takes off again
    }
    if (!motors_allowed(supervisor_)) {
        sp.motors_off = true;
    }
    return sp;
}

}  // namespace cfguard::gateway::sim
