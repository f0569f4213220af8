// SPDX-License-Identifier: Apache-2.0
// The 1 kHz loop: physics, IMU, estimator, controller and the landing and crash checks, each
// step. The supervisor and commanders: simulator_supervision.cpp; the injected faults and
// Lighthouse measurements: simulator_faults.cpp; the text out: simulator_output.cpp.
#include "cfguard/sim/simulator.hpp"

#include <cmath>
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

QuadrotorParams params_for(const Scenario& s) {
    QuadrotorParams p;
    p.mass_kg += s.payload_g / 1000.0;
    p.drag_body_ns_per_m = s.physics.drag_body_ns_per_m;
    p.quadratic_drag_ns2_per_m2 = s.physics.quadratic_drag_ns2_per_m2;
    p.wind_mps = s.physics.wind_mps;
    return p;
}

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

bool Simulator::flying() const {
    return supervisor_ == SupervisorState::kFlying ||
           supervisor_ == SupervisorState::kWarningLevelOut ||
           supervisor_ == SupervisorState::kLevelout || supervisor_ == SupervisorState::kDescent;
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

SimSummary Simulator::run(std::ostream& telemetry, std::ostream& truth,
                          std::optional<double> duration_s) {
    const double d = duration_s.value_or(scenario_.duration_s);
    const auto end_us = static_cast<std::int64_t>(std::llround(d * 1e6));
    while (t_us_ < end_us) {
        step(&telemetry, &truth);
    }
    return summary_;
}

}  // namespace cfguard::gateway::sim
