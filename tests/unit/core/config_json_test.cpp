// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/config_json.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

using ::testing::HasSubstr;

ConfigError error_of(const char* text) {
    const auto r = parse_config(text);
    EXPECT_FALSE(r.config.has_value()) << "expected an error for " << text;
    return r.error;
}

TEST(ConfigJson, EmptyObjectGivesDefaults) {
    const auto r = parse_config("{}");
    ASSERT_TRUE(r.config);
    const auto& c = r.config->detect;
    ASSERT_EQ(c.residual.channels.size(), 2u);
    EXPECT_EQ(c.residual.channels[0].name, "sweep");
    EXPECT_EQ(c.residual.channels[0].violations, 2);
    EXPECT_EQ(c.residual.channels[0].window_us, 150000);
    EXPECT_EQ(c.residual.channels[1].name, "heading");
    EXPECT_EQ(c.residual.channels[1].violations, 3);
    EXPECT_EQ(c.residual.channels[1].window_us, 250000);
    EXPECT_DOUBLE_EQ(c.residual.cutoff_hz, 0.3);
    EXPECT_DOUBLE_EQ(c.residual.sample_hz, 100.0);
    EXPECT_EQ(c.residual.clear_after_us, 1000000);
    EXPECT_EQ(c.outage.timeout_us, 1100000);
    EXPECT_DOUBLE_EQ(c.outage.evaluate_hz, 20.0);
    EXPECT_TRUE(c.deck.enabled);
    EXPECT_TRUE(c.user_rules.empty());
}

TEST(ConfigJson, Arl0EvidenceIsReadPerChannelAndMustBePositive) {
    const auto r = parse_config(
        R"({"$comment": ["from cfguard tune"], "residual": {"channels": {"sweep": {"arl0_s": 3948.5}, "heading": {}}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << " " << r.error.reason;
    EXPECT_EQ(r.config->detect.residual.channels[0].arl0_s, 3948.5);
    EXPECT_FALSE(r.config->detect.residual.channels[1].arl0_s);
    EXPECT_EQ(arl0_of(r.config->detect.residual, "sweep"), 3948.5);
    EXPECT_FALSE(arl0_of(r.config->detect.residual, "heading"));
    EXPECT_FALSE(arl0_of(r.config->detect.residual, "nonesuch"));
    const auto bad = parse_config(R"({"residual": {"channels": {"sweep": {"arl0_s": 0}}}})");
    ASSERT_FALSE(bad.config);
    EXPECT_EQ(bad.error.pointer, "/residual/channels/sweep/arl0_s");
}

TEST(ConfigJson, IssueExampleResidualSectionParses) {
    const auto r = parse_config(R"({"residual": {
        "velocity_filter": {"cutoff_hz": 0.3, "sample_hz": 100}, "clear_after_ms": 1000,
        "channels": {"sweep": {"drift": 2.0, "forgetting": 0.95,
                               "threshold": {"slope": 6.0, "intercept": 30.0},
                               "run_test": {"violations": 2, "window_ms": 150}},
                     "heading": {"drift": 3.5}}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    const auto& ch = r.config->detect.residual.channels;
    ASSERT_EQ(ch.size(), 2u);
    // Channels keep the order of the document.
    EXPECT_EQ(ch[0].name, "sweep");
    EXPECT_DOUBLE_EQ(ch[0].cusum.forgetting, 0.95);
    EXPECT_DOUBLE_EQ(ch[0].threshold.slope, 6.0);
    EXPECT_EQ(ch[1].name, "heading");
    EXPECT_DOUBLE_EQ(ch[1].cusum.drift, 3.5);
    EXPECT_EQ(ch[1].violations, 3);  // heading keeps its thesis run test
}

TEST(ConfigJson, ChannelsListReplacesDefaults) {
    const auto r = parse_config(R"({"residual": {"channels": {"sweep": {}}}})");
    ASSERT_TRUE(r.config);
    ASSERT_EQ(r.config->detect.residual.channels.size(), 1u);
}

TEST(ConfigJson, SyntaxErrorNamesLineAndColumn) {
    const auto e = error_of("{\n  \"residual\": {,}\n}");
    EXPECT_EQ(e.pointer, "");
    EXPECT_THAT(e.reason, HasSubstr("syntax error at line 2, column 16"));
}

TEST(ConfigJson, ANumberBeyondADoubleIsAnErrorNotACrash) {
    // Found by loaders_fuzz: the JSON parser reports 1e999 as out of range, not as a syntax
    // error, and that escaped as an exception.
    const auto e = error_of(R"({"residual": {"clear_after_ms": 1e999}})");
    EXPECT_EQ(e.pointer, "");
    EXPECT_THAT(e.reason, HasSubstr("not valid JSON"));
    EXPECT_THAT(e.reason, HasSubstr("number overflow parsing '1e999'"));
}

TEST(ConfigJson, UnknownKeyIsRejectedWithItsPointer) {
    const auto e = error_of(R"({"residual": {"channels": {"sweep": {"drfit": 2}}}})");
    EXPECT_EQ(e.pointer, "/residual/channels/sweep/drfit");
    EXPECT_THAT(e.reason, HasSubstr("unknown key \"drfit\""));
    EXPECT_EQ(error_of(R"({"detectors": {}})").pointer, "/detectors");
}

TEST(ConfigJson, WrongTypeIsRejected) {
    const auto e = error_of(R"({"residual": {"channels": {"sweep": {"drift": "2.0"}}}})");
    EXPECT_EQ(e.pointer, "/residual/channels/sweep/drift");
    EXPECT_THAT(e.reason, HasSubstr("expected a number"));
    EXPECT_EQ(error_of(R"({"outage": {"enabled": 1}})").pointer, "/outage/enabled");
    EXPECT_EQ(error_of(R"({"residual": []})").pointer, "/residual");
    EXPECT_EQ(error_of(R"([1, 2])").pointer, "");
    EXPECT_EQ(error_of(R"({"user_rules": {}})").pointer, "/user_rules");
}

TEST(ConfigJson, IntegerFieldsRejectFractions) {
    const auto e = error_of(R"({"residual": {"channels": {"sweep": {"run_test":
        {"window_ms": 150.5}}}}})");
    EXPECT_EQ(e.pointer, "/residual/channels/sweep/run_test/window_ms");
    EXPECT_THAT(e.reason, HasSubstr("expected an integer"));
}

TEST(ConfigJson, OutOfRangeValuesAreRejected) {
    EXPECT_EQ(error_of(R"({"residual": {"channels": {"sweep": {"drift": -1}}}})").pointer,
              "/residual/channels/sweep/drift");
    EXPECT_EQ(error_of(R"({"residual": {"channels": {"sweep": {"forgetting": 1.5}}}})").pointer,
              "/residual/channels/sweep/forgetting");
    EXPECT_EQ(error_of(R"({"residual": {"channels": {"sweep": {"threshold": {"intercept": 0}}}}})")
                  .pointer,
              "/residual/channels/sweep/threshold/intercept");
    EXPECT_EQ(error_of(R"({"residual": {"channels": {"sweep": {"run_test": {"violations": 0}}}}})")
                  .pointer,
              "/residual/channels/sweep/run_test/violations");
    EXPECT_EQ(error_of(R"({"residual": {"channels": {"sweep": {"run_test": {"violations": 33}}}}})")
                  .pointer,
              "/residual/channels/sweep/run_test/violations");
    EXPECT_EQ(error_of(R"({"outage": {"timeout_ms": 0}})").pointer, "/outage/timeout_ms");
    EXPECT_EQ(error_of(R"({"outage": {"evaluate_hz": 0}})").pointer, "/outage/evaluate_hz");
    EXPECT_EQ(error_of(R"({"outage": {"timeout_ms": 18446744073709551615}})").pointer,
              "/outage/timeout_ms");
}

TEST(ConfigJson, VelocityObserverIsReadAndItsBadValuesNamed) {
    const auto r = parse_config(
        R"({"arbiter": {"velocity_observer": {"enabled": false, "memory_s": 60,
            "filter_tau_s": 0.1, "error_bandwidth_hz": 0.5}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    const DragObserverConfig& o = r.config->velocity_observer;
    EXPECT_FALSE(o.enabled);
    EXPECT_DOUBLE_EQ(o.memory_s, 60.0);
    EXPECT_DOUBLE_EQ(o.filter_tau_s, 0.1);
    EXPECT_DOUBLE_EQ(o.error_bandwidth_hz, 0.5);
    EXPECT_TRUE(parse_config("{}").config->velocity_observer.enabled);  // on by default
    EXPECT_EQ(error_of(R"({"arbiter": {"velocity_observer": {"enable": true}}})").pointer,
              "/arbiter/velocity_observer/enable");
    EXPECT_EQ(error_of(R"({"arbiter": {"velocity_observer": {"error_bandwidth_hz": 0}}})").pointer,
              "/arbiter/velocity_observer/error_bandwidth_hz");
    EXPECT_EQ(error_of(R"({"arbiter": {"velocity_observer": {"memory_s": 0.5}}})").pointer,
              "/arbiter/velocity_observer/memory_s");
    EXPECT_EQ(error_of(R"({"arbiter": {"velocity_observer": []}})").pointer,
              "/arbiter/velocity_observer");
}

TEST(ConfigJson, FleetIsReadAndItsBadValuesNamed) {
    const auto r = parse_config(
        R"({"arbiter": {"fleet": {"enabled": false, "links": true, "window_ms": 500,
            "hold_ms": 0, "min_vehicles": 3}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    EXPECT_FALSE(r.config->fleet.enabled);
    EXPECT_TRUE(r.config->fleet.links);
    EXPECT_EQ(r.config->fleet.window_us, 500000);
    EXPECT_EQ(r.config->fleet.hold_us, 0);
    EXPECT_EQ(r.config->fleet.min_vehicles, 3);
    const FleetConfig defaults = parse_config("{}").config->fleet;
    EXPECT_TRUE(defaults.enabled);  // on by default: 2 vehicles within 2 s
    EXPECT_FALSE(defaults.links);
    EXPECT_EQ(defaults.window_us, 2000000);
    EXPECT_EQ(defaults.hold_us, 3000000);
    EXPECT_EQ(defaults.min_vehicles, 2);
    EXPECT_EQ(parse_config("{}").config->arbiter.action_for("station_down"), Action::kDescent);
    EXPECT_EQ(parse_config("{}").config->arbiter.action_for("radio_down"), Action::kAlert);
    EXPECT_EQ(parse_config("{}").config->arbiter.action_for("gateway_down"), Action::kAlert);
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"min_vehicles": 1}}})").pointer,
              "/arbiter/fleet/min_vehicles");
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"min_vehicles": 129}}})").pointer,
              "/arbiter/fleet/min_vehicles");
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"window_ms": 0}}})").pointer,
              "/arbiter/fleet/window_ms");
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"window_ms": 3600001}}})").pointer,
              "/arbiter/fleet/window_ms");
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"hold_ms": -1}}})").pointer,
              "/arbiter/fleet/hold_ms");
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"window": 5}}})").pointer,
              "/arbiter/fleet/window");
}

TEST(ConfigJson, OthersHoldIsOffByDefaultReadAndItsBadValueNamed) {
    EXPECT_FALSE(parse_config("{}").config->fleet.others_hold);
    EXPECT_EQ(parse_config("{}").config->arbiter.action_for("fleet_hold"), Action::kLevelout);
    const auto r = parse_config(R"({"arbiter": {"fleet": {"others_hold": true}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    EXPECT_TRUE(r.config->fleet.others_hold);
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"others_hold": 1}}})").pointer,
              "/arbiter/fleet/others_hold");
}

TEST(ConfigJson, TheStationChannelIsTheSweepByDefaultMayBeOffAndMustNameAChannel) {
    const auto d = parse_config("{}").config;
    EXPECT_EQ(d->detect.residual.station_channel, "sweep");
    EXPECT_EQ(d->fleet.noise_hold_us, 1000000);
    EXPECT_EQ(d->arbiter.action_for("station_noise"), Action::kAlert);
    EXPECT_EQ(d->arbiter.action_for("station_degraded"), Action::kAlert);
    const auto off = parse_config(R"({"residual": {"station_channel": ""}})");
    ASSERT_TRUE(off.config) << off.error.pointer << ": " << off.error.reason;
    EXPECT_TRUE(off.config->detect.residual.station_channel.empty());
    const auto heading = parse_config(R"({"residual": {"station_channel": "heading"}})");
    ASSERT_TRUE(heading.config) << heading.error.reason;
    EXPECT_EQ(heading.config->detect.residual.station_channel, "heading");
    EXPECT_EQ(error_of(R"({"residual": {"station_channel": "tof"}})").pointer,
              "/residual/station_channel");
    EXPECT_EQ(error_of(R"({"residual": {"station_channel": 1}})").pointer,
              "/residual/station_channel");
    // A lab's own channel list without the sweep is still a valid file: nothing is split.
    const auto own = parse_config(R"({"residual": {"channels": {"tof": {}}}})");
    ASSERT_TRUE(own.config) << own.error.pointer << ": " << own.error.reason;
    const auto hold = parse_config(R"({"arbiter": {"fleet": {"noise_hold_ms": 0}}})");
    ASSERT_TRUE(hold.config);
    EXPECT_EQ(hold.config->fleet.noise_hold_us, 0);
    EXPECT_EQ(error_of(R"({"arbiter": {"fleet": {"noise_hold_ms": -1}}})").pointer,
              "/arbiter/fleet/noise_hold_ms");
}

TEST(ConfigJson, MakeRoomIsOffByDefaultReadAndItsBadValuesNamed) {
    const RoomConfig defaults = parse_config("{}").config->room;
    EXPECT_FALSE(defaults.enabled);
    EXPECT_EQ(defaults.radius_m, 1.0);
    EXPECT_EQ(defaults.settle_us, 1000000);
    EXPECT_EQ(parse_config("{}").config->arbiter.action_for("make_room"), Action::kLevelout);
    const auto r = parse_config(
        R"({"arbiter": {"make_room": {"enabled": true, "radius_m": 0.6, "settle_ms": 0}}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    EXPECT_TRUE(r.config->room.enabled);
    EXPECT_EQ(r.config->room.radius_m, 0.6);
    EXPECT_EQ(r.config->room.settle_us, 0);
    EXPECT_EQ(error_of(R"({"arbiter": {"make_room": {"radius_m": 0.05}}})").pointer,
              "/arbiter/make_room/radius_m");
    EXPECT_EQ(error_of(R"({"arbiter": {"make_room": {"radius_m": 10.5}}})").pointer,
              "/arbiter/make_room/radius_m");
    EXPECT_EQ(error_of(R"({"arbiter": {"make_room": {"settle_ms": 60001}}})").pointer,
              "/arbiter/make_room/settle_ms");
    EXPECT_EQ(error_of(R"({"arbiter": {"make_room": {"enabled": "yes"}}})").pointer,
              "/arbiter/make_room/enabled");
    EXPECT_EQ(error_of(R"({"arbiter": {"make_room": {"radius": 1}}})").pointer,
              "/arbiter/make_room/radius");
}

TEST(ConfigJson, CutoffMustBeBelowNyquist) {
    const auto e =
        error_of(R"({"residual": {"velocity_filter": {"cutoff_hz": 50, "sample_hz": 100}}})");
    EXPECT_EQ(e.pointer, "/residual/velocity_filter/cutoff_hz");
    EXPECT_THAT(e.reason, HasSubstr("below half of sample_hz"));
}

TEST(ConfigJson, PointerTokensAreEscaped) {
    const auto e = error_of(R"({"residual": {"channels": {"a/b~c": {"x": 1}}}})");
    EXPECT_EQ(e.pointer, "/residual/channels/a~1b~0c/x");
}

TEST(ConfigJson, UserRulesOfEveryKindParse) {
    const auto r = parse_config(R"({"user_rules": [
        {"name": "hot", "variable": "myDeck.temp", "kind": "above", "threshold": 60},
        {"name": "cold", "variable": "myDeck.temp", "kind": "below", "threshold": -5.5},
        {"name": "band", "variable": "pm.vbat", "kind": "outside", "lo": 3.0, "hi": 4.3},
        {"name": "alive", "variable": "myDeck.counter", "kind": "watchdog", "timeout_ms": 500}]})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    const auto& rules = r.config->detect.user_rules;
    ASSERT_EQ(rules.size(), 4u);
    EXPECT_EQ(rules[1].kind, UserRuleKind::kBelow);
    EXPECT_DOUBLE_EQ(rules[1].threshold, -5.5);
    EXPECT_DOUBLE_EQ(rules[2].hi, 4.3);
    EXPECT_EQ(rules[3].timeout_us, 500000);
}

TEST(ConfigJson, UserRuleErrors) {
    EXPECT_EQ(
        error_of(R"({"user_rules": [{"name": "a", "variable": "v", "kind": "above"}]})").pointer,
        "/user_rules/0/threshold");
    EXPECT_EQ(
        error_of(R"({"user_rules": [{"name": "a", "variable": "v", "kind": "near"}]})").pointer,
        "/user_rules/0/kind");
    EXPECT_EQ(error_of(R"({"user_rules": [{"name": "a", "variable": "v", "kind": "above",
                                          "threshold": 1, "lo": 0}]})")
                  .pointer,
              "/user_rules/0/lo");
    EXPECT_EQ(error_of(R"({"user_rules": [{"name": "a", "variable": "v", "kind": "outside",
                                          "lo": 2, "hi": 1}]})")
                  .pointer,
              "/user_rules/0/hi");
    EXPECT_EQ(
        error_of(R"({"user_rules": [{"variable": "v", "kind": "below", "threshold": 1}]})").pointer,
        "/user_rules/0/name");
    EXPECT_EQ(error_of(R"({"user_rules": [
        {"name": "a", "variable": "v", "kind": "below", "threshold": 1},
        {"name": "a", "variable": "w", "kind": "below", "threshold": 1}]})")
                  .pointer,
              "/user_rules/1/name");
    EXPECT_EQ(error_of(R"({"user_rules": [{"name": "", "variable": "v", "kind": "below",
                                          "threshold": 1}]})")
                  .pointer,
              "/user_rules/0/name");
}

TEST(ConfigJson, OutageChannelsAndDeck) {
    const auto r = parse_config(
        R"({"outage": {"all_channels": false, "channels": {"sweep": {"timeout_ms": 800}}},
            "deck": {"enabled": false}})");
    ASSERT_TRUE(r.config);
    EXPECT_FALSE(r.config->detect.outage.all_channels);
    ASSERT_EQ(r.config->detect.outage.channels.size(), 1u);
    EXPECT_EQ(r.config->detect.outage.channels[0].timeout_us, 800000);
    EXPECT_FALSE(r.config->detect.deck.enabled);
    EXPECT_EQ(error_of(R"({"outage": {"channels": {"sweep": {"timeout": 800}}}})").pointer,
              "/outage/channels/sweep/timeout");
    EXPECT_EQ(error_of(R"({"deck": {"enabled": true, "count": 2}})").pointer, "/deck/count");
    const auto stuck = parse_config(R"({"deck": {"stuck_timeout_s": 2.5}})");
    ASSERT_TRUE(stuck.config);
    EXPECT_DOUBLE_EQ(stuck.config->detect.deck.stuck_timeout_s, 2.5);
    EXPECT_DOUBLE_EQ(parse_config("{}").config->detect.deck.stuck_timeout_s, 1.0);
    EXPECT_EQ(error_of(R"({"deck": {"stuck_timeout_s": 0.05}})").pointer, "/deck/stuck_timeout_s");
}

}  // namespace
}  // namespace cfguard::core

namespace cfguard::core {
namespace {

TEST(ConfigJson, ArbiterSectionMergesActionsOverDefaults) {
    const auto r = parse_config(R"({"arbiter": {"actions": {"run_test": "freefall",
        "gps_glitch": "levelout", "default": "none"}, "strategy": "acceleration_zero",
        "release_hold_ms": 800, "base_thrust": 30000, "descent_timeout_margin": 0.25,
        "descent_velocity": 0.45, "base_thrust_fraction": 0.97}})");
    ASSERT_TRUE(r.config) << r.error.pointer << ": " << r.error.reason;
    const auto& a = r.config->arbiter;
    EXPECT_EQ(a.action_for("run_test"), Action::kFreefall);
    EXPECT_EQ(a.action_for("gps_glitch"), Action::kLevelout);
    EXPECT_EQ(a.action_for("scalar_freq"), Action::kDescent);  // default kept
    EXPECT_EQ(a.action_for("anything_else"), Action::kNone);
    EXPECT_EQ(a.strategy.strategy, Strategy::kAccelerationZero);
    EXPECT_EQ(a.release_hold_us, 800000);
    EXPECT_DOUBLE_EQ(a.strategy.base_thrust, 30000.0);
    EXPECT_DOUBLE_EQ(a.strategy.descent_timeout_margin, 0.25);
    EXPECT_DOUBLE_EQ(a.strategy.descent_velocity_mps, 0.45);
    EXPECT_DOUBLE_EQ(a.strategy.base_thrust_fraction, 0.97);
    // 0 turns the relative base thrust off.
    const auto off = parse_config(R"({"arbiter": {"base_thrust_fraction": 0}})");
    ASSERT_TRUE(off.config);
    EXPECT_DOUBLE_EQ(off.config->arbiter.strategy.base_thrust_fraction, 0.0);
}

TEST(ConfigJson, ArbiterErrors) {
    EXPECT_EQ(parse_config(R"({"arbiter": {"actions": {"run_test": "land"}}})").error.pointer,
              "/arbiter/actions/run_test");
    EXPECT_EQ(parse_config(R"({"arbiter": {"strategy": "magic"}})").error.pointer,
              "/arbiter/strategy");
    EXPECT_EQ(parse_config(R"({"arbiter": {"base_thrust": 70000}})").error.pointer,
              "/arbiter/base_thrust");
    // A fraction of 1 would not sink; above 0.995 the sink is too slow to model.
    EXPECT_EQ(parse_config(R"({"arbiter": {"base_thrust_fraction": 1.0}})").error.pointer,
              "/arbiter/base_thrust_fraction");
    EXPECT_EQ(parse_config(R"({"arbiter": {"base_thrust_fraction": -0.5}})").error.pointer,
              "/arbiter/base_thrust_fraction");
    EXPECT_EQ(parse_config(R"({"arbiter": {"descent_velocity": 0}})").error.pointer,
              "/arbiter/descent_velocity");
    EXPECT_EQ(parse_config(R"({"arbiter": {"descent_velocity": 5.5}})").error.pointer,
              "/arbiter/descent_velocity");
    // The key it replaced names its successor instead of a bare "unknown key".
    const auto renamed = parse_config(R"({"arbiter": {"max_z_velocity": 1.0}})").error;
    EXPECT_EQ(renamed.pointer, "/arbiter/max_z_velocity");
    EXPECT_NE(renamed.reason.find("descent_velocity"), std::string::npos) << renamed.reason;
    EXPECT_EQ(parse_config(R"({"arbiter": {"descent_timeout_margin": -0.1}})").error.pointer,
              "/arbiter/descent_timeout_margin");
    EXPECT_EQ(parse_config(R"({"arbiter": {"transition_timeout_ms": 0}})").error.pointer,
              "/arbiter/transition_timeout_ms");
    EXPECT_EQ(parse_config(R"({"arbiter": {"action": {}}})").error.pointer, "/arbiter/action");
}

TEST(ConfigJson, UnbalanceSection) {
    const auto r = parse_config(R"({"unbalance": {"rate_hz": 1000, "flag_mg_mm": 200}})");
    ASSERT_TRUE(r.config);
    EXPECT_DOUBLE_EQ(r.config->unbalance.rate_hz, 1000.0);
    EXPECT_DOUBLE_EQ(r.config->unbalance.flag_mg_mm, 200.0);
    EXPECT_EQ(parse_config(R"({"unbalance": {"rate_hz": 10}})").error.pointer,
              "/unbalance/rate_hz");
    EXPECT_EQ(parse_config(R"({"unbalance": {"highpass_hz": 300}})").error.pointer,
              "/unbalance/highpass_hz");
    EXPECT_EQ(parse_config(R"({"unbalance": {"flag_ratio": 0.5}})").error.pointer,
              "/unbalance/flag_ratio");
    EXPECT_EQ(parse_config(R"({"unbalance": {"kf": -1}})").error.pointer, "/unbalance/kf");
}

}  // namespace
}  // namespace cfguard::core
