// SPDX-License-Identifier: Apache-2.0
// The DDS services on their messages without a participant: the detector, arbiter and
// unbalance adapters, time ordering, the
// gateway's conversions.
#include <gtest/gtest.h>

#include <algorithm>

#include "arbiter_adapter.hpp"
#include "cfguard/core/config_json.hpp"
#include "detector_adapter.hpp"
#include "synthetic_flight.hpp"
#include "unbalance_adapter.hpp"
#include "vehicle_bridge.hpp"

namespace cfguard::svc {
namespace {

using namespace std::chrono_literals;

msg::State state(const std::string& v, std::int64_t t_us, bool flying, float z = 1.0f) {
    msg::State s;
    s.vehicle(v);
    s.t_us(t_us);
    s.pos_m({0.0f, 0.0f, z});
    s.vel_mps({0.0f, 0.0f, 0.0f});
    s.flying(flying);
    return s;
}

msg::FaultEvent fault(const std::string& v, const std::string& kind, bool active,
                      std::int64_t t_us) {
    msg::FaultEvent f;
    f.vehicle(v);
    f.kind(kind);
    f.detector("outage");
    f.active(active);
    f.t_us(t_us);
    f.statistic(1.1);
    f.threshold(1.1);
    f.hops().detected_ns(42);
    return f;
}

TEST(DetectorServiceReport, RejectionsSinceTheLastReportAreCountedByReason) {
    core::SampleCounters before;
    before.accepted = 100;
    before.rejected = {0, 0, 1, 0};
    core::SampleCounters now = before;
    EXPECT_FALSE(rejection_report(before, now, 5.0));  // nothing new rejected: nothing to say
    now.accepted = 190;                                // 90 accepted since
    now.rejected = {1, 0, 3, 7};                       // 1 + 2 + 7 = 10 rejected since
    const auto text = rejection_report(before, now, 5.0);
    ASSERT_TRUE(text);
    EXPECT_EQ(text->rfind("10 of 100 samples of the last 5 s rejected (1 non_finite, "
                          "2 out_of_range, 7 time_backwards); ",
                          0),
              0u)
        << *text;
    EXPECT_NE(text->find("fell behind its telemetry"), std::string::npos) << *text;
    // Without samples going back in time, no word of falling behind.
    core::SampleCounters range = before;
    range.rejected[2] += 4;
    const auto only_range = rejection_report(before, range, 5.0);
    ASSERT_TRUE(only_range);
    EXPECT_EQ(*only_range, "4 of 4 samples of the last 5 s rejected (4 out_of_range)");
}

TEST(DetectorServiceConfig, EachServiceRunsOnlyItsDetectors) {
    const auto all = core::default_config().detect;
    const auto residual = config_for(DetectorService::kResidual, all);
    EXPECT_EQ(residual.residual.channels.size(), all.residual.channels.size());
    EXPECT_FALSE(residual.outage.enabled);
    EXPECT_FALSE(residual.deck.enabled);
    const auto outage = config_for(DetectorService::kOutage, all);
    EXPECT_TRUE(outage.residual.channels.empty());
    EXPECT_TRUE(outage.outage.enabled);
    EXPECT_FALSE(outage.deck.enabled);
    const auto deck = config_for(DetectorService::kDeck, all);
    EXPECT_TRUE(deck.residual.channels.empty());
    EXPECT_FALSE(deck.outage.enabled);
    EXPECT_TRUE(deck.deck.enabled);
}

TEST(StreamMerge, StatesWaitForTheUpdatesOfTheirTimeAndUpdatesNeverWait) {
    StreamMerge<int> m(250ms, 80ms);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<int> out;
    const auto take = [&](int v) { out.push_back(v); };
    m.before_update(90, take, t0);    // the stream is flowing
    m.push_held(110, 110, t0, take);  // a state ahead of the updates
    m.push_held(100, 100, t0, take);  // and one overtaken by it
    EXPECT_TRUE(out.empty());
    m.before_update(95, take, t0 + 10ms);  // an update older than both: they still wait
    EXPECT_TRUE(out.empty());
    m.before_update(105, take, t0 + 20ms);  // the updates passed 100
    EXPECT_EQ(out, (std::vector<int>{100}));
    m.push_held(103, 103, t0, take);  // already passed: at once
    EXPECT_EQ(out, (std::vector<int>{100, 103}));
    // The updates stop (an outage): 80 ms after the last one the held state goes.
    m.expire(t0 + 90ms, take);
    EXPECT_EQ(out.size(), 2u);
    m.expire(t0 + 100ms, take);
    EXPECT_EQ(out, (std::vector<int>{100, 103, 110}));
    EXPECT_EQ(m.held(), 0u);
}

TEST(StreamMerge, BeforeTheFirstUpdateStatesWaitForIt) {
    StreamMerge<int> m(250ms, 80ms);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<int> out;
    const auto take = [&](int v) { out.push_back(v); };
    m.push_held(110, 110, t0, take);
    m.expire(t0 + 100ms, take);
    EXPECT_TRUE(out.empty()) << "the first batch may still be on its way";
    m.before_update(100, take, t0 + 120ms);  // it was: an update older than the state
    m.before_update(115, take, t0 + 120ms);
    EXPECT_EQ(out, (std::vector<int>{110}));
    // With a hold of 0 (the deck service), nothing waits.
    StreamMerge<int> none(0ms, 80ms);
    none.push_held(5, 5, t0, take);
    none.expire(t0, take);
    EXPECT_EQ(out, (std::vector<int>{110, 5}));
}

TEST(StreamMerge, AStateWaitsAtMostTheHold) {
    StreamMerge<int> m(250ms, 80ms);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<int> out;
    const auto take = [&](int v) { out.push_back(v); };
    m.push_held(500, 500, t0, take);
    for (int i = 1; i <= 30; ++i) {  // updates keep coming but never reach t = 500
        m.before_update(100 + i, take, t0 + i * 10ms);
        m.expire(t0 + i * 10ms, take);
    }
    EXPECT_EQ(out, (std::vector<int>{500}));
}

TEST(DetectorAdapter, AnOutageBecomesOneFaultEventWithItsCauseChain) {
    DetectorAdapter core(DetectorService::kOutage, core::default_config().detect, "test@host");
    std::vector<msg::FaultEvent> out;
    dds::SampleMeta meta{{}, 7};
    // Flying, a sweep update every 20 ms for 1 s, then silence while state keeps coming.
    for (std::int64_t t = 0; t <= 3000000; t += 10000) {
        core.on_state(state("cf1", t, true), meta, out);
        if (t <= 1000000 && t % 20000 == 0) {
            msg::InnovationBatch b;
            b.vehicle("cf1");
            b.received_ns(99);
            msg::Innovation u;
            u.t_us(t);
            u.channel(msg::CHANNEL_SWEEP);
            u.nis(1.0f);
            b.updates().push_back(u);
            core.on_innovations(b, meta, out);
        }
    }
    ASSERT_EQ(out.size(), 1u);
    const auto& f = out.front();
    EXPECT_STREQ(f.vehicle().c_str(), "cf1");
    EXPECT_STREQ(f.kind().c_str(), "scalar_freq");
    EXPECT_STREQ(f.detector().c_str(), "outage");
    EXPECT_STREQ(f.channel().c_str(), "sweep");
    EXPECT_TRUE(f.active());
    // Last update at 1.0 s, timeout 1.1 s, evaluated at 20 Hz: the fault at 2.1 s.
    EXPECT_NEAR(static_cast<double>(f.t_us()) / 1e6, 2.1, 0.051);
    EXPECT_EQ(f.seq(), 1u);
    EXPECT_DOUBLE_EQ(f.arl0_s(), 0.0);  // the outage detector has no ARL0 evidence
    EXPECT_EQ(f.hops().telemetry_published_ns(), 7u);
    EXPECT_GT(f.hops().detected_ns(), 0u);
    EXPECT_EQ(core.vehicles(), (std::vector<std::string>{"cf1"}));
}

TEST(DetectorAdapter, TheResidualServiceSaysWhereEachChannelsCusumStands) {
    DetectorAdapter core(DetectorService::kResidual, core::default_config().detect, "test@host");
    std::vector<msg::FaultEvent> out;
    dds::SampleMeta meta{{}, 7};
    core.on_state(state("cf2", 0, true), meta, out);
    core.on_state(state("cf1", 0, true), meta, out);
    msg::InnovationBatch b;
    b.vehicle("cf1");
    msg::Innovation u;
    u.t_us(10000);
    u.channel(msg::CHANNEL_SWEEP);
    u.nis(10.0f);
    b.updates().push_back(u);
    core.on_innovations(b, meta, out);
    const auto health = core.residual_health();
    ASSERT_EQ(health.size(), 2u);
    EXPECT_STREQ(health[0].vehicle().c_str(), "cf1") << "in vehicle order";
    EXPECT_EQ(health[0].t_us(), 10000);
    ASSERT_EQ(health[0].channels().size(), 2u) << "sweep and heading, the defaults";
    const auto& sweep = health[0].channels()[0].channel() == "sweep" ? health[0].channels()[0]
                                                                     : health[0].channels()[1];
    // Defaults: drift 4, forgetting 0.95; one NIS of 10: theta 0.5, s 9.5, g = 9.5 - 4 = 5.5;
    // h = 6 * |v|_lp + 30 = 30 at rest.
    EXPECT_FLOAT_EQ(sweep.g(), 5.5f);
    EXPECT_FLOAT_EQ(sweep.h(), 30.0f);
    EXPECT_FALSE(sweep.active());
    EXPECT_TRUE(DetectorAdapter(DetectorService::kOutage, core::default_config().detect, "o")
                    .residual_health()
                    .empty());
}

TEST(DetectorAdapter, AResidualFaultCarriesTheArl0OfItsChannelsConfiguration) {
    core::DetectorConfig config = core::default_config().detect;
    for (auto& ch : config.residual.channels) {
        if (ch.name == "sweep") {
            ch.arl0_s = 1234.5;
        }
    }
    DetectorAdapter core(DetectorService::kResidual, config, "test@host");
    std::vector<msg::FaultEvent> out;
    dds::SampleMeta meta{{}, 7};
    // Nominal updates, then outlier, normal, outlier 20 ms apart: two CUSUM alarms in 150 ms.
    const float pattern[] = {1000.0f, 1.0f, 1000.0f};
    for (std::int64_t t = 0, i = 0; t <= 2000000; t += 20000, ++i) {
        core.on_state(state("cf1", t, true), meta, out);
        msg::InnovationBatch b;
        b.vehicle("cf1");
        msg::Innovation u;
        u.t_us(t);
        u.channel(msg::CHANNEL_SWEEP);
        const std::int64_t k = i - 60;
        u.nis(k >= 0 && k < 3 ? pattern[k] : 1.0f);
        b.updates().push_back(u);
        core.on_innovations(b, meta, out);
    }
    ASSERT_FALSE(out.empty());
    EXPECT_STREQ(out.front().kind().c_str(), "run_test");
    EXPECT_TRUE(out.front().active());
    EXPECT_DOUBLE_EQ(out.front().arl0_s(), 1234.5);
}

TEST(ArbiterAdapter, AFaultWhileFlyingGivesADescentCommandWithThePlan) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        core.on_state(state("cf1", t, true), out);
    }
    EXPECT_TRUE(out.empty());
    // Decided by the detector at 0.9 s, learnt at 1.0 s: decided at 1.0 s.
    core.on_fault(fault("cf1", "scalar_freq", true, 900000), out);
    ASSERT_FALSE(out.empty());
    const auto& c = out.front();
    EXPECT_STREQ(c.vehicle().c_str(), "cf1");
    EXPECT_EQ(c.action(), msg::ACTION_DESCENT);  // config: scalar_freq -> descent
    EXPECT_STREQ(c.reason().c_str(), "scalar_freq");
    EXPECT_EQ(c.t_us(), 1000000);
    EXPECT_STREQ(c.rule().c_str(), "actions.scalar_freq");
    EXPECT_STREQ(c.detector().c_str(), "outage");
    EXPECT_EQ(c.hops().detected_ns(), 42u) << "the fault's hops travel on";
    EXPECT_GT(c.hops().arbitrated_ns(), 0u);
    EXPECT_FALSE(c.shadow());
    // Kalman strategy at rest, 1 m up: levelout min(0.5*0 + 0.3, 2) = 0.3 s (4.11).
    EXPECT_EQ(c.levelout_timeout_ms(), 300u);
    EXPECT_EQ(c.descent()[4].mode(), msg::AXIS_VELOCITY) << "z down at the descent speed";
    EXPECT_FLOAT_EQ(c.descent()[4].value(), -0.7f);
}

TEST(ArbiterAdapter, ShadowModeMarksEveryCommand) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", true);
    std::vector<msg::OverrideCommand> out;
    core.on_state(state("cf1", 0, true), out);
    core.on_fault(fault("cf1", "run_test", true, 0), out);
    ASSERT_FALSE(out.empty());
    for (const auto& c : out) {
        EXPECT_TRUE(c.shadow());
    }
}

TEST(ArbiterAdapter, ALostDetectorRaisesDetectorLostForItsVehiclesAndClearsOnReturn) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    core.on_state(state("cf1", 0, true), out);
    core.on_state(state("cf2", 0, true), out);
    core.on_detector("cfguard-residual@a", {"cf1", "cf2"}, true, faults, out);
    ASSERT_EQ(faults.size(), 2u);
    for (const auto& f : faults) {
        EXPECT_STREQ(f.kind().c_str(), "detector_lost");
        EXPECT_TRUE(f.active());
        EXPECT_EQ(f.seq(), 1u) << "numbered per vehicle from 1, as a detector's events";
        EXPECT_STREQ(f.channel().c_str(), "cfguard-residual@a");
    }
    // The default action for detector_lost is levelout_then_descent.
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].action(), msg::ACTION_LEVELOUT_THEN_DESCENT);
    // Reported twice: no new events.
    faults.clear();
    core.on_detector("cfguard-residual@a", {"cf1", "cf2"}, true, faults, out);
    EXPECT_TRUE(faults.empty());
    core.on_detector("cfguard-residual@a", {"cf1"}, false, faults, out);
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_FALSE(faults[0].active());
    EXPECT_STREQ(faults[0].vehicle().c_str(), "cf1");
    EXPECT_EQ(faults[0].seq(), 2u) << "cf1's second event of this arbiter: raised, cleared";
}

TEST(ArbiterAdapter, ARestartedArbiterAppliesTheRecoveredFaultsAfterTheFirstState) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    // The durable history: a fault raised, and another raised then cleared.
    core.recover(fault("cf1", "scalar_freq", true, 5000000));
    core.recover(fault("cf1", "run_test", true, 5100000));
    core.recover(fault("cf1", "run_test", false, 5200000));
    EXPECT_TRUE(out.empty());
    core.on_state(state("cf1", 6000000, true), out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].action(), msg::ACTION_DESCENT);
    EXPECT_STREQ(out[0].reason().c_str(), "scalar_freq");
    EXPECT_EQ(out[0].t_us(), 6000000) << "decided when the arbiter learnt the vehicle flies";
    out.clear();
    core.on_state(state("cf1", 6010000, true), out);
    EXPECT_TRUE(out.empty()) << "applied once";
}

msg::OperatorRequest operator_request(const std::string& v, msg::OperatorAction a) {
    msg::OperatorRequest r;
    r.vehicle(v);
    r.action(a);
    r.who("alice");
    r.source("cfguard-dashboard@lab");
    r.seq(1);
    r.requested_ns(77);
    return r;
}

TEST(ArbiterAdapter, AnOperatorsLandIsAFaultOfItsOwnKindThatDescendsAndAReleaseClearsIt) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        core.on_state(state("cf1", t, true), out);
    }
    std::string refused;
    core.on_operator(operator_request("cf1", msg::OPERATOR_LAND), faults, out, &refused);
    EXPECT_EQ(refused, "");
    ASSERT_EQ(faults.size(), 1u);
    const auto& f = faults[0];
    EXPECT_STREQ(f.kind().c_str(), "operator_land");
    EXPECT_STREQ(f.detector().c_str(), "operator");
    EXPECT_STREQ(f.channel().c_str(), "alice") << "who asked";
    EXPECT_STREQ(f.source().c_str(), "arb@host") << "the arbiter decided";
    EXPECT_TRUE(f.active());
    EXPECT_EQ(f.t_us(), 1000000) << "at the vehicle's latest time";
    EXPECT_EQ(f.hops().detected_ns(), 77u) << "the request's time starts the cause chain";
    ASSERT_EQ(out.size(), 1u);
    // Defaults: operator_land -> descent, which begins with its levelout phase.
    EXPECT_EQ(out[0].action(), msg::ACTION_DESCENT);
    EXPECT_STREQ(out[0].reason().c_str(), "operator_land");
    EXPECT_STREQ(out[0].rule().c_str(), "actions.operator_land");
    EXPECT_STREQ(out[0].detector().c_str(), "operator");
    // Asked again: nothing new, and the reason says so.
    faults.clear();
    out.clear();
    core.on_operator(operator_request("cf1", msg::OPERATOR_LAND), faults, out, &refused);
    EXPECT_TRUE(faults.empty());
    EXPECT_EQ(refused, "already requested");
    refused.clear();
    core.on_operator(operator_request("cf1", msg::OPERATOR_RELEASE), faults, out, &refused);
    EXPECT_EQ(refused, "");
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_STREQ(faults[0].kind().c_str(), "operator_land");
    EXPECT_FALSE(faults[0].active());
}

core::FleetConfig fleet_without_hold() {
    core::FleetConfig c = core::default_config().fleet;
    c.hold_us = 0;
    return c;
}

msg::FaultEvent station_lost(const std::string& v, const std::string& station, bool active,
                             std::int64_t t_us) {
    msg::FaultEvent f = fault(v, "station_lost", active, t_us);
    f.channel(station);
    return f;
}

TEST(ArbiterAdapter, AStationSeveralVehiclesLoseAtOnceLandsThoseItCovers) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, fleet_without_hold());
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        for (const char* v : {"a", "b", "c"}) {
            core.on_state(state(v, t, true), out);
        }
    }
    const std::uint64_t s = 100'000'000'000;  // host time of the first loss [ns]
    const auto only_alerts = [&out] {
        const bool all = std::all_of(out.begin(), out.end(), [](const auto& c) {
            return c.action() == msg::ACTION_ALERT &&
                   std::string(c.reason().c_str()) == "station_lost";
        });
        out.clear();
        return all;
    };
    core.on_fault(station_lost("a", "bs1", true, 1000000), out, s);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(only_alerts()) << "one station lost by one vehicle is a warning";
    EXPECT_TRUE(faults.empty() && fleet.empty());
    core.on_fault(station_lost("c", "bs0", true, 1000000), out, s + 100'000'000);  // other one
    EXPECT_TRUE(only_alerts());
    core.on_fault(station_lost("b", "bs1", true, 1000000), out, s + 300'000'000);
    ASSERT_FALSE(out.empty());
    EXPECT_STREQ(out[0].vehicle().c_str(), "b");
    EXPECT_EQ(out[0].action(), msg::ACTION_ALERT) << "its own warning first";
    out.erase(out.begin());
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_STREQ(fleet[0].kind().c_str(), "station_down");
    EXPECT_STREQ(fleet[0].subject().c_str(), "bs1");
    EXPECT_STREQ(fleet[0].source().c_str(), "arb@host");
    EXPECT_TRUE(fleet[0].active());
    EXPECT_EQ(fleet[0].seq(), 1u);
    EXPECT_EQ(fleet[0].t_ns(), s + 300'000'000);
    ASSERT_EQ(fleet[0].covered().size(), 2u);
    EXPECT_STREQ(fleet[0].covered()[0].vehicle().c_str(), "a");
    EXPECT_EQ(fleet[0].covered()[0].onset_ns(), s);
    EXPECT_STREQ(fleet[0].covered()[1].vehicle().c_str(), "b");
    EXPECT_STREQ(fleet[0].covered()[1].kind().c_str(), "station_lost");
    EXPECT_STREQ(fleet[0].covered()[1].channel().c_str(), "bs1");
    ASSERT_EQ(faults.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
        EXPECT_STREQ(faults[i].vehicle().c_str(), i == 0 ? "a" : "b");
        EXPECT_STREQ(faults[i].kind().c_str(), "station_down");
        EXPECT_STREQ(faults[i].detector().c_str(), "fleet");
        EXPECT_STREQ(faults[i].channel().c_str(), "bs1");
        EXPECT_TRUE(faults[i].active());
        EXPECT_EQ(faults[i].statistic(), 2.0) << "vehicles covered";
        EXPECT_EQ(faults[i].threshold(), 2.0) << "min_vehicles";
        EXPECT_EQ(faults[i].t_us(), 1000000);
        EXPECT_EQ(faults[i].hops().detected_ns(), s + 300'000'000);
    }
    // The default action for station_down is descent: a and b land, c (bs0) does not.
    ASSERT_EQ(out.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
        EXPECT_STREQ(out[i].vehicle().c_str(), i == 0 ? "a" : "b");
        EXPECT_EQ(out[i].action(), msg::ACTION_DESCENT);
        EXPECT_STREQ(out[i].reason().c_str(), "station_down");
        EXPECT_STREQ(out[i].rule().c_str(), "actions.station_down");
        EXPECT_STREQ(out[i].detector().c_str(), "fleet");
    }
    // Both clear (landed): the cause clears, and so does each covered vehicle's fault.
    out.clear();
    faults.clear();
    fleet.clear();
    core.on_fault(station_lost("a", "bs1", false, 2000000), out, s + 5'000'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(faults.empty() && fleet.empty()) << "b still has it";
    core.on_fault(station_lost("b", "bs1", false, 2000000), out, s + 6'000'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_FALSE(fleet[0].active());
    EXPECT_EQ(fleet[0].seq(), 2u);
    EXPECT_EQ(fleet[0].covered().size(), 2u);
    ASSERT_EQ(faults.size(), 2u);
    EXPECT_FALSE(faults[0].active());
    EXPECT_FALSE(faults[1].active());
}

TEST(ArbiterAdapter, ARestartedArbiterFindsTheCommonCauseInTheRecoveredFaults) {
    // Its predecessor's own station_down events are its own source, which the node skips; the
    // detectors' station_lost events in the durable history make the cause anew.
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, fleet_without_hold());
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    core.recover(station_lost("a", "bs1", true, 5000000));
    core.recover(station_lost("b", "bs1", true, 5000000));
    core.on_state(state("a", 6000000, true), out);
    core.on_state(state("b", 6000000, true), out);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_EQ(fleet[0].covered().size(), 2u);
    ASSERT_EQ(faults.size(), 2u);
    const auto descents = std::count_if(out.begin(), out.end(), [](const auto& c) {
        return c.action() == msg::ACTION_DESCENT &&
               std::string(c.reason().c_str()) == "station_down";
    });
    EXPECT_EQ(descents, 2);
}

core::FleetConfig others_hold() {
    core::FleetConfig c = fleet_without_hold();
    c.others_hold = true;
    return c;
}

std::vector<std::string> kinds_of(const std::vector<msg::FaultEvent>& faults, const char* v) {
    std::vector<std::string> out;
    for (const auto& f : faults) {
        if (std::string(f.vehicle().c_str()) == v) {
            out.push_back(std::string(f.kind().c_str()) + (f.active() ? " raised" : " cleared"));
        }
    }
    return out;
}

TEST(ArbiterAdapter, WithOthersHoldTheFlyingVehiclesACauseDoesNotCoverHoldUntilItClears) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, others_hold());
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    // a and b lose bs1; c flies on bs0; g stands on the ground.
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        for (const char* v : {"a", "b", "c"}) {
            core.on_state(state(v, t, true), out);
        }
        core.on_state(state("g", t, false, 0.0f), out);
    }
    const std::uint64_t s = 100'000'000'000;
    core.on_fault(station_lost("a", "bs1", true, 1000000), out, s);
    core.on_fault(station_lost("b", "bs1", true, 1000000), out, s + 300'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    ASSERT_EQ(fleet[0].covered().size(), 2u) << "c is held, not covered";
    EXPECT_EQ(kinds_of(faults, "a"), std::vector<std::string>{"station_down raised"});
    EXPECT_EQ(kinds_of(faults, "b"), std::vector<std::string>{"station_down raised"});
    ASSERT_EQ(kinds_of(faults, "c"), std::vector<std::string>{"fleet_hold raised"});
    EXPECT_TRUE(kinds_of(faults, "g").empty()) << "a vehicle on the ground has nothing to hold";
    const auto& hold = faults.back();
    EXPECT_STREQ(hold.detector().c_str(), "fleet");
    EXPECT_STREQ(hold.channel().c_str(), "bs1");
    EXPECT_EQ(hold.statistic(), 2.0) << "vehicles covered";
    EXPECT_EQ(hold.threshold(), 2.0) << "min_vehicles";
    const auto last_of = [&out](const char* v) -> const msg::OverrideCommand* {
        const msg::OverrideCommand* found = nullptr;
        for (const auto& c : out) {
            found = std::string(c.vehicle().c_str()) == v ? &c : found;
        }
        return found;
    };
    ASSERT_NE(last_of("c"), nullptr);
    EXPECT_EQ(last_of("c")->action(), msg::ACTION_LEVELOUT) << "the default action holds";
    EXPECT_STREQ(last_of("c")->reason().c_str(), "fleet_hold");
    EXPECT_STREQ(last_of("c")->rule().c_str(), "actions.fleet_hold");
    EXPECT_EQ(last_of("a")->action(), msg::ACTION_DESCENT);
    EXPECT_EQ(last_of("g"), nullptr);
    // a and b landed: the cause clears, and c is released after the release hold (500 ms).
    out.clear();
    faults.clear();
    core.on_fault(station_lost("a", "bs1", false, 2000000), out, s + 5'000'000'000);
    core.on_fault(station_lost("b", "bs1", false, 2000000), out, s + 5'100'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_EQ(kinds_of(faults, "c"), std::vector<std::string>{"fleet_hold cleared"});
    for (std::int64_t t = 1010000; t <= 2600000; t += 10000) {
        core.on_state(state("c", t, true), out);
    }
    ASSERT_NE(last_of("c"), nullptr);
    EXPECT_EQ(last_of("c")->action(), msg::ACTION_NONE) << "c flies its own plan again";
}

TEST(ArbiterAdapter, AHeldVehicleThatLosesTheStationTooJoinsTheCauseAndStopsHolding) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, others_hold());
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (const char* v : {"a", "b", "c"}) {
        core.on_state(state(v, 0, true), out);
    }
    const std::uint64_t s = 100'000'000'000;
    core.on_fault(station_lost("a", "bs1", true, 0), out, s);
    core.on_fault(station_lost("b", "bs1", true, 0), out, s + 100'000'000);
    core.on_fault(station_lost("c", "bs1", true, 0), out, s + 4'000'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 2u) << "raised, then grown";
    EXPECT_EQ(kinds_of(faults, "c"),
              (std::vector<std::string>{"fleet_hold raised", "station_down raised",
                                        "fleet_hold cleared"}));
    EXPECT_EQ(out.back().action(), msg::ACTION_DESCENT);
    EXPECT_STREQ(out.back().vehicle().c_str(), "c");
}

TEST(ArbiterAdapter, ARestartedArbiterReleasesAPredecessorsFleetHoldThatNoCauseTakesOver) {
    // The predecessor held c for a station_down that cleared while no arbiter ran.
    ArbiterAdapter next(core::default_config().arbiter, "arb@host", false, others_hold());
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    msg::FaultEvent hold = fault("c", "fleet_hold", true, 3000000);
    hold.detector("fleet");
    hold.channel("bs1");
    next.recover(hold);
    const std::uint64_t first = dds::now_ns();
    next.on_state(state("c", 5000000, true), out);
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out.back().action(), msg::ACTION_LEVELOUT) << "c keeps holding";
    out.clear();
    // A window (2 s) and a hold (none here) of host time: the longest a cause takes to form
    // again from the detectors' history.
    next.advance_fleet(out, first + 1'900'000'000);
    next.take_fleet(faults, fleet);
    EXPECT_TRUE(faults.empty()) << "its cause may yet come back";
    next.advance_fleet(out, dds::now_ns() + 2'000'000'000);
    next.take_fleet(faults, fleet);
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_STREQ(faults[0].kind().c_str(), "fleet_hold");
    EXPECT_STREQ(faults[0].channel().c_str(), "bs1");
    EXPECT_FALSE(faults[0].active());
    for (std::int64_t t = 5010000; t <= 5600000; t += 10000) {
        next.on_state(state("c", t, true), out);
    }
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out.back().action(), msg::ACTION_NONE) << "released after the release hold";
}

TEST(ArbiterAdapter, ALinkRadioIsTheDongleOrTheHostTheVehiclesShare) {
    EXPECT_EQ(link_radio("radio://0/80/2M/E7E7E7E701"), "radio://0");
    EXPECT_EQ(link_radio("radio://1/80/2M"), "radio://1");
    EXPECT_EQ(link_radio("radio://0"), "radio://0");
    EXPECT_EQ(link_radio("usb://0"), "usb://0");
    EXPECT_EQ(link_radio("udp://127.0.0.1:19850"), "udp://127.0.0.1");
    EXPECT_EQ(link_radio("udp://[::1]:19850"), "udp://[::1]");
    EXPECT_EQ(link_radio("udp://localhost"), "udp://localhost");
    EXPECT_EQ(link_radio("debug"), "debug");
}

msg::LinkStatus link(const std::string& v, const std::string& uri, bool connected) {
    msg::LinkStatus l;
    l.vehicle(v);
    l.uri(uri);
    l.connected(connected);
    return l;
}

/// One cause raised on `subject`, covering a and b by their `evidence`, and its fault event
/// (detector fleet, channel the subject) for each of them.
void expect_raised_for_a_and_b(const std::vector<msg::FleetFault>& fleet,
                               const std::vector<msg::FaultEvent>& faults, const char* kind,
                               const char* subject, const char* evidence) {
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_STREQ(fleet[0].kind().c_str(), kind);
    EXPECT_STREQ(fleet[0].subject().c_str(), subject);
    EXPECT_TRUE(fleet[0].active());
    ASSERT_EQ(fleet[0].covered().size(), 2u);
    EXPECT_STREQ(fleet[0].covered()[0].vehicle().c_str(), "a");
    EXPECT_STREQ(fleet[0].covered()[1].vehicle().c_str(), "b");
    EXPECT_STREQ(fleet[0].covered()[1].kind().c_str(), evidence);
    ASSERT_EQ(faults.size(), 2u);
    for (const auto& f : faults) {
        EXPECT_STREQ(f.kind().c_str(), kind);
        EXPECT_STREQ(f.channel().c_str(), subject);
        EXPECT_STREQ(f.detector().c_str(), "fleet");
    }
}

/// An arbiter with lost links on and no hold, and a, b and c flying.
struct LinkLab {
    LinkLab() {
        for (const char* v : {"a", "b", "c"}) {
            arbiter.on_state(state(v, 0, true), out);
        }
    }
    static core::FleetConfig links_on() {
        core::FleetConfig c = fleet_without_hold();
        c.links = true;
        return c;
    }
    ArbiterAdapter arbiter{core::default_config().arbiter, "arb@host", false, links_on()};
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
};

TEST(ArbiterAdapter, LinksReportedLostOnTheSameRadioAtOnceAreThatRadioDown) {
    LinkLab lab;
    auto& [core, out, faults, fleet] = lab;
    const std::string gw = "cfguard-gateway@pc1";
    const std::uint64_t s = 50'000'000'000;
    // Connecting is not lost: statuses before the first connect raise nothing.
    core.on_link(link("a", "radio://0/80/2M/E7E7E7E701", false), gw, out, s);
    core.on_link(link("b", "radio://0/80/2M/E7E7E7E702", false), gw, out, s);
    core.on_link(link("c", "radio://1/90/2M/E7E7E7E703", false), gw, out, s);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty());
    for (const char* v : {"a", "b"}) {
        core.on_link(link(v, "radio://0/80/2M", true), gw, out, s + 1'000'000'000);
    }
    core.on_link(link("c", "radio://1/90/2M", true), gw, out, s + 1'000'000'000);
    // a's link reported lost, c's on radio 1, b's status silent (that is its gateway's, below).
    core.on_link(link("a", "radio://0/80/2M", false), gw, out, s + 5'000'000'000);
    core.on_link(link("c", "radio://1/90/2M", false), gw, out, s + 5'100'000'000);
    core.on_link_silence("b", true, out, s + 5'200'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty()) << "one reported loss per radio, one silence per gateway";
    // b heard again, its link down: the radio lost two.
    core.on_link(link("b", "radio://0/80/2M", false), gw, out, s + 5'900'000'000);
    core.take_fleet(faults, fleet);
    expect_raised_for_a_and_b(fleet, faults, "radio_down", "radio://0", "link_lost");
    // A lost status repeated: nothing new. Back up: cleared with the last.
    fleet.clear();
    faults.clear();
    core.on_link(link("a", "radio://0/80/2M", false), gw, out, s + 6'000'000'000);
    core.on_link(link("a", "radio://0/80/2M", true), gw, out, s + 8'000'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty());
    core.on_link(link("b", "radio://0/80/2M", true), gw, out, s + 8'100'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_FALSE(fleet[0].active());
    EXPECT_EQ(faults.size(), 2u);
}

TEST(ArbiterAdapter, LinkStatusesOfOneGatewayFallenSilentAtOnceAreThatGatewayDown) {
    LinkLab lab;
    auto& [core, out, faults, fleet] = lab;
    const std::uint64_t s = 50'000'000'000;
    // a and b through one gateway, c through another; all on the same radio name.
    core.on_link(link("a", "radio://0/80/2M/E7E7E7E701", true), "cfguard-gateway@pc1", out, s);
    core.on_link(link("b", "radio://0/80/2M/E7E7E7E702", true), "cfguard-gateway@pc1", out, s);
    core.on_link(link("c", "radio://0/80/2M/E7E7E7E703", true), "cfguard-gateway@pc2", out, s);
    core.on_link_silence("a", true, out, s + 2'000'000'000);
    core.on_link_silence("c", true, out, s + 2'100'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty()) << "one silence per gateway";
    core.on_link_silence("b", true, out, s + 2'200'000'000);
    core.take_fleet(faults, fleet);
    expect_raised_for_a_and_b(fleet, faults, "gateway_down", "cfguard-gateway@pc1", "link_silent");
    // Silent again: nothing new. Heard again, even saying its link is down while it connects
    // again (a gateway that restarted): its gateway is there, cleared with the last.
    fleet.clear();
    faults.clear();
    core.on_link_silence("a", true, out, s + 3'000'000'000);
    core.on_link(link("a", "radio://0/80/2M", false), "cfguard-gateway@pc1", out,
                 s + 5'000'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty());
    core.on_link(link("b", "radio://0/80/2M", true), "cfguard-gateway@pc1", out, s + 5'100'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_STREQ(fleet[0].kind().c_str(), "gateway_down");
    EXPECT_FALSE(fleet[0].active());
}

TEST(ArbiterAdapter, LostLinksOfLandedVehiclesOrWithLinksOffAreNoEvidence) {
    core::FleetConfig links;
    links.links = true;
    for (const bool on : {true, false}) {
        links.links = on;
        ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, links);
        std::vector<msg::OverrideCommand> out;
        std::vector<msg::FaultEvent> faults;
        std::vector<msg::FleetFault> fleet;
        for (const char* v : {"a", "b", "c"}) {
            core.on_state(state(v, 0, !on), out);  // links on: landed; off: flying
            core.on_link(link(v, "radio://0/80/2M", true), "gw@pc", out, 1000);
            core.on_link(link(v, "radio://0/80/2M", false), "gw@pc", out, 2000);
            core.on_link_silence(v, true, out, 3000);
        }
        core.take_fleet(faults, fleet);
        EXPECT_TRUE(faults.empty() && fleet.empty()) << (on ? "landed" : "links off");
    }
}

TEST(ArbiterAdapter, TheTimerRaisesACauseOnceItHasHeld) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false,
                        core::default_config().fleet);  // held 3 s
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (const char* v : {"a", "b"}) {
        core.on_state(state(v, 0, true), out);
    }
    const std::uint64_t s = 100'000'000'000;
    core.on_fault(station_lost("a", "bs1", true, 0), out, s);
    core.on_fault(station_lost("b", "bs1", true, 0), out, s + 200'000'000);
    core.advance_fleet(out, s + 3'100'000'000);
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty());
    core.advance_fleet(out, s + 3'210'000'000);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(fleet.size(), 1u);
    EXPECT_EQ(fleet[0].t_ns(), s + 3'200'000'000);
    EXPECT_EQ(faults.size(), 2u);
}

TEST(ArbiterAdapter, CommonCausesOffRaiseNothing) {
    core::FleetConfig off;
    off.enabled = false;
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, off);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (const char* v : {"a", "b", "c"}) {
        core.on_state(state(v, 0, true), out);
        core.on_fault(station_lost(v, "bs1", true, 0), out, 1000);
    }
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(faults.empty() && fleet.empty());
    EXPECT_EQ(out.size(), 3u);
    for (const auto& c : out) {
        EXPECT_EQ(c.action(), msg::ACTION_ALERT) << "each its own station_lost, no descent";
    }
}

TEST(ArbiterAdapter, AnOperatorsStopOutranksADetectorsDescent) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    core.on_state(state("cf1", 0, true), out);
    core.on_fault(fault("cf1", "scalar_freq", true, 0), out);
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out.back().action(), msg::ACTION_DESCENT);
    out.clear();
    core.on_operator(operator_request("cf1", msg::OPERATOR_STOP), faults, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].action(), msg::ACTION_FREEFALL) << "freefall is more severe than descent";
    EXPECT_STREQ(out[0].reason().c_str(), "operator_stop");
}

TEST(ArbiterAdapter, AnOperatorRequestForAVehicleNeverHeardOfIsRefused) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::string refused;
    core.on_operator(operator_request("cf9", msg::OPERATOR_LAND), faults, out, &refused);
    EXPECT_TRUE(faults.empty());
    EXPECT_TRUE(out.empty());
    EXPECT_EQ(refused, "no state of vehicle 'cf9' yet");
}

TEST(ArbiterAdapter, ARecoveredOperatorFaultCanBeReleased) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    core.on_state(state("cf1", 0, true), out);
    msg::FaultEvent land = fault("cf1", "operator_land", true, 0);
    land.detector("operator");
    core.on_fault(land, out);  // as from a predecessor's durable history
    std::string refused;
    core.on_operator(operator_request("cf1", msg::OPERATOR_RELEASE), faults, out, &refused);
    EXPECT_EQ(refused, "");
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_FALSE(faults[0].active());
}

TEST(ArbiterAdapter, NeighboursOfADescentHoldUntilItHasSettledWithMakeRoomOn) {
    core::RoomConfig room;
    room.enabled = true;  // 1 m, 1 s settle
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false, {}, room);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    const auto at = [&](const char* v, std::int64_t t, float x, bool flying = true) {
        msg::State st = state(v, t, flying);
        st.pos_m({x, 0.0f, flying ? 1.0f : 0.0f});
        core.on_state(st, out);
    };
    const auto all = [&](std::int64_t t, bool a_flies = true) {
        at("a", t, 0.0f, a_flies);
        at("n", t, 0.5f);    // 0.5 m from a
        at("far", t, 3.0f);  // 3 m from a
    };
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        all(t);
    }
    ASSERT_TRUE(out.empty());
    core.on_fault(fault("a", "scalar_freq", true, 1000000), out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].action(), msg::ACTION_DESCENT);
    out.clear();
    all(1010000);  // a's next state: its descent is seen
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(fleet.empty());
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_STREQ(faults[0].vehicle().c_str(), "n");
    EXPECT_STREQ(faults[0].kind().c_str(), "make_room");
    EXPECT_STREQ(faults[0].detector().c_str(), "fleet");
    EXPECT_STREQ(faults[0].channel().c_str(), "a");
    EXPECT_TRUE(faults[0].active());
    EXPECT_NEAR(faults[0].statistic(), 0.5, 1e-6) << "its distance to a's path";
    EXPECT_EQ(faults[0].threshold(), 1.0) << "the radius";
    ASSERT_EQ(out.size(), 1u) << "far is not touched";
    EXPECT_STREQ(out[0].vehicle().c_str(), "n");
    EXPECT_EQ(out[0].action(), msg::ACTION_LEVELOUT);
    EXPECT_STREQ(out[0].reason().c_str(), "make_room");
    EXPECT_STREQ(out[0].rule().c_str(), "actions.make_room");
    // a lands at 4 s; n holds 1 s more, then is released (its levelout after the release hold).
    out.clear();
    faults.clear();
    for (std::int64_t t = 1020000; t < 5000000; t += 10000) {
        all(t, t < 4000000);
    }
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(faults.empty()) << "still holding at 4.99 s";
    all(5000000, false);
    core.take_fleet(faults, fleet);
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_STREQ(faults[0].vehicle().c_str(), "n");
    EXPECT_FALSE(faults[0].active());
    out.clear();
    for (std::int64_t t = 5010000; t <= 6000000; t += 10000) {
        all(t, false);
    }
    const bool released = std::any_of(out.begin(), out.end(), [](const auto& c) {
        return std::string(c.vehicle().c_str()) == "n" && c.action() == msg::ACTION_NONE;
    });
    EXPECT_TRUE(released);
}

TEST(ArbiterAdapter, ARestartedArbiterReleasesAPredecessorsHoldOnceNobodyFallsNearIt) {
    core::RoomConfig room;
    room.enabled = true;  // 1 m, 1 s settle
    const auto place = [](const char* v, std::int64_t t, float x, bool flying) {
        msg::State st = state(v, t, flying);
        st.pos_m({x, 0.0f, flying ? 1.0f : 0.0f});
        return st;
    };
    // The first arbiter holds n for a's descent.
    ArbiterAdapter first(core::default_config().arbiter, "arb@host", false, {}, room);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (std::int64_t t = 0; t <= 1000000; t += 10000) {
        first.on_state(place("a", t, 0.0f, true), out);
        first.on_state(place("n", t, 0.5f, true), out);
    }
    first.on_fault(fault("a", "scalar_freq", true, 1000000), out);
    first.on_state(place("a", 1010000, 0.0f, true), out);
    first.take_fleet(faults, fleet);
    ASSERT_EQ(faults.size(), 1u);
    const msg::FaultEvent hold = faults[0];
    ASSERT_TRUE(hold.active());
    // Its successor reads the hold back; a has landed meanwhile, and n flies on.
    for (const bool a_falls : {false, true}) {
        ArbiterAdapter next(core::default_config().arbiter, "arb@host", false, {}, room);
        next.recover(fault("a", "scalar_freq", true, 1000000));
        next.recover(hold);
        out.clear();
        faults.clear();
        const std::int64_t t0 = 5000000;
        for (std::int64_t t = t0; t <= t0 + 1500000; t += 10000) {
            next.on_state(place("a", t, 0.0f, a_falls), out);
            next.on_state(place("n", t, 0.5f, true), out);
            next.take_fleet(faults, fleet);
            if (t == t0) {
                ASSERT_FALSE(out.empty());
                EXPECT_EQ(out.back().action(), msg::ACTION_LEVELOUT) << "n keeps holding";
                EXPECT_TRUE(faults.empty()) << "read back, not raised anew";
            }
            if (t == t0 + 990000 && !a_falls) {
                EXPECT_TRUE(faults.empty()) << "within the settle time of n's first state";
            }
        }
        const auto n_none = std::any_of(out.begin(), out.end(), [](const auto& c) {
            return std::string(c.vehicle().c_str()) == "n" && c.action() == msg::ACTION_NONE;
        });
        if (a_falls) {
            // a still in the air and falling: the room holds n again at a's next state
            // (its descent, read back, is decided at its first), and nothing is cleared.
            ASSERT_EQ(faults.size(), 1u);
            EXPECT_TRUE(faults[0].active());
            EXPECT_FALSE(n_none);
        } else {
            ASSERT_EQ(faults.size(), 1u);
            EXPECT_STREQ(faults[0].vehicle().c_str(), "n");
            EXPECT_STREQ(faults[0].channel().c_str(), "a");
            EXPECT_FALSE(faults[0].active());
            EXPECT_TRUE(n_none) << "released after the release hold";
        }
    }
}

TEST(ArbiterAdapter, MakeRoomOffHoldsNobody) {
    ArbiterAdapter core(core::default_config().arbiter, "arb@host", false);
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> faults;
    std::vector<msg::FleetFault> fleet;
    for (std::int64_t t = 0; t <= 1100000; t += 10000) {
        for (const char* v : {"a", "n"}) {
            core.on_state(state(v, t, true), out);  // both at one point
        }
        if (t == 1000000) {
            core.on_fault(fault("a", "scalar_freq", true, t), out);
        }
    }
    core.take_fleet(faults, fleet);
    EXPECT_TRUE(faults.empty());
    EXPECT_TRUE(std::all_of(out.begin(), out.end(),
                            [](const auto& c) { return std::string(c.vehicle().c_str()) == "a"; }));
}

TEST(ArbiterAdapter, SequenceNumbersKeepIncreasingAcrossRestarts) {
    const std::uint64_t t = 1'800'000'000'000'000'000ull;  // ns since the epoch
    const std::uint32_t a = next_sequence(0, t);
    EXPECT_EQ(a, static_cast<std::uint32_t>(t / 10'000'000u));
    EXPECT_EQ(next_sequence(a, t), a + 1) << "two decisions in one 10 ms tick";
    EXPECT_GT(next_sequence(0, t + 20'000'000), a + 1) << "a restarted arbiter starts above";
}

TEST(UnbalanceAdapter, ADamagedPropellerBecomesOneFaultAndHealthOnceASecond) {
    UnbalanceAdapter core(core::default_config().unbalance, "unb@host");
    cfguard::testing::SyntheticFlight fl;
    fl.seconds = 40.0;
    fl.mr_mg_mm[1] = 17.0 * 22.0;  // a 17 mg tip cut on propeller 2 (22 mm)
    std::vector<msg::UnbalanceHealth> health;
    std::vector<msg::FaultEvent> faults;
    msg::ImuBatch batch;
    batch.vehicle("cf1");
    int k = 0;
    cfguard::testing::generate_flight(fl, [&](const cfguard::testing::ImuSample& s) {
        if (k++ % 2 != 0) {
            return;  // the gateway's 500 Hz
        }
        msg::ImuSample m;
        m.t_us(s.t_us);
        m.acc_mps2({static_cast<float>(s.acc_mps2[0]), static_cast<float>(s.acc_mps2[1]),
                    static_cast<float>(s.acc_mps2[2])});
        m.pwm({static_cast<std::uint16_t>(s.pwm[0]), static_cast<std::uint16_t>(s.pwm[1]),
               static_cast<std::uint16_t>(s.pwm[2]), static_cast<std::uint16_t>(s.pwm[3])});
        batch.samples().push_back(m);
        if (batch.samples().size() == 5) {
            core.on_imu(batch, dds::SampleMeta{}, health, faults);
            batch.samples().clear();
        }
    });
    // One estimate per second of vehicle time.
    EXPECT_GE(health.size(), 38u);
    EXPECT_LE(health.size(), 40u);
    ASSERT_FALSE(faults.empty());
    EXPECT_TRUE(faults.front().active());
    EXPECT_STREQ(faults.front().kind().c_str(), "unbalance");
    EXPECT_STREQ(faults.front().channel().c_str(), "propeller 2");
    EXPECT_EQ(health.back().flagged(), 2);
    EXPECT_EQ(health.back().mr_mg_mm().size(), 4u);
}

TEST(GatewayConversions, TheCommandBecomesTheExtensionsOverride) {
    msg::OverrideCommand c;
    c.action(msg::ACTION_LEVELOUT_THEN_DESCENT);
    c.reason("run_test");
    c.levelout_timeout_ms(450);
    c.descent_timeout_ms(70000);  // beyond u16: clamped
    c.levelout()[2].mode(msg::AXIS_VELOCITY);
    c.levelout()[2].value(0.0f);
    c.descent()[4].mode(msg::AXIS_ABS);
    c.descent()[4].value(0.0f);
    const auto o = gateway::app::to_wire(c, 9);
    EXPECT_EQ(o.sequence, 9);
    EXPECT_EQ(o.action, core::Action::kLeveloutThenDescent);
    EXPECT_EQ(o.reason, gateway::crtp::WireReason::kRunTest);
    EXPECT_EQ(o.levelout_timeout_ms, 450);
    EXPECT_EQ(o.descent_timeout_ms, 65535);
    ASSERT_TRUE(o.levelout.get(core::Axis::kX).has_value());
    EXPECT_EQ(o.levelout.get(core::Axis::kX)->mode, core::AxisMode::kVelocity);
    EXPECT_FALSE(o.levelout.get(core::Axis::kZ).has_value());
    EXPECT_EQ(o.descent.get(core::Axis::kZ)->mode, core::AxisMode::kAbs);
}

}  // namespace
}  // namespace cfguard::svc
