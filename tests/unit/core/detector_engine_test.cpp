// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/detector_engine.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;

// One sweep channel whose CUSUM alarms on any single NIS above 32 (lambda = 1, v = 2, h = 30),
// so the tests can place violations exactly.
DetectorConfig test_config() {
    DetectorConfig c = default_detector_config();
    c.residual.channels.resize(1);
    c.residual.channels[0].cusum = {2.0, 1.0};
    c.residual.channels[0].threshold = {0.0, 30.0};
    return c;
}

struct EngineTest : ::testing::Test {
    DetectorEngine engine{test_config()};
    std::vector<DetectionEvent> out;

    bool state(std::int64_t t, const char* v = "cf1", bool flying = true) {
        return engine.process(StateSample{t, v, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, flying}, out);
    }
    /// States every 100 ms from `from` to `to`: telemetry flowing, nothing else.
    void states(std::int64_t from, std::int64_t to) {
        for (std::int64_t t = from; t <= to; t += 100 * kMs) {
            state(t);
        }
    }
    bool nis(std::int64_t t, double eta, const char* v = "cf1", const char* ch = "sweep") {
        return engine.process(UpdateSample{t, v, ch, 0.0, 1.0, eta}, out);
    }
    bool update(std::int64_t t, double eps, double s, const char* v = "cf1") {
        return engine.process(UpdateSample{t, v, "sweep", eps, s, std::nullopt}, out);
    }
    std::size_t count(EventType type) const {
        std::size_t n = 0;
        for (const auto& e : out) {
            n += e.type == type ? 1 : 0;
        }
        return n;
    }
};

TEST_F(EngineTest, TheResidualStatusIsEachChannelsCusumAgainstItsThreshold) {
    // test_config: lambda = 1, v = 2, h = 30 at any speed. NIS 10, 10, 1: g = 8, 16, 15.
    state(0);
    nis(10 * kMs, 10.0);
    nis(20 * kMs, 10.0);
    nis(30 * kMs, 1.0);
    std::vector<DetectorEngine::ResidualStatus> status;
    engine.residual_status(status);
    ASSERT_EQ(status.size(), 1u) << "one vehicle, one channel";
    EXPECT_EQ(status[0].vehicle, "cf1");
    EXPECT_EQ(status[0].channel, "sweep");
    EXPECT_EQ(status[0].t_us, 30 * kMs);
    EXPECT_DOUBLE_EQ(status[0].g, 15.0);
    EXPECT_DOUBLE_EQ(status[0].h, 30.0);
    EXPECT_FALSE(status[0].active);
    // Two violations within 150 ms raise the run-test fault: NIS 50 (g 15 + 50 - 2 = 63 > 30;
    // reset, the mean now 50), then NIS 100 (g 100 - 50 - 2 = 48 > 30).
    nis(40 * kMs, 50.0);
    nis(50 * kMs, 100.0);
    status.clear();
    engine.residual_status(status);
    EXPECT_TRUE(status[0].active);
    EXPECT_DOUBLE_EQ(status[0].g, 0.0) << "reset by the alarm";
}

TEST_F(EngineTest, InnovationAndVarianceGiveTheSameDecisionsAsNis) {
    // eps = 10, s = 2: eta = 50 > 32, a violation, exactly as {"nis": 50}.
    update(0, 10.0, 2.0);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].type, EventType::kViolation);
    EXPECT_DOUBLE_EQ(out[0].statistic, 48.0);  // g = 50 - 2
    EXPECT_EQ(out[0].channel, "sweep");
}

TEST_F(EngineTest, TwoViolationsWithinWindowRaiseRunTestFault) {
    state(0);
    nis(10 * kMs, 50.0);
    nis(100 * kMs, 100.0);  // theta is 50 after the first alarm: g = 50 - 2 = 48 > 30
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[2].type, EventType::kFault);
    EXPECT_EQ(out[2].kind, FaultKind::kRunTest);
    EXPECT_TRUE(out[2].active);
    EXPECT_EQ(out[2].t_us, 100 * kMs);
}

TEST_F(EngineTest, BadSamplesAreCountedByReasonAndNeverReachAStatistic) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(update(0, nan, 1.0));
    EXPECT_FALSE(update(0, 1e3, 0.0));
    EXPECT_FALSE(update(0, 1e3, -1.0));
    EXPECT_FALSE(nis(0, -1.0));
    EXPECT_FALSE(nis(0, std::numeric_limits<double>::infinity()));
    EXPECT_FALSE(engine.process(StateSample{0, "cf1", {nan, 0.0, 0.0}, {0, 0, 0}, true}, out));
    EXPECT_FALSE(engine.process(DeckSample{0, "cf1", -1}, out));
    EXPECT_FALSE(engine.process(VarSample{0, "cf1", "x", nan}, out));
    EXPECT_EQ(engine.rejected(RejectReason::kNonFinite), 4u);
    EXPECT_EQ(engine.rejected(RejectReason::kBadVariance), 2u);
    EXPECT_EQ(engine.rejected(RejectReason::kOutOfRange), 2u);
    EXPECT_EQ(engine.accepted(), 0u);
    EXPECT_TRUE(out.empty());
    // The CUSUM never saw them: one large NIS now is the first violation, g = 50 - 2.
    nis(0, 50.0);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_DOUBLE_EQ(out[0].statistic, 48.0);
}

TEST_F(EngineTest, TimeGoingBackWithinOneSecondIsRejected) {
    state(2000 * kMs);
    EXPECT_FALSE(state(1000 * kMs));  // exactly 1 s back: still a rejection, not a reboot
    EXPECT_FALSE(nis(1500 * kMs, 50.0));
    EXPECT_EQ(engine.rejected(RejectReason::kTimeBackwards), 2u);
    EXPECT_EQ(engine.reboots(), 0u);
    EXPECT_TRUE(state(2000 * kMs));  // equal time is fine
}

/// The station_noise events of `out`, as "bsN raised/cleared at T ms".
std::vector<std::string> station_noise(const std::vector<DetectionEvent>& out) {
    std::vector<std::string> seen;
    for (const auto& e : out) {
        if (e.kind == FaultKind::kStationNoise) {
            EXPECT_EQ(e.detector, Detector::kResidual);
            EXPECT_EQ(e.type, EventType::kFault);
            seen.push_back(std::string(e.channel) + (e.active ? " raised" : " cleared") +
                           (e.cleared_by_reboot ? " by reboot" : "") + " at " +
                           std::to_string(e.t_us / kMs) + " ms");
        }
    }
    return seen;
}

TEST_F(EngineTest, OneStationsNoisyUpdatesAreStationNoiseOnThatStationAlone) {
    // Sweeps alternate stations 0 and 1 every 10 ms (test_config: g = g + NIS - theta - 2, an
    // alarm above 30 resets g and takes theta to the NIS). Station 1's 40 (g 38) and 100
    // (g 100 - 40 - 2 = 58) alarm: its run test has 2 alarms within 150 ms at 40 ms. Station
    // 0's NIS of 1 never does. The whole channel alarms on the same two updates.
    state(0);
    const auto sweep = [&](std::int64_t t, int station, double eta) {
        engine.process(UpdateSample{t, "cf1", "sweep", 0.0, 1.0, eta, false, station}, out);
    };
    sweep(10 * kMs, 0, 1.0);
    sweep(20 * kMs, 1, 40.0);
    sweep(30 * kMs, 0, 1.0);
    sweep(40 * kMs, 1, 100.0);
    EXPECT_EQ(station_noise(out), std::vector<std::string>{"bs1 raised at 40 ms"});
    const auto raised = std::find_if(out.begin(), out.end(), [](const DetectionEvent& e) {
        return e.kind == FaultKind::kStationNoise;
    });
    EXPECT_DOUBLE_EQ(raised->statistic, 58.0) << "g at the alarm, before its reset";
    EXPECT_DOUBLE_EQ(raised->threshold, 30.0);
    const auto run_tests = std::count_if(out.begin(), out.end(), [](const DetectionEvent& e) {
        return e.kind == FaultKind::kRunTest && e.type == EventType::kFault && e.active;
    });
    EXPECT_EQ(run_tests, 1) << "the whole channel raised its own fault too";
    // Quiet: it clears at station 1's first update 1 s (clear_after) or more after its last
    // alarm (40 ms): station 1 updates at odd multiples of 10 ms, so 1050 ms.
    out.clear();
    for (std::int64_t t = 50; t <= 1100; t += 10) {
        sweep(t * kMs, static_cast<int>((t / 10) % 2), 1.0);
    }
    EXPECT_EQ(station_noise(out), std::vector<std::string>{"bs1 cleared at 1050 ms"});
}

TEST_F(EngineTest, AStationNoisyWhileAnotherIsNamedIsNotNamedUntilItsNextOnset) {
    // Station 1 alarms at 10 and 20 ms (NIS 40, 100): named at 20 ms. Station 0 alarms at 30
    // and 40 ms as well: one bad station pulls the estimate, so it is not named. Quiet (NIS 1)
    // until station 1 clears at its first update 1 s after its last alarm (1030 ms); station
    // 0's run test clears unnamed. Station 0's next onset (300 at 2010, 600 at 2030 ms: above
    // its theta of 100) is named.
    state(0);
    const auto sweep = [&](std::int64_t t, int station, double eta) {
        engine.process(UpdateSample{t * kMs, "cf1", "sweep", 0.0, 1.0, eta, false, station}, out);
    };
    sweep(10, 1, 40.0);
    sweep(20, 1, 100.0);
    sweep(30, 0, 40.0);
    sweep(40, 0, 100.0);
    for (std::int64_t t = 50; t <= 1990; t += 10) {
        sweep(t, static_cast<int>((t / 10) % 2), 1.0);
    }
    sweep(2010, 0, 300.0);
    sweep(2030, 0, 600.0);
    EXPECT_EQ(station_noise(out),
              (std::vector<std::string>{"bs1 raised at 20 ms", "bs1 cleared at 1030 ms",
                                        "bs0 raised at 2030 ms"}));
}

TEST_F(EngineTest, StationNoiseIsOnlyTheStationChannelsOfUpdatesThatNameTheirStation) {
    DetectorConfig c = test_config();
    c.residual.channels.push_back(c.residual.channels[0]);
    c.residual.channels[1].name = "heading";
    DetectorEngine e(c);
    // NIS rising by 100 at each update: every one alarms.
    const auto noisy = [&](std::int64_t from_ms, const char* channel, std::optional<int> station) {
        for (int k = 1; k <= 10; ++k) {
            e.process(UpdateSample{(from_ms + 10 * k) * kMs, "cf1", channel, 0.0, 1.0, 100.0 * k,
                                   false, station},
                      out);
        }
    };
    e.process(StateSample{0, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
    noisy(0, "sweep", std::nullopt);  // no station named (a log without it)
    noisy(100, "heading", 1);         // not the station channel
    EXPECT_TRUE(station_noise(out).empty());
    EXPECT_GE(std::count_if(out.begin(), out.end(),
                            [](const DetectionEvent& x) {
                                return x.kind == FaultKind::kRunTest && x.type == EventType::kFault;
                            }),
              2)
        << "both channels were noisy enough for a fault of their own";
    // And with the station channel off, the sweeps of station 1 neither.
    c.residual.station_channel.clear();
    DetectorEngine off(c);
    out.clear();
    off.process(StateSample{0, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
    for (int k = 1; k <= 10; ++k) {
        off.process(UpdateSample{10 * k * kMs, "cf1", "sweep", 0.0, 1.0, 100.0 * k, false, 1}, out);
    }
    EXPECT_TRUE(station_noise(out).empty());
    EXPECT_FALSE(out.empty()) << "the whole channel still raised run_test";
}

TEST_F(EngineTest, ARebootClearsAnActiveStationNoise) {
    state(0);
    engine.process(UpdateSample{10 * kMs, "cf1", "sweep", 0.0, 1.0, 40.0, false, 2}, out);
    engine.process(UpdateSample{20 * kMs, "cf1", "sweep", 0.0, 1.0, 100.0, false, 2}, out);
    ASSERT_EQ(station_noise(out), std::vector<std::string>{"bs2 raised at 20 ms"});
    out.clear();
    state(5000 * kMs);
    state(100 * kMs);  // the clock went back: a reboot
    EXPECT_EQ(station_noise(out), std::vector<std::string>{"bs2 cleared by reboot at 100 ms"});
}

TEST_F(EngineTest, TimeGoingBackMoreThanOneSecondIsAReboot) {
    state(0);
    engine.process(DeckSample{0, "cf1", 2}, out);
    engine.process(DeckSample{5000 * kMs, "cf1", 1}, out);  // deck fault active
    ASSERT_EQ(out.size(), 1u);
    out.clear();
    // Reboot: the vehicle's clock restarts.
    EXPECT_TRUE(engine.process(DeckSample{100 * kMs, "cf1", 1}, out));
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].type, EventType::kReboot);
    EXPECT_EQ(out[0].kind, FaultKind::kReboot);  // its own kind, not a run-test fault
    EXPECT_DOUBLE_EQ(out[0].statistic, 5.0);
    EXPECT_EQ(out[1].detector, Detector::kDeck);
    EXPECT_FALSE(out[1].active);
    EXPECT_TRUE(out[1].cleared_by_reboot);
    EXPECT_EQ(engine.reboots(), 1u);
    // State restarted: 1 deck is now the boot reference, so 1 is no fault and 2 is.
    out.clear();
    engine.process(DeckSample{200 * kMs, "cf1", 1}, out);
    EXPECT_TRUE(out.empty());
    engine.process(DeckSample{300 * kMs, "cf1", 2}, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_TRUE(out[0].active);
}

TEST_F(EngineTest, RebootClearsActiveResidualAndOutageFaults) {
    state(0);
    nis(10 * kMs, 50.0);
    nis(20 * kMs, 100.0);
    states(100 * kMs, 3000 * kMs);  // sweep silent since 20 ms: outage active at the 1.15 s tick
    out.clear();
    state(0);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[0].type, EventType::kReboot);
    EXPECT_EQ(out[1].kind, FaultKind::kRunTest);
    EXPECT_TRUE(out[1].cleared_by_reboot);
    EXPECT_EQ(out[2].kind, FaultKind::kScalarFreq);
    EXPECT_TRUE(out[2].cleared_by_reboot);
}

TEST_F(EngineTest, VehiclesInterleaveIndependently) {
    state(0, "cf1");
    state(0, "cf2");
    nis(10 * kMs, 50.0, "cf1");
    nis(20 * kMs, 100.0, "cf2");  // cf2's first alarm: no run test yet
    nis(30 * kMs, 100.0, "cf1");  // cf1's second: fault
    ASSERT_EQ(count(EventType::kFault), 1u);
    EXPECT_EQ(out.back().vehicle, "cf1");
    // cf2's clock does not constrain cf1's.
    EXPECT_FALSE(state(5 * kMs, "cf2"));
    EXPECT_TRUE(state(40 * kMs, "cf1"));
    EXPECT_EQ(engine.vehicle_count(), 2u);
}

TEST_F(EngineTest, UnconfiguredChannelIsIgnoredByResidualButWatchedForOutage) {
    state(0);
    nis(0, 1e6, "cf1", "position");
    EXPECT_TRUE(out.empty());
    states(100 * kMs, 1100 * kMs);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kOutage);
    EXPECT_EQ(out[0].channel, "position");
    EXPECT_EQ(out[0].kind, FaultKind::kScalarFreq);
}

TEST_F(EngineTest, AStockVehiclesActiveStationsAreTheLighthouseOutageChannel) {
    const auto stock = [&](std::int64_t t, std::uint16_t bs, bool deck) {
        StateSample s{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true};
        s.bs_active = bs;
        s.lighthouse_deck = deck;
        return engine.process(s, out);
    };
    // Stations in use until 2 s, then none: the outage 1.1 s after the last one in use.
    for (std::int64_t t = 0; t <= 2000 * kMs; t += 10 * kMs) {
        stock(t, 0b11, false);
    }
    for (std::int64_t t = 2010 * kMs; t <= 3200 * kMs; t += 10 * kMs) {
        stock(t, 0, false);
    }
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kOutage);
    EXPECT_EQ(out[0].channel, kLighthouseChannel);
    EXPECT_TRUE(out[0].active);
    EXPECT_EQ(out[0].t_us, 3100 * kMs);
    stock(3300 * kMs, 0b01, false);  // one station back: cleared
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
}

// The firmware refreshes bsActive, and its logged angles, only while its deck's frames arrive:
// a deck gone leaves both bits set and the angles still. With the angles' freshness, the
// lighthouse channel's last update is the last sample with a moving angle, 2.0 s, and the
// outage comes 1.1 s later although every sample still says 0b11.
TEST_F(EngineTest, AFrozenStationMapOverFrozenAnglesIsAnOutage) {
    const auto stock = [&](DetectorEngine& e, std::int64_t t, std::uint16_t bits,
                           std::uint16_t fresh) {
        StateSample s{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true};
        s.bs_active = bits;
        s.stations_fresh = fresh;
        return e.process(s, out);
    };
    // Each station's angles move every 40 ms, alternately: most samples have none fresh.
    const auto flowing = [](std::int64_t t) {
        const auto k = (t / (10 * kMs)) % 4;
        return static_cast<std::uint16_t>(k == 0 ? 0b01 : k == 2 ? 0b10 : 0);
    };
    for (std::int64_t t = 0; t <= 2000 * kMs; t += 10 * kMs) {
        stock(engine, t, 0b11, flowing(t));
    }
    EXPECT_TRUE(out.empty());
    for (std::int64_t t = 2010 * kMs; t <= 3200 * kMs; t += 10 * kMs) {
        stock(engine, t, 0b11, 0);
    }
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].channel, kLighthouseChannel);
    EXPECT_EQ(out[0].kind, FaultKind::kScalarFreq);
    EXPECT_EQ(out[0].t_us, 3100 * kMs);
    stock(engine, 3210 * kMs, 0b11, 0b01);  // an angle moves again: positions, cleared
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
    // Stations 2 and up log no angles: bsActive is taken as it is for them.
    DetectorEngine other(test_config());
    for (std::int64_t t = 0; t <= 3200 * kMs; t += 10 * kMs) {
        stock(other, t, 0b100, 0);
    }
    EXPECT_EQ(out.size(), 2u);
}

// One station of two unused for 1.1 s while the other stays: station_lost on bs1 from the
// outage detector, a warning of its own, and no outage.
TEST_F(EngineTest, AStockVehiclesSingleLostStationIsAWarningNotAnOutage) {
    const auto stock = [&](std::int64_t t, std::uint16_t bits) {
        StateSample s{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true};
        s.bs_active = bits;
        return engine.process(s, out);
    };
    for (std::int64_t t = 0; t <= 2000 * kMs; t += 10 * kMs) {
        stock(t, 0b11);
    }
    for (std::int64_t t = 2010 * kMs; t <= 3200 * kMs; t += 10 * kMs) {
        stock(t, 0b01);
    }
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kOutage);
    EXPECT_EQ(out[0].kind, FaultKind::kStationLost);
    EXPECT_EQ(out[0].channel, "bs1");
    EXPECT_EQ(out[0].t_us, 3100 * kMs);
    EXPECT_DOUBLE_EQ(out[0].statistic, 1.1);
    EXPECT_DOUBLE_EQ(out[0].threshold, 1.1);
    // The residual service's engine (outage off) says nothing of it.
    DetectorConfig c = test_config();
    c.outage.enabled = false;
    DetectorEngine residual_only(c);
    std::vector<DetectionEvent> none;
    for (std::int64_t t = 0; t <= 3200 * kMs; t += 10 * kMs) {
        StateSample s{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true};
        s.bs_active = t <= 2000 * kMs ? 0b11 : 0b01;
        residual_only.process(s, none);
    }
    EXPECT_TRUE(none.empty());
}

// The same on the innovation stream: stations 0 and 1 alternate every 20 ms until 2.0 s, then
// only station 0. Station 1's last update is at 1.98 s; the states count it in use while it came
// within 100 ms (kStationInUseUs), through 2.08 s; lost 1.1 s later, at 3.18 s, and no outage.
TEST_F(EngineTest, ASingleLostStationOnTheInnovationStreamIsTheSameWarning) {
    const auto fly = [&](std::int64_t from, std::int64_t to, bool station1, bool any) {
        for (std::int64_t t = from; t <= to; t += 10 * kMs) {
            const int b = static_cast<int>((t / (20 * kMs)) % 2);
            if (any && t % (20 * kMs) == 0 && (b == 0 || station1)) {
                UpdateSample u{t, "cf1", "sweep", 0.1, 1.0, std::nullopt};
                u.basestation = b;
                engine.process(u, out);
            }
            engine.process(StateSample{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
        }
    };
    fly(0, 2000 * kMs, true, true);
    EXPECT_TRUE(out.empty());
    fly(2010 * kMs, 3300 * kMs, false, true);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kOutage);
    EXPECT_EQ(out[0].kind, FaultKind::kStationLost);
    EXPECT_EQ(out[0].channel, "bs1");
    EXPECT_EQ(out[0].t_us, 3180 * kMs);
    EXPECT_TRUE(out[0].active);
    // Station 1 back: cleared at the first state that counts it in use again.
    out.clear();
    fly(3310 * kMs, 3400 * kMs, true, true);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_FALSE(out[0].active);
    EXPECT_EQ(out[0].t_us, 3340 * kMs);  // its first update since, at 3.34 s
    // Every station gone: the sweep channel's outage, no station blamed.
    out.clear();
    fly(3410 * kMs, 5000 * kMs, true, false);
    ASSERT_FALSE(out.empty());
    for (const auto& e : out) {
        EXPECT_NE(e.kind, FaultKind::kStationLost) << "at " << e.t_us;
    }
    EXPECT_EQ(out[0].kind, FaultKind::kScalarFreq);
    EXPECT_EQ(out[0].channel, "sweep");
}

TEST_F(EngineTest, PredictedUpdatesAndUpdatesWithoutAStationTellNoStation) {
    // A stock vehicle's predicted angles name their station too, but are no evidence that its
    // light reaches the deck; updates without a station (another channel) name none.
    for (std::int64_t t = 0; t <= 3000 * kMs; t += 10 * kMs) {
        UpdateSample u{t, "cf1", t <= 1000 * kMs ? "sweep" : "position", 0.1, 1.0, std::nullopt};
        if (t <= 1000 * kMs) {
            u.basestation = static_cast<int>((t / (10 * kMs)) % 2);
            u.predicted = true;
        }
        engine.process(u, out);
        engine.process(StateSample{t, "cf1", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
    }
    for (const auto& e : out) {
        EXPECT_NE(e.kind, FaultKind::kStationLost) << "at " << e.t_us;
    }
}

TEST_F(EngineTest, PredictedUpdatesFeedTheRunTestButNotTheOutageWatch) {
    // A stock vehicle's host residual: large predicted NIS raise the run test as measured ones
    // do, but its sweep channel is never an outage channel, however the predictions stop.
    state(0);
    const auto predicted = [&](std::int64_t t, double eta) {
        UpdateSample u{t, "cf1", "sweep", 0.0, 1.0, eta};
        u.predicted = true;
        return engine.process(u, out);
    };
    predicted(10 * kMs, 50.0);
    predicted(100 * kMs, 100.0);
    ASSERT_EQ(count(EventType::kFault), 1u);
    EXPECT_EQ(out.back().kind, FaultKind::kRunTest);
    out.clear();
    states(200 * kMs, 3000 * kMs);  // nothing on the sweep channel for 2.9 s
    for (const auto& e : out) {
        EXPECT_NE(e.detector, Detector::kOutage) << "at " << e.t_us;
    }
    // The same silence after a measured update is an outage.
    nis(3010 * kMs, 0.5);
    out.clear();
    states(3100 * kMs, 4200 * kMs);
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out[0].detector, Detector::kOutage);
}

TEST_F(EngineTest, ALighthouseDeckThatNeverSeesAStationIsAnOutageFromTakeOff) {
    const auto stock = [&](std::int64_t t, bool deck) {
        StateSample s{t, "cf2", {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true};
        s.bs_active = 0;
        s.lighthouse_deck = deck;
        return engine.process(s, out);
    };
    for (std::int64_t t = 0; t <= 1200 * kMs; t += 10 * kMs) {
        stock(t, false);
    }
    EXPECT_TRUE(out.empty()) << "no deck, no station ever in use: nothing to lose";
    for (std::int64_t t = 1210 * kMs; t <= 2400 * kMs; t += 10 * kMs) {
        stock(t, true);
    }
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].channel, kLighthouseChannel);
    // At the first sample with the deck known: silent since take-off for more than 1.1 s.
    EXPECT_EQ(out[0].t_us, 1210 * kMs);
    EXPECT_DOUBLE_EQ(out[0].statistic, 1.21);
}

TEST_F(EngineTest, PeriodicEventsPrecedeTheSampleThatRevealsThem) {
    state(0);
    nis(0, 0.0);
    state(400 * kMs);
    state(800 * kMs);
    nis(1200 * kMs, 50.0);  // the outage at 1.1 s is reported before this update's events
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[0].t_us, 1100 * kMs);
    EXPECT_TRUE(out[0].active);
    EXPECT_EQ(out[1].t_us, 1200 * kMs);
    EXPECT_FALSE(out[1].active);  // updates returned
    EXPECT_EQ(out[2].type, EventType::kViolation);
}

TEST_F(EngineTest, AStateFasterThan30MetresPerSecondIsOutOfRangeAndChangesNothing) {
    // As a corrupted log packet would carry it: one velocity with its exponent flipped.
    state(0);
    EXPECT_FALSE(
        engine.process(StateSample{10 * kMs, "cf1", {3e30, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out));
    EXPECT_EQ(engine.counters().rejected[static_cast<std::size_t>(RejectReason::kOutOfRange)], 1u);
    EXPECT_TRUE(
        engine.process(StateSample{20 * kMs, "cf1", {29.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out))
        << "29 m/s is in range";
}

TEST_F(EngineTest, AGapInTheTelemetryIsNotAnOutage) {
    // Telemetry stops at 0.3 s of vehicle time (a gateway restarting) and resumes at 10 s: the
    // sweep updates of the gap were not seen, not missing. Silence counts from 10 s: the outage
    // comes 1.1 s later, at 11.1 s, unless an update comes first.
    state(0);
    nis(0, 0.0);
    states(100 * kMs, 300 * kMs);
    states(10000 * kMs, 11000 * kMs);
    EXPECT_TRUE(out.empty()) << "an outage decided for the gap, at " << out[0].t_us;
    states(11100 * kMs, 11200 * kMs);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 11100 * kMs);
    EXPECT_EQ(out[0].kind, FaultKind::kScalarFreq);
    EXPECT_DOUBLE_EQ(out[0].statistic, 1.1);  // the silence seen
}

TEST_F(EngineTest, AGapShorterThanHalfASecondIsSilenceAsAnyOther) {
    state(0);
    nis(0, 0.0);
    state(450 * kMs);  // 450 ms without a sample: within kTelemetryGapUs
    state(900 * kMs);
    states(1000 * kMs, 1100 * kMs);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 1100 * kMs);
}

TEST_F(EngineTest, UserRulesReachTheEngine) {
    DetectorConfig c = test_config();
    UserRule r;
    r.name = "deck_hot";
    r.variable = "myDeck.temp";
    r.kind = UserRuleKind::kAbove;
    r.threshold = 60.0;
    c.user_rules = {r};
    DetectorEngine e(c);
    e.process(VarSample{0, "cf1", "myDeck.temp", 61.0}, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kUser);
    EXPECT_EQ(out[0].channel, "deck_hot");
    EXPECT_DOUBLE_EQ(out[0].statistic, 61.0);
    EXPECT_DOUBLE_EQ(out[0].threshold, 60.0);
}

// The Flow deck's ranger (kDeckLiveness): a zrange that stops changing for the stuck timeout is
// a lost deck, fault kind ow on the deck detector, cleared by the next change. Evaluated at
// 20 Hz (every 50 ms), so the fault comes at the first evaluation instant >= last change + 1 s.
TEST_F(EngineTest, AStillRangerIsALostDeck) {
    DetectorConfig c = test_config();
    c.deck.stuck_timeout_s = 1.0;
    DetectorEngine e(c);
    // 500, 501, 502, 503, 500, ... every 100 ms up to 2.0 s (500 there), then 500 for good.
    for (int i = 0; i <= 20; ++i) {
        e.process(VarSample{i * 100 * kMs, "cf1", "range.zrange", 500.0 + (i % 4)}, out);
    }
    EXPECT_TRUE(out.empty());
    for (int i = 21; i <= 40; ++i) {
        e.process(VarSample{i * 100 * kMs, "cf1", "range.zrange", 500.0}, out);
    }
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].detector, Detector::kDeck);
    EXPECT_EQ(out[0].kind, FaultKind::kOw);
    EXPECT_EQ(out[0].channel, "range.zrange");
    EXPECT_TRUE(out[0].active);
    // The last change was 503 -> 500 at 2.0 s: still for 1 s at 3.0 s.
    EXPECT_EQ(out[0].t_us, 3000 * kMs);
    EXPECT_DOUBLE_EQ(out[0].threshold, 1.0);
    e.process(VarSample{4100 * kMs, "cf1", "range.zrange", 640.0}, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
}

TEST_F(EngineTest, NoDeckLivenessWithTheDeckDetectorOff) {
    DetectorConfig c = test_config();
    c.deck.enabled = false;
    DetectorEngine e(c);
    for (int i = 0; i <= 40; ++i) {
        e.process(VarSample{i * 100 * kMs, "cf1", "range.zrange", 500.0}, out);
    }
    EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace cfguard::core
