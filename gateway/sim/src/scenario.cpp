// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/scenario.hpp"

#include <algorithm>
#include <cmath>

#include "cfguard/core/json_reader.hpp"

namespace cfguard::gateway::sim {

namespace {

using core::JsonReader;
using json = JsonReader::json;
constexpr double kLandingSpeedMps = 0.5;

double smooth_ramp(double x) { return std::clamp(x, 0.0, 1.0); }

bool vec3(JsonReader& r, const json& j, const std::string& ptr, Eigen::Vector3d& out) {
    if (!j.is_array() || j.size() != 3 ||
        !std::all_of(j.begin(), j.end(), [](const json& e) { return e.is_number(); })) {
        return r.fail(ptr, "expected an array of 3 numbers, got " + core::describe_json(j));
    }
    out = {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
    return true;
}

/// vec3 with every component in [lo, hi].
bool bounded_vec3(JsonReader& r, const json& j, const std::string& ptr, Eigen::Vector3d& out,
                  double lo, double hi) {
    if (!vec3(r, j, ptr, out)) {
        return false;
    }
    if ((out.array() < lo).any() || (out.array() > hi).any() || !out.allFinite()) {
        return r.fail(ptr, "each component must be in " + core::describe_json(lo) + ".." +
                               core::describe_json(hi));
    }
    return true;
}

bool parse_trajectory(JsonReader& r, const json& j, TrajectoryConfig& c) {
    const std::string ptr = "/trajectory";
    if (!j.is_object()) {
        return r.fail(ptr, "expected an object, got " + core::describe_json(j));
    }
    const auto type = j.find("type");
    if (type == j.end() || !type->is_string()) {
        return r.fail(ptr + "/type", "must be one of hover, circle, waypoints, commanded");
    }
    const auto& name = type->get_ref<const std::string&>();
    if (name == "hover") {
        c.type = TrajectoryConfig::Type::kHover;
        r.object(j, ptr, {"type", "altitude_m", "start_s", "takeoff_s", "land_s"});
    } else if (name == "circle") {
        c.type = TrajectoryConfig::Type::kCircle;
        r.object(j, ptr,
                 {"type", "altitude_m", "radius_m", "speed_mps", "ramp_s", "start_s", "takeoff_s",
                  "land_s"});
        r.number(j, ptr, "radius_m", c.radius_m, 0.0, 50.0, true);
        r.number(j, ptr, "speed_mps", c.speed_mps, 0.0, 10.0);
        r.number(j, ptr, "ramp_s", c.ramp_s, 0.0, 60.0, true);
    } else if (name == "waypoints") {
        c.type = TrajectoryConfig::Type::kWaypoints;
        if (!r.object(j, ptr, {"type", "points", "start_s", "takeoff_s", "land_s"})) {
            return false;
        }
        const auto pts = j.find("points");
        if (pts == j.end() || !pts->is_array() || pts->empty()) {
            return r.fail(ptr + "/points", "expected a non-empty array of {t_s, pos}");
        }
        double last_t = -1.0;
        for (std::size_t i = 0; i < pts->size(); ++i) {
            const std::string p = ptr + "/points/" + std::to_string(i);
            Waypoint w{0.0, Eigen::Vector3d::Zero()};
            if (!r.object((*pts)[i], p, {"t_s", "pos", "yaw_deg"}) ||
                !r.number((*pts)[i], p, "t_s", w.t_s, 0.0, 86400.0) ||
                !r.number((*pts)[i], p, "yaw_deg", w.yaw_deg, -3600.0, 3600.0)) {
                return false;
            }
            if (!(*pts)[i].contains("pos") || !vec3(r, (*pts)[i]["pos"], p + "/pos", w.pos_m)) {
                return r.fail(p + "/pos", "missing or not an array of 3 numbers");
            }
            if (w.t_s <= last_t) {
                return r.fail(p + "/t_s", "waypoint times must increase");
            }
            last_t = w.t_s;
            c.waypoints.push_back(w);
        }
    } else if (name == "commanded") {
        // On the floor until a client's setpoints or high-level commands fly it.
        c.type = TrajectoryConfig::Type::kCommanded;
        return r.object(j, ptr, {"type"});
    } else {
        return r.fail(ptr + "/type",
                      "must be one of hover, circle, waypoints, commanded, got \"" + name + "\"");
    }
    r.number(j, ptr, "altitude_m", c.altitude_m, 0.0, 10.0, true);
    r.number(j, ptr, "start_s", c.start_s, 0.0, 3600.0);
    r.number(j, ptr, "takeoff_s", c.takeoff_s, 0.0, 60.0, true);
    if (j.contains("land_s")) {
        double land = 0.0;
        if (r.number(j, ptr, "land_s", land, c.start_s + c.takeoff_s, 86400.0)) {
            c.land_s = land;
        }
    }
    return r.ok();
}

bool parse_fault(JsonReader& r, const json& j, const std::string& ptr, FaultInjection& f) {
    if (!j.is_object()) {
        return r.fail(ptr, "expected an object, got " + core::describe_json(j));
    }
    const auto type = j.find("type");
    const auto* name = type == j.end() ? nullptr : type->get_ptr<const std::string*>();
    const auto found = name == nullptr ? kFaultInjectionNames.end()
                                       : std::find(kFaultInjectionNames.begin(),
                                                   kFaultInjectionNames.end(), *name);
    if (found == kFaultInjectionNames.end()) {
        return r.fail(ptr + "/type",
                      "must be one of unbalance, motor_failure, deck_detach, sweep_noise, "
                      "lighthouse_outage, override, tumble, heading_noise, partial_outage, "
                      "user_check_stop, battery_sag");
    }
    f.type = static_cast<FaultInjection::Type>(found - kFaultInjectionNames.begin());
    std::int64_t prop = f.propeller;
    switch (f.type) {
        case FaultInjection::Type::kUnbalance:
            if (r.object(j, ptr, {"type", "at_s", "propeller", "mg_mm"}) &&
                r.require(j, ptr, "propeller") && r.require(j, ptr, "mg_mm")) {
                r.integer(j, ptr, "propeller", prop, 1, 4);
                r.number(j, ptr, "mg_mm", f.mg_mm, 0.0, 1e5);
            }
            break;
        case FaultInjection::Type::kMotorFailure:
            if (r.object(j, ptr, {"type", "at_s", "propeller"}) && r.require(j, ptr, "propeller")) {
                r.integer(j, ptr, "propeller", prop, 1, 4);
            }
            break;
        case FaultInjection::Type::kDeckDetach:
        case FaultInjection::Type::kUserCheckStop:
            r.object(j, ptr, {"type", "at_s"});
            break;
        case FaultInjection::Type::kSweepNoise:
            if (r.object(j, ptr,
                         {"type", "at_s", "trigger_y_m", "sigma_multiple", "duration_s",
                          "basestation"}) &&
                r.require(j, ptr, "sigma_multiple")) {
                r.number(j, ptr, "sigma_multiple", f.sigma_multiple, 0.0, 1000.0);
                if (j.contains("basestation")) {
                    std::int64_t b = 0;
                    r.integer(j, ptr, "basestation", b, 0, 1);
                    f.basestation = static_cast<int>(b);
                }
            }
            break;
        case FaultInjection::Type::kLighthouseOutage:
            r.object(j, ptr, {"type", "at_s", "trigger_y_m", "duration_s"});
            break;
        case FaultInjection::Type::kTumble:
            r.object(j, ptr, {"type", "at_s"});
            break;
        case FaultInjection::Type::kHeadingNoise:
            if (r.object(j, ptr, {"type", "at_s", "trigger_y_m", "sigma_multiple", "duration_s"}) &&
                r.require(j, ptr, "sigma_multiple")) {
                r.number(j, ptr, "sigma_multiple", f.sigma_multiple, 0.0, 1000.0);
            }
            break;
        case FaultInjection::Type::kPartialOutage:
            if (r.object(j, ptr, {"type", "at_s", "trigger_y_m", "basestation", "duration_s"}) &&
                r.require(j, ptr, "basestation")) {
                std::int64_t b = 0;
                r.integer(j, ptr, "basestation", b, 0, 1);
                f.basestation = static_cast<int>(b);
            }
            break;
        case FaultInjection::Type::kBatterySag:
            if (r.object(j, ptr, {"type", "at_s", "volts"}) && r.require(j, ptr, "volts")) {
                r.number(j, ptr, "volts", f.volts, 0.0, 4.0);
            }
            break;
        case FaultInjection::Type::kOverride:
            if (r.object(j, ptr, {"type", "at_s", "action", "reason"}) &&
                r.require(j, ptr, "action")) {
                const auto* a = j["action"].get_ptr<const std::string*>();
                const auto action = a == nullptr ? core::kActionNames.end()
                                                 : std::find(core::kActionNames.begin(),
                                                             core::kActionNames.end(), *a);
                if (action == core::kActionNames.end()) {
                    return r.fail(ptr + "/action",
                                  "must be one of none, alert, levelout, levelout_then_descent, "
                                  "descent, freefall");
                }
                f.action = static_cast<core::Action>(action - core::kActionNames.begin());
                r.name(j, ptr, "reason", f.reason, false);
            }
            break;
    }
    if (j.contains("trigger_y_m")) {
        double y = 0.0;
        if (r.number(j, ptr, "trigger_y_m", y, -100.0, 100.0)) {
            f.trigger_y_m = y;
        }
    }
    if (j.contains("duration_s")) {
        double d = 0.0;
        if (r.number(j, ptr, "duration_s", d, 0.0, 86400.0, true)) {
            f.duration_s = d;
        }
    }
    f.propeller = static_cast<int>(prop);
    r.number(j, ptr, "at_s", f.at_s, 0.0, 86400.0);
    return r.ok();
}

}  // namespace

ControlSetpoint setpoint_at(const TrajectoryConfig& c, double t) {
    ControlSetpoint sp;
    if (t < c.start_s || c.type == TrajectoryConfig::Type::kCommanded) {
        sp.motors_off = true;
        return sp;
    }
    const Eigen::Vector3d ground_start =
        c.type == TrajectoryConfig::Type::kWaypoints
            ? Eigen::Vector3d(c.waypoints.front().pos_m.x(), c.waypoints.front().pos_m.y(), 0.0)
        : c.type == TrajectoryConfig::Type::kCircle ? Eigen::Vector3d(c.radius_m, 0.0, 0.0)
                                                    : Eigen::Vector3d::Zero();
    const Eigen::Vector3d first = c.type == TrajectoryConfig::Type::kWaypoints
                                      ? c.waypoints.front().pos_m
                                      : Eigen::Vector3d(ground_start.x(), 0.0, c.altitude_m);
    const double climb_end = c.start_s + c.takeoff_s;
    if (t < climb_end) {
        const double k = smooth_ramp((t - c.start_s) / c.takeoff_s);
        sp.pos_m = ground_start + k * (first - ground_start);
        sp.vel_mps = (first - ground_start) / c.takeoff_s;
        return sp;
    }
    const double tau = t - climb_end;
    switch (c.type) {
        case TrajectoryConfig::Type::kHover:
        case TrajectoryConfig::Type::kCommanded:  // returned above: never flies on its own
            sp.pos_m = first;
            break;
        case TrajectoryConfig::Type::kCircle: {
            // Speed ramps linearly over ramp_s, then holds: arc length s(tau).
            const double v = c.speed_mps * smooth_ramp(tau / c.ramp_s);
            const double s = tau < c.ramp_s ? c.speed_mps * tau * tau / (2.0 * c.ramp_s)
                                            : c.speed_mps * (tau - c.ramp_s / 2.0);
            const double a = s / c.radius_m;
            sp.pos_m = {c.radius_m * std::cos(a), c.radius_m * std::sin(a), c.altitude_m};
            sp.vel_mps = {-v * std::sin(a), v * std::cos(a), 0.0};
            break;
        }
        case TrajectoryConfig::Type::kWaypoints: {
            const auto& w = c.waypoints;
            sp.pos_m = w.back().pos_m;
            sp.yaw_deg = w.back().yaw_deg;
            for (std::size_t i = 0; i + 1 < w.size(); ++i) {
                if (tau < w[i + 1].t_s) {
                    if (tau <= w[i].t_s) {
                        sp.pos_m = w[i].pos_m;
                        sp.yaw_deg = w[i].yaw_deg;
                        break;
                    }
                    const double dt = w[i + 1].t_s - w[i].t_s;
                    const double k = (tau - w[i].t_s) / dt;
                    sp.pos_m = w[i].pos_m + k * (w[i + 1].pos_m - w[i].pos_m);
                    sp.vel_mps = (w[i + 1].pos_m - w[i].pos_m) / dt;
                    sp.yaw_deg = w[i].yaw_deg + k * (w[i + 1].yaw_deg - w[i].yaw_deg);
                    break;
                }
            }
            break;
        }
    }
    if (c.land_s && t >= *c.land_s) {
        // Straight down from where the trajectory would be at the landing time.
        ControlSetpoint at_land =
            setpoint_at(TrajectoryConfig{c.type, c.altitude_m, c.radius_m, c.speed_mps, c.ramp_s,
                                         c.waypoints, c.start_s, c.takeoff_s, std::nullopt},
                        *c.land_s);
        const double z = at_land.pos_m.z() - kLandingSpeedMps * (t - *c.land_s);
        sp.pos_m = {at_land.pos_m.x(), at_land.pos_m.y(), std::max(z, 0.0)};
        sp.vel_mps = {0.0, 0.0, z > 0.0 ? -kLandingSpeedMps : 0.0};
        sp.motors_off = z < -0.3;  // a moment on the floor, then motors off
    }
    return sp;
}

std::optional<core::Strategy> parse_strategy(std::string_view name) {
    if (name == "kalman") {
        return core::Strategy::kKalman;
    }
    if (name == "acceleration") {
        return core::Strategy::kAcceleration;
    }
    if (name == "acceleration-zero" || name == "acceleration_zero") {
        return core::Strategy::kAccelerationZero;
    }
    if (name == "velocity-pwm" || name == "pwm") {
        return core::Strategy::kPwm;
    }
    return std::nullopt;
}

ScenarioResult parse_scenario(std::string_view text) {
    ScenarioResult result;
    auto doc = JsonReader::parse(text, result.error);
    if (!doc) {
        return result;
    }
    JsonReader r;
    Scenario s;
    if (r.object(*doc, "",
                 {"$schema", "vehicle", "duration_s", "seed", "trajectory", "imu", "decks",
                  "faults", "description", "strategy", "base_thrust", "base_thrust_fraction",
                  "descent_timeout_ms", "occlusion", "basestations", "user_counter", "payload_g",
                  "physics", "sweep_noise_ar1"})) {
        r.name(*doc, "", "vehicle", s.vehicle, false);
        if (s.vehicle.size() > 11) {
            r.fail("/vehicle", "must be at most 11 characters (the DDS key bound)");
        }
        r.number(*doc, "", "duration_s", s.duration_s, 0.0, 86400.0, true);
        r.number(*doc, "", "base_thrust", s.strategy.base_thrust, 0.0, 65535.0);
        r.number(*doc, "", "base_thrust_fraction", s.strategy.base_thrust_fraction, 0.0, 0.995);
        // Up to 10 g: the 34 g vehicle hovers at a command of 45 540 of 65 535 (0.12 N per
        // motor), and at 58 900 (90 %) with 10 g more, with little left to control with.
        r.number(*doc, "", "payload_g", s.payload_g, 0.0, 10.0);
        r.number(*doc, "", "sweep_noise_ar1", s.sweep_noise_ar1, 0.0, 0.99);
        r.duration_ms(*doc, "", "descent_timeout_ms", s.strategy.descent_timeout_us, 1);
        if (const auto it = doc->find("strategy"); it != doc->end()) {
            const auto* name = it->get_ptr<const std::string*>();
            const auto strategy = name != nullptr ? parse_strategy(*name) : std::nullopt;
            if (strategy) {
                s.strategy.strategy = *strategy;
            } else {
                r.fail("/strategy",
                       "must be kalman, acceleration, acceleration-zero or velocity-pwm, got " +
                           core::describe_json(*it));
            }
        }
        std::int64_t seed = 1;
        if (r.integer(*doc, "", "seed", seed, 0, std::numeric_limits<std::int64_t>::max())) {
            s.seed = static_cast<std::uint64_t>(seed);
        }
        std::int64_t decks = s.decks;
        if (r.integer(*doc, "", "decks", decks, 0, 16)) {
            s.decks = static_cast<int>(decks);
        }
        if (const auto it = doc->find("trajectory"); it != doc->end() && r.ok()) {
            parse_trajectory(r, *it, s.trajectory);
        }
        if (const auto it = doc->find("imu");
            it != doc->end() && r.ok() &&
            r.object(*it, "/imu", {"acc_noise_mps2", "gyro_noise_dps", "acc_bias_mps2"})) {
            r.number(*it, "/imu", "acc_noise_mps2", s.imu.acc_noise_mps2, 0.0, 100.0);
            r.number(*it, "/imu", "gyro_noise_dps", s.imu.gyro_noise_dps, 0.0, 1000.0);
            if (const auto b = it->find("acc_bias_mps2"); b != it->end()) {
                bounded_vec3(r, *b, "/imu/acc_bias_mps2", s.imu.acc_bias_mps2, -2.0, 2.0);
            }
        }
        if (const auto it = doc->find("physics");
            it != doc->end() && r.ok() &&
            r.object(*it, "/physics", {"drag_ns_per_m", "quadratic_drag_ns2_per_m2", "wind_mps"})) {
            if (const auto d = it->find("drag_ns_per_m"); d != it->end()) {
                Eigen::Vector3d v;
                if (bounded_vec3(r, *d, "/physics/drag_ns_per_m", v, 0.0, 0.1)) {
                    s.physics.drag_body_ns_per_m = v;
                }
            }
            if (const auto q = it->find("quadratic_drag_ns2_per_m2"); q != it->end()) {
                bounded_vec3(r, *q, "/physics/quadratic_drag_ns2_per_m2",
                             s.physics.quadratic_drag_ns2_per_m2, 0.0, 0.1);
            }
            if (const auto w = it->find("wind_mps"); w != it->end()) {
                bounded_vec3(r, *w, "/physics/wind_mps", s.physics.wind_mps, -10.0, 10.0);
            }
        }
        r.name(*doc, "", "user_counter", s.user_counter, false);
        if (const auto it = doc->find("basestations"); it != doc->end() && r.ok()) {
            if (!it->is_array() || it->size() != 2) {
                r.fail("/basestations",
                       "expected an array of the two stations, got " + core::describe_json(*it));
            }
            for (std::size_t i = 0; i < 2 && r.ok(); ++i) {
                const std::string ptr = "/basestations/" + std::to_string(i);
                const json& st = (*it)[i];
                StationPlacement p;
                if (!r.object(st, ptr, {"pos_m", "target_m"}) || !r.require(st, ptr, "pos_m") ||
                    !r.require(st, ptr, "target_m") ||
                    !vec3(r, st["pos_m"], ptr + "/pos_m", p.pos_m) ||
                    !vec3(r, st["target_m"], ptr + "/target_m", p.target_m)) {
                    break;
                }
                if ((p.target_m - p.pos_m).head<2>().norm() < 0.1) {
                    r.fail(ptr + "/target_m",
                           "must be at least 0.1 m away horizontally: a station is aimed across "
                           "the area, not straight down");
                    break;
                }
                s.basestations[i] = p;
            }
        }
        if (const auto it = doc->find("occlusion");
            it != doc->end() && r.ok() &&
            r.object(*it, "/occlusion", {"min_height_m", "area_m", "stations"})) {
            r.number(*it, "/occlusion", "min_height_m", s.occlusion.min_height_m, 0.0, 100.0);
            if (const auto st = it->find("stations"); st != it->end()) {
                bool good = st->is_array() && st->size() < 2;
                for (std::size_t i = 0; good && i < st->size(); ++i) {
                    good = (*st)[i].is_number_integer() && (*st)[i].get<std::int64_t>() >= 0 &&
                           (*st)[i].get<std::int64_t>() <= 1;
                    if (good) {
                        s.occlusion.stations[(*st)[i].get<std::size_t>()] = true;
                    }
                }
                if (!good) {
                    r.fail("/occlusion/stations",
                           "must be an array of at most one of the stations 0 and 1 (hiding "
                           "both is a total outage: use min_height_m or area_m), got " +
                               core::describe_json(*st));
                }
            }
            if (const auto a = it->find("area_m"); a != it->end()) {
                std::array<double, 4> box{};
                bool good = a->is_array() && a->size() == 4;
                for (std::size_t i = 0; good && i < 4; ++i) {
                    good = (*a)[i].is_number() && std::isfinite((*a)[i].get<double>());
                    box[i] = good ? (*a)[i].get<double>() : 0.0;
                }
                if (!good || box[0] >= box[1] || box[2] >= box[3]) {
                    r.fail("/occlusion/area_m",
                           "must be [x min, x max, y min, y max] in metres, each min below its "
                           "max");
                } else {
                    s.occlusion.area = box;
                }
            }
        }
        if (const auto it = doc->find("faults"); it != doc->end() && r.ok()) {
            if (!it->is_array()) {
                r.fail("/faults", "expected an array, got " + core::describe_json(*it));
            } else {
                for (std::size_t i = 0; i < it->size() && r.ok(); ++i) {
                    FaultInjection f;
                    if (parse_fault(r, (*it)[i], "/faults/" + std::to_string(i), f)) {
                        s.faults.push_back(f);
                    }
                }
            }
        }
        if (const auto dot = s.user_counter.find('.');
            r.ok() && !s.user_counter.empty() &&
            (dot == std::string::npos || dot == 0 || dot + 1 == s.user_counter.size() ||
             s.user_counter.find('.', dot + 1) != std::string::npos)) {
            r.fail("/user_counter", "must be group.name, as a log TOC names a variable");
        }
        for (std::size_t i = 0; i < s.faults.size() && r.ok(); ++i) {
            if (s.faults[i].type == FaultInjection::Type::kUserCheckStop &&
                s.user_counter.empty()) {
                r.fail("/faults/" + std::to_string(i) + "/type",
                       "user_check_stop needs the scenario's user_counter (the variable it stops)");
            }
        }
        if (const auto it = doc->find("description"); it != doc->end() && !it->is_string()) {
            r.fail("/description", "expected a string");
        }
    }
    if (!r.ok()) {
        result.error = r.error();
        return result;
    }
    result.scenario = std::move(s);
    return result;
}

}  // namespace cfguard::gateway::sim
