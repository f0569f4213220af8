// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/config_json.hpp"
#include "cfguard/sim/controller.hpp"
#include "cfguard/sim/imu.hpp"

namespace cfguard::gateway::sim {

struct Waypoint {
    double t_s;
    Eigen::Vector3d pos_m;
    double yaw_deg = 0.0;
};

/// Where the vehicle is told to be. Every trajectory starts on the ground at the origin (or the
/// first waypoint), spins the motors up at start_s, climbs for takeoff_s, and lands at land_s
/// (when set) at 0.5 m/s before cutting the motors. A commanded vehicle sits on the floor,
/// motors off, until commands arrive over CRTP (setpoints, the high-level commander): a
/// client's mission flies it, as it flies a real one.
struct TrajectoryConfig {
    enum class Type { kHover, kCircle, kWaypoints, kCommanded };
    Type type = Type::kHover;
    double altitude_m = 1.0;  // hover and circle altitude
    double radius_m = 1.4;    // circle, centred on the origin, entered at (radius, 0)
    double speed_mps = 1.0;   // circle speed, reached over ramp_s after the climb
    double ramp_s = 2.0;
    std::vector<Waypoint> waypoints;  // piecewise linear in time, from the end of the climb
    double start_s = 0.5;
    double takeoff_s = 2.0;
    std::optional<double> land_s;
};

/// The setpoint of the trajectory at time t_s (seconds since boot).
ControlSetpoint setpoint_at(const TrajectoryConfig& c, double t_s);

/// A fault injected at a time of the flight.
struct FaultInjection {
    enum class Type {
        kUnbalance,
        kMotorFailure,
        kDeckDetach,
        kSweepNoise,
        kLighthouseOutage,
        kOverride,
        kTumble,
        kHeadingNoise,
        kPartialOutage,
        kUserCheckStop,  // the user module's counter (Scenario::user_counter) stops counting
        kBatterySag,     // pm.vbat drops by `volts` (a cell failing under load)
    };
    Type type = Type::kUnbalance;
    double at_s = 0.0;
    int propeller = 1;            // 1..4 (unbalance, motor_failure)
    double mg_mm = 0.0;           // unbalance m*r
    double sigma_multiple = 0.0;  // sweep_noise: extra noise of k * sigma_R on every sweep angle
    std::optional<double> duration_s;  // sweep_noise, lighthouse_outage: to the end if absent
    core::Action action = core::Action::kDescent;  // override: what the supervisor is told
    std::string reason = "scalar_freq";            // override: the fault kind (Algorithm 4)
    /// partial_outage: the station that is lost (0 or 1, required); sweep_noise: the one whose
    /// sweeps get it (a reflection, a misaligned station), -1 for every station's
    int basestation = -1;
    std::optional<double> trigger_y_m;  // start when the vehicle crosses y = this (thesis 5.1)
    double volts = 0.0;                 // battery_sag: the drop of pm.vbat [V], 0..4
};
inline constexpr std::array<std::string_view, 11> kFaultInjectionNames{
    "unbalance",         "motor_failure",   "deck_detach", "sweep_noise",
    "lighthouse_outage", "override",        "tumble",      "heading_noise",
    "partial_outage",    "user_check_stop", "battery_sag"};

/// Where the lab blocks the base stations' light (off by default): below min_height_m (the
/// furniture and the floor's edge around the area), or outside the area box (the edges of what
/// both stations see). An occluded deck gets no sweep at all, as in a total outage. `stations`
/// never reach the deck (a wall or a pillar between them and where the vehicle flies): it flies
/// on the other one, and a room's failure of those stations is none of its business.
struct Occlusion {
    double min_height_m = 0.0;                  // 0: no floor occlusion
    std::optional<std::array<double, 4>> area;  // x min, x max, y min, y max (m)
    std::array<bool, 2> stations{};             // by station: hidden from this vehicle

    [[nodiscard]] bool blocks(const Eigen::Vector3d& pos_m) const {
        if (pos_m.z() < min_height_m) {
            return true;
        }
        return area && (pos_m.x() < (*area)[0] || pos_m.x() > (*area)[1] ||
                        pos_m.y() < (*area)[2] || pos_m.y() > (*area)[3]);
    }
};

/// A Lighthouse V2 base station as a scenario places it: where it is and the point its rotor
/// axis goes through.
struct StationPlacement {
    Eigen::Vector3d pos_m;
    Eigen::Vector3d target_m;
};

/// The air and the airframe, where they differ from the defaults (QuadrotorParams): what the
/// drag observer and the detectors assume, varied.
struct Physics {
    std::optional<Eigen::Vector3d> drag_body_ns_per_m;  // [N per m/s] per body axis, 0..0.1
    Eigen::Vector3d quadratic_drag_ns2_per_m2 = Eigen::Vector3d::Zero();  // per body axis, 0..0.1
    Eigen::Vector3d wind_mps = Eigen::Vector3d::Zero();  // steady, world frame, |each| <= 10
};

struct Scenario {
    std::string vehicle = "cf1";
    double duration_s = 60.0;
    std::uint64_t seed = 1;
    TrajectoryConfig trajectory;
    ImuParams imu;
    int decks = 2;           // one-wire decks at boot
    double payload_g = 0.0;  // carried on top of the 34 g vehicle (a deck, a marker, a battery)
    /// 0..0.99: the correlation of each photodiode's sweep-angle noise from one result of its
    /// station to the next (AR(1), its variance still sigma_R^2); 0, the default, is white.
    /// Real angles are not white (docs/real-flights.md); the detectors' thresholds assume so.
    double sweep_noise_ar1 = 0.0;
    /// Two stations in opposite corners of a 4 m x 4 m area, 2.6 m up, aimed at its centre.
    std::array<StationPlacement, 2> basestations{
        {{{-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5}}, {{2.0, 2.0, 2.6}, {0.0, 0.0, 0.5}}}};
    Occlusion occlusion;
    Physics physics;
    /// A user module's heartbeat (thesis 4.4's user-defined checks), `group.name`: this variable
    /// counts up at 10 Hz in the telemetry's `var` lines and in the served log TOC (uint32),
    /// until a user_check_stop fault freezes it. Empty: no user module.
    std::string user_counter;
    /// How the supervisor executes overrides without a plan of their own (thesis 4.3), and the
    /// vehicle's constants for every strategy (base thrust in this simulator's units; the
    /// relative base thrust follows the supervisor's own hover-thrust estimate).
    core::StrategyConfig strategy;
    std::vector<FaultInjection> faults;
};

struct ScenarioResult {
    std::optional<Scenario> scenario;
    core::ConfigError error;
};

/// A strategy as scenarios and `--strategy` spell it: kalman, acceleration, acceleration-zero,
/// velocity-pwm (pwm and acceleration_zero accepted too).
std::optional<core::Strategy> parse_strategy(std::string_view name);

/// Parses a scenario file (config/scenarios/, schema config/scenario.schema.json) strictly,
/// with JSON-pointer errors like the detector config. Never throws.
ScenarioResult parse_scenario(std::string_view text);

}  // namespace cfguard::gateway::sim
