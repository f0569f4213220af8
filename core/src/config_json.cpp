// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/config_json.hpp"

#include "cfguard/core/json_reader.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <set>

namespace cfguard::core {

namespace {

using json = JsonReader::json;
using Reader = JsonReader;

bool parse_channel(Reader& r, const json& j, const std::string& ptr, ResidualChannelConfig& c) {
    if (!r.object(j, ptr, {"drift", "forgetting", "threshold", "run_test", "arl0_s"})) {
        return false;
    }
    r.number(j, ptr, "drift", c.cusum.drift, 0.0, 1e6);
    if (j.contains("arl0_s")) {
        double arl0 = 0.0;
        if (r.number(j, ptr, "arl0_s", arl0, 0.0, 1e12, true)) {
            c.arl0_s = arl0;
        }
    }
    r.number(j, ptr, "forgetting", c.cusum.forgetting, 0.0, 1.0);
    if (const auto it = j.find("threshold"); it != j.end()) {
        const std::string p = json_pointer_append(ptr, "threshold");
        if (r.object(*it, p, {"slope", "intercept"})) {
            r.number(*it, p, "slope", c.threshold.slope, 0.0, 1e6);
            r.number(*it, p, "intercept", c.threshold.intercept, 0.0, 1e9, true);
        }
    }
    if (const auto it = j.find("run_test"); it != j.end()) {
        const std::string p = json_pointer_append(ptr, "run_test");
        if (r.object(*it, p, {"violations", "window_ms"})) {
            std::int64_t n = c.violations;
            if (r.integer(*it, p, "violations", n, 1, RunTest::kMaxViolations)) {
                c.violations = static_cast<int>(n);
            }
            r.duration_ms(*it, p, "window_ms", c.window_us, 0);
        }
    }
    return r.ok();
}

bool parse_residual(Reader& r, const json& j, ResidualConfig& c) {
    const std::string ptr = "/residual";
    if (!r.object(j, ptr, {"velocity_filter", "clear_after_ms", "channels", "station_channel"})) {
        return false;
    }
    if (const auto it = j.find("velocity_filter"); it != j.end()) {
        const std::string p = ptr + "/velocity_filter";
        if (r.object(*it, p, {"cutoff_hz", "sample_hz"}) &&
            r.number(*it, p, "cutoff_hz", c.cutoff_hz, 0.0, 1e5, true) &&
            r.number(*it, p, "sample_hz", c.sample_hz, 0.0, 1e5, true) &&
            c.cutoff_hz >= c.sample_hz / 2.0) {
            r.fail(p + "/cutoff_hz", "must be below half of sample_hz (" +
                                         format_number(c.sample_hz / 2.0) + "), got " +
                                         format_number(c.cutoff_hz));
        }
    }
    r.duration_ms(j, ptr, "clear_after_ms", c.clear_after_us, 0);
    if (const auto it = j.find("channels"); it != j.end() && r.ok()) {
        const std::string p = ptr + "/channels";
        if (!it->is_object()) {
            return r.fail(p, "expected an object of channel names, got " + describe_json(*it));
        }
        c.channels.clear();
        for (const auto& [name, value] : it->items()) {
            const std::string cp = json_pointer_append(p, name);
            if (!Reader::valid_name(name)) {
                return r.fail(cp, "channel name must be 1 to 64 printable ASCII characters");
            }
            ResidualChannelConfig ch;
            ch.name = name;
            if (name == "heading") {  // thesis 5.1: heading needs 3 alarms within 250 ms
                ch.violations = 3;
                ch.window_us = 250000;
            }
            if (!parse_channel(r, value, cp, ch)) {
                return false;
            }
            c.channels.push_back(std::move(ch));
        }
    }
    if (const auto it = j.find("station_channel"); it != j.end() && r.ok()) {
        const std::string p = ptr + "/station_channel";
        if (it->is_string() && it->get_ref<const std::string&>().empty()) {
            c.station_channel.clear();  // off
        } else if (r.name(j, ptr, "station_channel", c.station_channel, false) &&
                   std::none_of(c.channels.begin(), c.channels.end(),
                                [&](const auto& ch) { return ch.name == c.station_channel; })) {
            return r.fail(p,
                          "must name one of the residual channels (or be \"\" for none), got "
                          "\"" +
                              c.station_channel + "\"");
        }
    }
    return r.ok();
}

bool parse_outage(Reader& r, const json& j, OutageConfig& c) {
    const std::string ptr = "/outage";
    if (!r.object(j, ptr, {"enabled", "timeout_ms", "evaluate_hz", "all_channels", "channels"})) {
        return false;
    }
    r.boolean(j, ptr, "enabled", c.enabled);
    r.duration_ms(j, ptr, "timeout_ms", c.timeout_us, 1);
    r.number(j, ptr, "evaluate_hz", c.evaluate_hz, 0.0, 1000.0, true);
    r.boolean(j, ptr, "all_channels", c.all_channels);
    if (const auto it = j.find("channels"); it != j.end() && r.ok()) {
        const std::string p = ptr + "/channels";
        if (!it->is_object()) {
            return r.fail(p, "expected an object of channel names, got " + describe_json(*it));
        }
        for (const auto& [name, value] : it->items()) {
            const std::string cp = json_pointer_append(p, name);
            if (!Reader::valid_name(name)) {
                return r.fail(cp, "channel name must be 1 to 64 printable ASCII characters");
            }
            OutageChannelConfig ch{name, c.timeout_us};
            if (!r.object(value, cp, {"timeout_ms"}) ||
                !r.duration_ms(value, cp, "timeout_ms", ch.timeout_us, 1)) {
                return false;
            }
            c.channels.push_back(std::move(ch));
        }
    }
    return r.ok();
}

bool parse_rule(Reader& r, const json& j, const std::string& ptr, UserRule& rule) {
    if (!j.is_object()) {
        return r.fail(ptr, "expected an object, got " + describe_json(j));
    }
    const auto kind_it = j.find("kind");
    if (kind_it == j.end()) {
        return r.fail(ptr + "/kind", "missing required key \"kind\"");
    }
    const auto* kind_name = kind_it->get_ptr<const std::string*>();
    const auto found = kind_name == nullptr ? kUserRuleKindNames.end()
                                            : std::find(kUserRuleKindNames.begin(),
                                                        kUserRuleKindNames.end(), *kind_name);
    if (found == kUserRuleKindNames.end()) {
        return r.fail(ptr + "/kind", "must be one of above, below, outside, watchdog, got " +
                                         describe_json(*kind_it));
    }
    rule.kind = static_cast<UserRuleKind>(found - kUserRuleKindNames.begin());
    switch (rule.kind) {
        case UserRuleKind::kAbove:
        case UserRuleKind::kBelow:
            if (r.object(j, ptr, {"name", "variable", "kind", "threshold"}) &&
                r.require(j, ptr, "threshold")) {
                r.number(j, ptr, "threshold", rule.threshold, -1e300, 1e300);
            }
            break;
        case UserRuleKind::kOutside:
            if (r.object(j, ptr, {"name", "variable", "kind", "lo", "hi"}) &&
                r.require(j, ptr, "lo") && r.require(j, ptr, "hi") &&
                r.number(j, ptr, "lo", rule.lo, -1e300, 1e300) &&
                r.number(j, ptr, "hi", rule.hi, -1e300, 1e300) && !(rule.lo < rule.hi)) {
                r.fail(ptr + "/hi", "must be greater than lo (" + format_number(rule.lo) + ")");
            }
            break;
        case UserRuleKind::kWatchdog:
            if (r.object(j, ptr, {"name", "variable", "kind", "timeout_ms"}) &&
                r.require(j, ptr, "timeout_ms")) {
                r.duration_ms(j, ptr, "timeout_ms", rule.timeout_us, 1);
            }
            break;
    }
    r.name(j, ptr, "name", rule.name, true);
    r.name(j, ptr, "variable", rule.variable, true);
    return r.ok();
}

bool parse_user_rules(Reader& r, const json& j, std::vector<UserRule>& rules) {
    const std::string ptr = "/user_rules";
    if (!j.is_array()) {
        return r.fail(ptr, "expected an array of rules, got " + describe_json(j));
    }
    std::set<std::string> names;
    for (std::size_t i = 0; i < j.size(); ++i) {
        const std::string p = ptr + "/" + std::to_string(i);
        UserRule rule;
        if (!parse_rule(r, j[i], p, rule)) {
            return false;
        }
        if (!names.insert(rule.name).second) {
            return r.fail(p + "/name", "duplicate rule name \"" + rule.name + "\"");
        }
        rules.push_back(std::move(rule));
    }
    return true;
}

/// A string naming one of `names`; its index goes to `out`.
template <typename E, std::size_t N>
bool enum_value(Reader& r, const json& j, const std::string& ptr,
                const std::array<std::string_view, N>& names, E& out) {
    const auto* text = j.get_ptr<const std::string*>();
    const auto found = text == nullptr ? names.end() : std::find(names.begin(), names.end(), *text);
    if (found == names.end()) {
        std::string list;
        for (const auto n : names) {
            list += (list.empty() ? "" : ", ") + std::string(n);
        }
        return r.fail(ptr, "must be one of " + list + ", got " + describe_json(j));
    }
    out = static_cast<E>(found - names.begin());
    return true;
}

bool parse_fleet(Reader& r, const json& j, const std::string& ptr, FleetConfig& c) {
    if (!r.object(j, ptr,
                  {"enabled", "links", "window_ms", "hold_ms", "noise_hold_ms", "min_vehicles",
                   "others_hold"})) {
        return false;
    }
    r.boolean(j, ptr, "enabled", c.enabled);
    r.boolean(j, ptr, "links", c.links);
    r.boolean(j, ptr, "others_hold", c.others_hold);
    r.duration_ms(j, ptr, "window_ms", c.window_us, 1);
    r.duration_ms(j, ptr, "hold_ms", c.hold_us, 0);
    r.duration_ms(j, ptr, "noise_hold_ms", c.noise_hold_us, 0);
    std::int64_t n = c.min_vehicles;
    r.integer(j, ptr, "min_vehicles", n, 2, FleetCorrelator::kMaxVehicles);
    c.min_vehicles = static_cast<int>(n);
    return r.ok();
}

bool parse_room(Reader& r, const json& j, const std::string& ptr, RoomConfig& c) {
    if (!r.object(j, ptr, {"enabled", "radius_m", "settle_ms"})) {
        return false;
    }
    r.boolean(j, ptr, "enabled", c.enabled);
    r.number(j, ptr, "radius_m", c.radius_m, 0.1, 10.0);
    std::int64_t settle_ms = c.settle_us / 1000;
    r.integer(j, ptr, "settle_ms", settle_ms, 0, 60000);
    c.settle_us = settle_ms * 1000;
    return r.ok();
}

bool parse_arbiter(Reader& r, const json& j, ArbiterConfig& c, DragObserverConfig& observer,
                   FleetConfig& fleet, RoomConfig& room) {
    const std::string ptr = "/arbiter";
    if (!r.object(j, ptr,
                  {"actions", "strategy", "release_hold_ms", "transition_timeout_ms", "a_max",
                   "descent_velocity", "max_z_velocity", "base_thrust_fraction", "base_thrust",
                   "descent_timeout_ms", "descent_timeout_margin", "velocity_observer", "fleet",
                   "make_room"})) {
        return false;
    }
    if (const auto it = j.find("actions"); it != j.end()) {
        const std::string p = ptr + "/actions";
        if (!it->is_object()) {
            return r.fail(p, "expected an object of fault kinds, got " + describe_json(*it));
        }
        for (const auto& [kind, value] : it->items()) {
            const std::string kp = json_pointer_append(p, kind);
            if (!Reader::valid_name(kind)) {
                return r.fail(kp, "fault kind must be 1 to 64 printable ASCII characters");
            }
            Action action{};
            if (!enum_value(r, value, kp, kActionNames, action)) {
                return false;
            }
            if (kind == "default") {
                c.default_action = action;
                continue;
            }
            // An init-capture: clang before 16 cannot capture a structured binding.
            auto rule = std::find_if(
                c.actions.begin(), c.actions.end(),
                [&name = kind](const ArbiterConfig::Rule& x) { return x.kind == name; });
            if (rule == c.actions.end()) {
                c.actions.push_back({kind, action});
            } else {
                rule->action = action;
            }
        }
    }
    if (const auto it = j.find("strategy"); it != j.end()) {
        enum_value(r, *it, ptr + "/strategy", kStrategyNames, c.strategy.strategy);
    }
    r.duration_ms(j, ptr, "release_hold_ms", c.release_hold_us, 0);
    r.duration_ms(j, ptr, "transition_timeout_ms", c.transition_timeout_us, 1);
    r.number(j, ptr, "a_max", c.strategy.a_max_mps2, 0.0, 100.0, true);
    if (j.contains("max_z_velocity")) {
        return r.fail(ptr + "/max_z_velocity",
                      "is now descent_velocity: the Kalman strategy descends in z velocity mode "
                      "at that speed (docs/arbiter.md)");
    }
    r.number(j, ptr, "descent_velocity", c.strategy.descent_velocity_mps, 0.0, 5.0, true);
    r.number(j, ptr, "base_thrust_fraction", c.strategy.base_thrust_fraction, 0.0, 0.995);
    r.number(j, ptr, "base_thrust", c.strategy.base_thrust, 0.0, 65535.0);
    r.duration_ms(j, ptr, "descent_timeout_ms", c.strategy.descent_timeout_us, 1);
    r.number(j, ptr, "descent_timeout_margin", c.strategy.descent_timeout_margin, 0.0, 10.0);
    if (const auto it = j.find("velocity_observer"); it != j.end() && r.ok()) {
        const std::string p = ptr + "/velocity_observer";
        DragObserverConfig& o = observer;
        if (!r.object(*it, p, {"enabled", "memory_s", "filter_tau_s", "error_bandwidth_hz"})) {
            return false;
        }
        r.boolean(*it, p, "enabled", o.enabled);
        r.number(*it, p, "memory_s", o.memory_s, 1.0, 3600.0);
        r.number(*it, p, "filter_tau_s", o.filter_tau_s, 0.0, 1.0);
        r.number(*it, p, "error_bandwidth_hz", o.error_bandwidth_hz, 0.0, 20.0, true);
    }
    if (const auto it = j.find("fleet"); it != j.end() && r.ok()) {
        parse_fleet(r, *it, ptr + "/fleet", fleet);
    }
    if (const auto it = j.find("make_room"); it != j.end() && r.ok()) {
        parse_room(r, *it, ptr + "/make_room", room);
    }
    return r.ok();
}

bool parse_unbalance(Reader& r, const json& j, UnbalanceConfig& c) {
    const std::string ptr = "/unbalance";
    if (!r.object(
            j, ptr,
            {"rate_hz", "highpass_hz", "mass_kg", "kf", "delta0_mg_mm", "sigma_d0_mps2", "p0_delta",
             "p0_noise", "q_delta", "q_noise", "r_rel", "flag_mg_mm", "flag_ratio"})) {
        return false;
    }
    r.number(j, ptr, "rate_hz", c.rate_hz, 50.0, 5000.0);
    if (r.number(j, ptr, "highpass_hz", c.highpass_hz, 0.0, 1e4, true) &&
        c.highpass_hz >= c.rate_hz / 2.0) {
        r.fail(ptr + "/highpass_hz", "must be below half of rate_hz (" +
                                         format_number(c.rate_hz / 2.0) + "), got " +
                                         format_number(c.highpass_hz));
    }
    r.number(j, ptr, "mass_kg", c.mass_kg, 0.0, 10.0, true);
    r.number(j, ptr, "kf", c.kf, 0.0, 1.0, true);
    r.number(j, ptr, "delta0_mg_mm", c.delta0_mg_mm, 0.0, 1e6, true);
    r.number(j, ptr, "sigma_d0_mps2", c.sigma_d0_mps2, 0.0, 100.0, true);
    r.number(j, ptr, "p0_delta", c.p0_delta, 0.0, 100.0, true);
    r.number(j, ptr, "p0_noise", c.p0_noise, 0.0, 100.0, true);
    r.number(j, ptr, "q_delta", c.q_delta, 0.0, 10.0);
    r.number(j, ptr, "q_noise", c.q_noise, 0.0, 10.0);
    r.number(j, ptr, "r_rel", c.r_rel, 0.0, 100.0, true);
    r.number(j, ptr, "flag_mg_mm", c.flag_mg_mm, 0.0, 1e6, true);
    r.number(j, ptr, "flag_ratio", c.flag_ratio, 1.0, 1000.0);
    return r.ok();
}

}  // namespace

std::string json_pointer_append(const std::string& base, std::string_view token) {
    std::string out = base;
    out += '/';
    for (const char c : token) {
        if (c == '~') {
            out += "~0";
        } else if (c == '/') {
            out += "~1";
        } else {
            out += c;
        }
    }
    return out;
}

Config default_config() {
    return {default_detector_config(),
            default_arbiter_config(),
            UnbalanceConfig{},
            DragObserverConfig{},
            FleetConfig{},
            RoomConfig{}};
}

ConfigResult parse_config(std::string_view text) {
    ConfigResult result;
    auto doc_or = JsonReader::parse(text, result.error);
    if (!doc_or) {
        return result;
    }
    const json& doc = *doc_or;
    Reader r;
    Config all = default_config();
    DetectorConfig& config = all.detect;
    if (r.object(doc, "",
                 {"$schema", "$comment", "residual", "outage", "deck", "user_rules", "arbiter",
                  "unbalance"})) {
        if (const auto it = doc.find("$schema"); it != doc.end() && !it->is_string()) {
            r.fail("/$schema", "expected a string, got " + describe_json(*it));
        }
        if (const auto it = doc.find("residual"); it != doc.end() && r.ok()) {
            parse_residual(r, *it, config.residual);
        }
        if (const auto it = doc.find("outage"); it != doc.end() && r.ok()) {
            parse_outage(r, *it, config.outage);
        }
        if (const auto it = doc.find("deck"); it != doc.end() && r.ok()) {
            if (r.object(*it, "/deck", {"enabled", "stuck_timeout_s"})) {
                r.boolean(*it, "/deck", "enabled", config.deck.enabled);
                r.number(*it, "/deck", "stuck_timeout_s", config.deck.stuck_timeout_s, 0.1, 60.0);
            }
        }
        if (const auto it = doc.find("user_rules"); it != doc.end() && r.ok()) {
            parse_user_rules(r, *it, config.user_rules);
        }
        if (const auto it = doc.find("arbiter"); it != doc.end() && r.ok()) {
            parse_arbiter(r, *it, all.arbiter, all.velocity_observer, all.fleet, all.room);
        }
        if (const auto it = doc.find("unbalance"); it != doc.end() && r.ok()) {
            parse_unbalance(r, *it, all.unbalance);
        }
    }
    if (!r.ok()) {
        result.error = r.error();
        return result;
    }
    result.config = std::move(all);
    return result;
}

}  // namespace cfguard::core
