// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/simulator.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <numbers>
#include <ostream>

#include "cfguard/crtp/commands.hpp"

namespace cfguard::gateway::sim {

namespace {
constexpr double kCrashSpeedMps = 1.0;
// The jolt that reports a touchdown in a descent: well above what the strategies' own
// deceleration reaches (< 1.5 g), well below the floor's (a 0.3 m/s touchdown peaks near 3 g
// after the accelerometer's low-pass).
constexpr double kTouchdownBumpG = 2.0;
constexpr double kFlownAboveM = 0.05;
constexpr std::int64_t kDescentAccelerationUs = 1000000;  // (4.10): 1 m/s^2 for 1 s

QuadrotorParams params_for(const Scenario& s) {
    QuadrotorParams p;
    p.mass_kg += s.payload_g / 1000.0;
    p.drag_body_ns_per_m = s.physics.drag_body_ns_per_m;
    p.quadratic_drag_ns2_per_m2 = s.physics.quadratic_drag_ns2_per_m2;
    p.wind_mps = s.physics.wind_mps;
    return p;
}

// Deterministic text: fixed formats, no locale; the compiler checks the arguments.
__attribute__((format(printf, 2, 3))) void emit(std::ostream& out, const char* format, ...) {
    char buf[512];
    va_list args;
    va_start(args, format);
    const int n = std::vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    out.write(buf, std::clamp(n, 0, static_cast<int>(sizeof buf) - 1));
}
}  // namespace

Simulator::Simulator(const Scenario& scenario, std::uint64_t seed)
    : scenario_(scenario),
      quad_(params_for(scenario)),
      imu_(scenario.imu, seed),
      ekf_(Eigen::Vector3d::Zero()),
      range_rng_(seed ^ 0xc2b2ae3d27d4eb4fULL),
      stations_{
          core::looking_at(scenario.basestations[0].pos_m, scenario.basestations[0].target_m),
          core::looking_at(scenario.basestations[1].pos_m, scenario.basestations[1].target_m)},
      lighthouse_rng_(seed ^ 0x9e3779b97f4a7c15ULL),
      decks_(scenario.decks),
      fault_applied_(scenario.faults.size(), false),
      fault_started_s_(scenario.faults.size(), -1.0) {
    summary_.vehicle = scenario.vehicle;
    outlier_filter_.reset(0);
    if (const auto dot = scenario.user_counter.find('.'); dot != std::string::npos) {
        user_counter_toc_name_ = {scenario.user_counter.substr(0, dot),
                                  scenario.user_counter.substr(dot + 1)};
    }
}

bool holds_roll_pitch(const core::Setpoints& s) {
    return s.get(core::Axis::kRoll).has_value() || s.get(core::Axis::kPitch).has_value();
}

namespace {
// Roll and pitch of one attitude with the heading of another (ZYX).
Eigen::Quaterniond tilt_with_heading(const Eigen::Quaterniond& tilt,
                                     const Eigen::Quaterniond& heading) {
    constexpr double kDeg2Rad = std::numbers::pi / 180.0;
    const Eigen::Vector3d t = euler_deg(tilt) * kDeg2Rad;
    const double yaw = euler_deg(heading).z() * kDeg2Rad;
    return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(t.y(), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(t.x(), Eigen::Vector3d::UnitX());
}
}  // namespace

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

bool Simulator::flying() const {
    return supervisor_ == SupervisorState::kFlying ||
           supervisor_ == SupervisorState::kWarningLevelOut ||
           supervisor_ == SupervisorState::kLevelout || supervisor_ == SupervisorState::kDescent;
}

std::optional<double> Simulator::fault_onset_s() const {
    std::optional<double> first;
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        if (fault_applied_[i] && scenario_.faults[i].type != FaultInjection::Type::kOverride &&
            (!first || fault_started_s_[i] < *first)) {
            first = fault_started_s_[i];
        }
    }
    return first;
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

bool Simulator::fault_active(FaultInjection::Type type, double t_s, double* k,
                             int basestation) const {
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        const FaultInjection& f = scenario_.faults[i];
        const double start = fault_started_s_[i];
        if (f.type == type && start >= 0.0 && t_s >= start &&
            (!f.duration_s || t_s < start + *f.duration_s) &&
            (basestation < 0 || f.basestation == basestation)) {
            if (k != nullptr) {
                *k = std::max(*k, f.sigma_multiple);
            }
            return true;
        }
    }
    return false;
}

void Simulator::lighthouse_result(std::ostream* telemetry) {
    const double t_s = static_cast<double>(t_us_) / 1e6;
    if (fault_active(FaultInjection::Type::kLighthouseOutage, t_s, nullptr) ||
        scenario_.occlusion.blocks(quad_.state().pos_m) || lighthouse_deck_lost()) {
        return;
    }
    double k = 0.0;
    static_cast<void>(fault_active(FaultInjection::Type::kSweepNoise, t_s, &k));
    const int b = next_station_;
    next_station_ = 1 - next_station_;
    if (fault_active(FaultInjection::Type::kPartialOutage, t_s, nullptr, b)) {
        return;  // this station's light does not reach the deck
    }
    const core::BaseStation& bs = stations_[b];
    const RigidState& truth = quad_.state();
    const Eigen::Matrix3d r_true = truth.att.toRotationMatrix();
    const auto t = static_cast<long long>(t_us_);
    for (int sensor = 0; sensor < 4; ++sensor) {
        const Eigen::Vector3d offset(core::kDeckSensorsXY[sensor][0],
                                     core::kDeckSensorsXY[sensor][1], 0.0);
        for (int sweep = 0; sweep < 2; ++sweep) {
            const auto real = core::sweep_angle(bs, truth.pos_m + r_true * offset, sweep);
            const Eigen::Vector3d est_point = ekf_.position() + ekf_.attitude() * offset;
            const auto predicted = core::sweep_angle(bs, est_point, sweep);
            if (!real || !predicted) {
                continue;
            }
            // The measurement noise, white or AR(1) with the same variance (with phi = 0 the very
            // draws of the white noise); thesis 5.1: the injected noise enters before the
            // outlier filter.
            const double phi = scenario_.sweep_noise_ar1;
            double& e = sweep_noise_[static_cast<std::size_t>(b * 8 + sensor * 2 + sweep)];
            e = phi * e + std::sqrt(1.0 - phi * phi) * kSweepStdRad * unit_(lighthouse_rng_);
            const double measured = real->angle + e + k * kSweepStdRad * unit_(lighthouse_rng_);
            if (sensor == 0) {
                raw_angles_[static_cast<std::size_t>(b)][static_cast<std::size_t>(sweep)] =
                    measured;
            }
            const double error = measured - predicted->angle;
            const Eigen::Vector3d sr = bs.rot.transpose() * (est_point - bs.pos_m);
            if (!outlier_filter_.validate(t_us_ / 1000, std::hypot(sr.x(), sr.y()), error)) {
                continue;
            }
            core::OnboardEkf::Vector9 h = core::OnboardEkf::Vector9::Zero();
            h.segment<3>(0) = predicted->jacobian;
            const core::ScalarUpdate u = ekf_.update(error, h, kSweepStdRad);
            updates_.push_back(
                {UpdateRecord::Channel::kSweep, sensor, b, u.innovation, u.variance});
            if (telemetry != nullptr) {
                emit(*telemetry,
                     R"({"t_us":%lld,"vehicle":"%s","type":"update","channel":"sweep",)"
                     R"("sensor":%d,"basestation":%d,"innovation":%.9g,"variance":%.9g})"
                     "\n",
                     t, scenario_.vehicle.c_str(), sensor, b, u.innovation, u.variance);
            }
        }
    }
    // Heading: the yaw the deck's beams give, against the estimate's (reference §10.3).
    const auto yaw_of = [](const Eigen::Quaterniond& q) {
        const Eigen::Vector3d fwd = q * Eigen::Vector3d::UnitX();
        return std::atan2(fwd.y(), fwd.x());
    };
    double kh = 0.0;
    static_cast<void>(fault_active(FaultInjection::Type::kHeadingNoise, t_s, &kh));
    const double measured_yaw = yaw_of(truth.att) + kHeadingStdRad * unit_(lighthouse_rng_) +
                                kh * kHeadingStdRad * unit_(lighthouse_rng_);
    const double error =
        std::remainder(measured_yaw - yaw_of(ekf_.attitude()), 2.0 * std::numbers::pi);
    core::OnboardEkf::Vector9 h = core::OnboardEkf::Vector9::Zero();
    h[8] = 1.0;
    const core::ScalarUpdate u = ekf_.update(error, h, kHeadingStdRad);
    updates_.push_back({UpdateRecord::Channel::kHeading, 0, b, u.innovation, u.variance});
    if (telemetry != nullptr) {
        emit(*telemetry,
             R"({"t_us":%lld,"vehicle":"%s","type":"update","channel":"heading",)"
             R"("basestation":%d,"innovation":%.9g,"variance":%.9g})"
             "\n",
             t, scenario_.vehicle.c_str(), b, u.innovation, u.variance);
    }
}

void Simulator::write_truth_header(std::ostream& truth) {
    truth << "t_us,x,y,z,vx,vy,vz,qw,qx,qy,qz,m1,m2,m3,m4,phase,fault\n";
}

void Simulator::apply_faults(double t_s) {
    const double y = quad_.state().pos_m.y();
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        const FaultInjection& f = scenario_.faults[i];
        if (fault_applied_[i] || t_s < f.at_s) {
            continue;
        }
        if (f.trigger_y_m) {
            // Thesis 5.1: from the moment the vehicle crosses the line (after at_s), either way.
            const double line = *f.trigger_y_m;
            const bool crossed =
                (previous_y_m_ < line && y >= line) || (previous_y_m_ > line && y <= line);
            if (!crossed) {
                continue;
            }
        }
        fault_applied_[i] = true;
        fault_started_s_[i] = t_s;
        std::string label;
        switch (f.type) {
            case FaultInjection::Type::kUnbalance:
                quad_.set_unbalance(f.propeller - 1, f.mg_mm);
                label = "unbalance_p" + std::to_string(f.propeller);
                break;
            case FaultInjection::Type::kMotorFailure:
                quad_.set_motor_failed(f.propeller - 1, true);
                label = "motor_failure_p" + std::to_string(f.propeller);
                break;
            case FaultInjection::Type::kDeckDetach:
                if (decks_ == 1) {
                    // The Lighthouse deck (the first attached) goes: the firmware refreshes its
                    // station maps only while the deck's frames arrive, so they stay as they
                    // were, and no sweep reaches the estimator any more.
                    frozen_stations_ = basestations_active();
                }
                decks_ = std::max(decks_ - 1, 0);
                label = "deck_detach";
                break;
            case FaultInjection::Type::kUserCheckStop:
                user_stopped_us_ = user_stopped_us_.value_or(t_us_);
                label = "user_check_stop";
                break;
            case FaultInjection::Type::kBatterySag:
                battery_sag_v_ += f.volts;
                label = "battery_sag";
                break;
            case FaultInjection::Type::kSweepNoise:
                label = "sweep_noise";
                break;
            case FaultInjection::Type::kLighthouseOutage:
                if (!positions_lost_pos_) {
                    positions_lost_pos_ = quad_.state().pos_m;
                }
                label = "lighthouse_outage";
                break;
            case FaultInjection::Type::kOverride:
                start_override(f);
                label = "override";
                break;
            case FaultInjection::Type::kHeadingNoise:
                label = "heading_noise";
                break;
            case FaultInjection::Type::kPartialOutage:
                label = "partial_outage_bs" + std::to_string(f.basestation);
                break;
            case FaultInjection::Type::kTumble:
                // Flipped over in an instant: what a collision does.
                quad_.mutable_state().att =
                    quad_.state().att *
                    Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX());
                label = "tumble";
                break;
        }
        active_faults_ = active_faults_ == "none" ? label : active_faults_ + "+" + label;
    }
    previous_y_m_ = y;
}

void Simulator::step(std::ostream* telemetry, std::ostream* truth) {
    const double t_s = static_cast<double>(t_us_) / 1e6;
    updates_.clear();
    apply_faults(t_s);
    if (tick_ % 40 == 0) {  // the supervisor runs at 25 Hz (reference §7)
        run_supervisor();
    }
    ControlSetpoint commanded;
    if (external_) {
        commanded = *external_;
        if (commanded.yaw_rate_dps) {
            // The level-out on the watchdog forces yaw rate 0: the stale rate stops turning it.
            if (supervisor_ != SupervisorState::kWarningLevelOut) {
                external_yaw_deg_ += *commanded.yaw_rate_dps * static_cast<double>(kTickUs) / 1e6;
            }
            commanded.yaw_deg = external_yaw_deg_;
        }
    } else if (hl_in_control_) {
        if (auto g = hl_.goal(t_s)) {
            commanded.pos_m = g->pos_m;
            commanded.vel_mps = g->vel_mps;  // feed-forward, as the planner's setpoints carry it
            commanded.yaw_deg = g->yaw_deg;
        } else {
            commanded.motors_off = true;  // an idle planner's null setpoint
        }
    } else {
        commanded = setpoint_at(scenario_.trajectory, t_s);
    }
    const ControlSetpoint sp = supervise(commanded);
    RigidState estimate;
    estimate.pos_m = ekf_.position();
    estimate.vel_mps = ekf_.velocity_world();
    // The complementary filter has no heading of its own worth flying on: its roll and pitch
    // with the EKF's (predicting) yaw, so switching estimator does not turn the vehicle.
    estimate.att = sp.on_complementary
                       ? tilt_with_heading(complementary_.attitude(), ekf_.attitude())
                       : ekf_.attitude();
    const auto pwm = controller_.update(sp, estimate, imu_.gyro_dps(), imu_.acc_mps2());
    const bool was_airborne = !quad_.on_ground();
    quad_.step(static_cast<double>(kTickUs) / 1e6, battery_compensated(pwm));
    if (*std::max_element(pwm.begin(), pwm.end()) > 0.0) {
        motors_last_on_us_ = t_us_;
    }
    imu_.sample(quad_.specific_force_body(), quad_.state().rate_rps,
                quad_.on_ground() && motors_last_on_us_ < 0);
    if (tick_ % 4 == 0) {  // the complementary filter runs at 250 Hz, settled when needed
        complementary_.update(imu_.gyro_dps() * (std::numbers::pi / 180.0), imu_.acc_mps2(),
                              4.0 * static_cast<double>(kTickUs) / 1e6);
    }
    // Thesis 5.2's "bump check": in the descent the extended firmware watches the filtered
    // accelerometer, every tick, for the floor's jolt.
    if (supervisor_ == SupervisorState::kDescent &&
        imu_.acc_mps2().z() > kTouchdownBumpG * core::kGravityMps2) {
        touchdown_bump_ = true;
    }
    if (quad_.impacts() != impacts_seen_) {
        impacts_seen_ = quad_.impacts();
        if (has_flown_) {
            const double v = quad_.last_impact_mps();
            summary_.touchdown_mps = std::max(summary_.touchdown_mps.value_or(0.0), v);
            summary_.crashed = summary_.crashed || v > kCrashSpeedMps;
        }
    }
    // The Flow deck's VL53L1x (the second boot deck) reads every 25 ms, to 1 mm with ~2 mm of
    // noise, from under the vehicle (standing, it sees the floor at about 15 mm: this
    // simulator's assumption, so that a standing vehicle's reading is noise, not a clamped 0);
    // once the deck is gone the value stays.
    if (tick_ % 25 == 0 && scenario_.decks >= 2 && decks_ >= 2) {
        constexpr double kRangeNoiseMm = 2.0;
        constexpr double kStandingMm = 15.0;
        range_mm_ = std::max(0.0, std::round(quad_.state().pos_m.z() * 1000.0 + kStandingMm +
                                             kRangeNoiseMm * range_unit_(range_rng_)));
    }
    acc_sum_ += imu_.acc_mps2();
    gyro_sum_ += imu_.gyro_dps() * (std::numbers::pi / 180.0);
    ++imu_count_;
    t_us_ += kTickUs;
    ++tick_;
    if (tick_ % 10 == 0) {  // EKF predict at 100 Hz on the averaged IMU (reference §8)
        const Eigen::Vector3d att = euler_deg(ekf_.attitude());
        hover_.add(t_us_, core::vertical_thrust(controller_.thrust(), att.x(), att.y()),
                   ekf_.velocity_world().z(), flying());
        ekf_.predict(0.01, acc_sum_ / imu_count_, gyro_sum_ / imu_count_, !quad_.on_ground());
        acc_sum_.setZero();
        gyro_sum_.setZero();
        imu_count_ = 0;
    }

    if (!quad_.on_ground()) {
        // A hop of a few millimetres while the motors spin up is not a flight (nor its end a
        // landing): it has flown once it has been clear of the floor.
        has_flown_ = has_flown_ || quad_.state().pos_m.z() > kFlownAboveM;
        summary_.flight_s += static_cast<double>(kTickUs) / 1e6;
    } else if (was_airborne && has_flown_) {
        if (!summary_.landed_at_s) {
            summary_.landed_at_s = static_cast<double>(t_us_) / 1e6;
            if (override_started_) {
                const Eigen::Vector3d d = quad_.state().pos_m - override_start_pos_;
                summary_.ground_distance_m = std::hypot(d.x(), d.y());
            }
            if (positions_lost_pos_) {
                const Eigen::Vector3d d = quad_.state().pos_m - *positions_lost_pos_;
                summary_.ground_distance_from_loss_m = std::hypot(d.x(), d.y());
            }
        }
    }
    const Eigen::Vector3d up = quad_.state().att * Eigen::Vector3d::UnitZ();
    if (up.z() < 0.0 && !quad_.on_ground()) {
        summary_.crashed = true;
    }
    if (tick_ % 20 == 0) {
        lighthouse_result(telemetry);
        for (const UpdateRecord& u : updates_) {
            if (u.basestation >= 0 && u.basestation < 2) {
                station_used_us_[static_cast<std::size_t>(u.basestation)] = t_us_;
            }
        }
    }
    write_lines(telemetry, truth);
}

void Simulator::write_lines(std::ostream* telemetry, std::ostream* truth) {
    const RigidState& s = quad_.state();
    const Eigen::Vector3d est_pos = ekf_.position();
    const Eigen::Vector3d est_vel = ekf_.velocity_world();
    const Eigen::Vector3d est_rpy = logged_euler_deg(ekf_.attitude());
    const auto t = static_cast<long long>(t_us_);
    const char* v = scenario_.vehicle.c_str();
    const bool flying = this->flying();
    if (telemetry != nullptr) {
        if (tick_ % 2 == 0) {
            const auto& a = imu_.acc_raw_mps2();
            const auto& g = imu_.gyro_dps();
            const auto& m = quad_.pwm();
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"imu","acc":[%.5f,%.5f,%.5f],)"
                 R"("gyro":[%.4f,%.4f,%.4f],"pwm":[%.0f,%.0f,%.0f,%.0f]})"
                 "\n",
                 t, v, a.x(), a.y(), a.z(), g.x(), g.y(), g.z(), m[0], m[1], m[2], m[3]);
        }
        if (tick_ % 10 == 0) {
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"state","vel":[%.5f,%.5f,%.5f],)"
                 R"("pos":[%.5f,%.5f,%.5f],"flying":%s,"tumbled":%s,"thrust":%.0f,)"
                 R"("rpy":[%.3f,%.3f,%.3f]})"
                 "\n",
                 t, v, est_vel.x(), est_vel.y(), est_vel.z(), est_pos.x(), est_pos.y(), est_pos.z(),
                 flying ? "true" : "false", tumble_.tumbled() ? "true" : "false",
                 controller_.thrust(), est_rpy.x(), est_rpy.y(), est_rpy.z());
        }
        if (tick_ % 500 == 0) {
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"decks","count":%d})"
                 "\n",
                 t, v, decks_);
        }
        if (!scenario_.user_counter.empty() && tick_ % 100 == 0) {
            // The user module counts at 10 Hz from boot, up to its stop.
            const auto count = static_cast<long long>(user_counter_value());
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"var","name":"%s","value":%lld})"
                 "\n",
                 t, v, scenario_.user_counter.c_str(), count);
        }
    }
    if (truth != nullptr && tick_ % 10 == 0) {
        const auto& m = quad_.pwm();
        const char* phase = kSupervisorStateNames[static_cast<std::size_t>(supervisor_)].data();
        emit(*truth,
             "%lld,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.6f,%.6f,%.6f,%.6f,%.0f,%.0f,%.0f,%.0f,%s,%s\n",
             t, s.pos_m.x(), s.pos_m.y(), s.pos_m.z(), s.vel_mps.x(), s.vel_mps.y(), s.vel_mps.z(),
             s.att.w(), s.att.x(), s.att.y(), s.att.z(), m[0], m[1], m[2], m[3], phase,
             active_faults_.c_str());
    }
}

SimSummary Simulator::run(std::ostream& telemetry, std::ostream& truth,
                          std::optional<double> duration_s) {
    const double d = duration_s.value_or(scenario_.duration_s);
    const auto end_us = static_cast<std::int64_t>(std::llround(d * 1e6));
    while (t_us_ < end_us) {
        step(&telemetry, &truth);
    }
    return summary_;
}

std::string summary_to_json(const SimSummary& s) {
    char buf[320];
    char landed[32] = "null";
    if (s.landed_at_s) {
        std::snprintf(landed, sizeof landed, "%.3f", *s.landed_at_s);
    }
    char distance[32] = "null";
    if (s.ground_distance_m) {
        std::snprintf(distance, sizeof distance, "%.3f", *s.ground_distance_m);
    }
    char from_loss[32] = "null";
    if (s.ground_distance_from_loss_m) {
        std::snprintf(from_loss, sizeof from_loss, "%.3f", *s.ground_distance_from_loss_m);
    }
    char touchdown[32] = "null";
    if (s.touchdown_mps) {
        std::snprintf(touchdown, sizeof touchdown, "%.3f", *s.touchdown_mps);
    }
    std::snprintf(buf, sizeof buf,
                  R"({"vehicle":"%s","flight_s":%.3f,"landed_at_s":%s,"crashed":%s,)"
                  R"("ground_distance_m":%s,"ground_distance_from_loss_m":%s,"touchdown_mps":%s})",
                  s.vehicle.c_str(), s.flight_s, landed, s.crashed ? "true" : "false", distance,
                  from_loss, touchdown);
    return buf;
}

}  // namespace cfguard::gateway::sim
