// SPDX-License-Identifier: Apache-2.0
// The stock override path on the real Crazyflie firmware (SITL): the vehicle is taken off with
// the high-level commander (its motors spin), then given each stock override the gateway can
// send, executed as the gateway executes it (session::StockOverride, the emergency stop the
// gateway picks for the protocol); the test reads the firmware's own motor outputs and
// supervisor bits. Each case needs a fresh firmware process (the supervisor locks after a
// landing): stock_override_sitl_test.sh starts one per case and passes its URI in
// CFGUARD_SITL_URI. Each case prints one `truth:` line for docs/protocol.md's table.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <optional>
#include <string>
#include <thread>

#include "cfguard/core/detector_engine.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/setpoint.hpp"
#include "cfguard/link/link.hpp"
#include "cfguard/session/session.hpp"
#include "cfguard/session/stock_override.hpp"

namespace cfguard::gateway {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using core::Axis;
using core::AxisMode;

constexpr std::uint16_t kArmed = 1u << 1;  // supervisor.info bits (reference §6.6)
constexpr std::uint16_t kFlying = 1u << 4;
constexpr std::uint16_t kLocked = 1u << 6;

/// One vehicle: its session, the latest motors and supervisor bits, and the high-level
/// commander's replies handed to a StockOverride when one runs.
struct Vehicle {
    std::unique_ptr<session::Session> s;
    std::array<double, 4> motors{};
    std::uint16_t bits = 0;
    session::StockOverride* stock = nullptr;

    [[nodiscard]] bool spinning() const {
        return std::all_of(motors.begin(), motors.end(), [](double m) { return m > 0.0; });
    }
    [[nodiscard]] bool stopped() const {
        return std::all_of(motors.begin(), motors.end(), [](double m) { return m == 0.0; });
    }
    /// Polls (and runs the override's stream) until `done` or `timeout`; false on timeout.
    bool run_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
        const auto end = Clock::now() + timeout;
        while (Clock::now() < end) {
            if (stock != nullptr) {
                if (auto p = stock->due(Clock::now())) {
                    s->send(*p);
                }
            }
            if (!s->poll(2ms)) {
                ADD_FAILURE() << "link lost";
                return false;
            }
            if (done()) {
                return true;
            }
        }
        return false;
    }
};

std::optional<Vehicle> connect_and_take_off() {
    const char* uri = std::getenv("CFGUARD_SITL_URI");
    if (uri == nullptr) {
        return std::nullopt;
    }
    auto opened = link::open_link(uri);
    if (!std::holds_alternative<std::unique_ptr<link::Link>>(opened)) {
        ADD_FAILURE() << std::get<std::string>(opened);
        return std::nullopt;
    }
    Vehicle v;
    v.s = std::make_unique<session::Session>(
        std::move(std::get<std::unique_ptr<link::Link>>(opened)));
    // run.sh returns at the firmware's handshake; its CRTP tasks may still be starting (seconds
    // on a loaded machine): connect as the gateway does, again until it answers.
    std::optional<std::string> error = v.s->connect();
    for (int attempt = 1; error && attempt < 10; ++attempt) {
        std::this_thread::sleep_for(500ms);
        error = v.s->connect();
    }
    if (error) {
        ADD_FAILURE() << *error;
        return std::nullopt;
    }
    const auto block = v.s->add_block(
        {"truth", {"motor.m1", "motor.m2", "motor.m3", "motor.m4", "supervisor.info"}, 10, {}});
    if (const auto* e = std::get_if<std::string>(&block)) {
        ADD_FAILURE() << *e;
        return std::nullopt;
    }
    return v;
}

/// Takes off to 0.5 m over 1 s and waits until every motor spins and the supervisor says
/// flying.
bool take_off(Vehicle& v) {
    v.s->on_log = [&v](const session::LogSample& x) {
        if (*x.block != "truth") {
            return;
        }
        for (std::size_t i = 0; i < 4; ++i) {
            v.motors[i] = x.values[i];
        }
        v.bits = static_cast<std::uint16_t>(x.values[4]);
    };
    v.s->on_other = [&v](const crtp::Packet& p) {
        const auto r = crtp::decode_hl_reply(p);
        if (const auto* reply = std::get_if<crtp::HlReply>(&r); reply && v.stock) {
            if (auto next = v.stock->on_hl_reply(reply->command, reply->result, Clock::now())) {
                v.s->send(*next);
            }
        }
    };
    // The stationary IMU has to calibrate the gyro bias before the supervisor lets it arm.
    if (!v.run_until([&] { return (v.bits & kArmed) != 0; }, 10s)) {
        ADD_FAILURE() << "never armed, supervisor.info " << v.bits;
        return false;
    }
    v.s->send(crtp::hl_takeoff(0.5f, 0.0f, true, 1.0f));
    if (!v.run_until([&] { return v.spinning() && (v.bits & kFlying) != 0; }, 3s)) {
        ADD_FAILURE() << "no take-off: motors " << v.motors[0] << ", supervisor.info " << v.bits;
        return false;
    }
    return v.run_until([] { return false; }, 1500ms) || true;  // into the hover
}

void truth(const char* override, const char* sent, double stop_s, const Vehicle& v) {
    std::printf("truth: %s | %s | %s | supervisor.info %u%s\n", override, sent,
                stop_s < 0
                    ? "motors still spinning"
                    : ("all motors 0 after " + std::to_string(stop_s).substr(0, 4) + " s").c_str(),
                v.bits, (v.bits & kLocked) != 0 ? " (locked)" : "");
}

/// Each case: a vehicle connected, armed and hovering after a high-level take-off.
class FirmwareStockOverride : public ::testing::Test {
protected:
    void SetUp() override {
        if (std::getenv("CFGUARD_SITL_URI") == nullptr) {
            GTEST_SKIP() << "CFGUARD_SITL_URI not set (run by stock_override_sitl_test.sh)";
        }
        // Fatal, so that no test body runs without its vehicle (a skip after a failure would
        // not stop it).
        vehicle_ = connect_and_take_off();
        ASSERT_TRUE(vehicle_) << "no vehicle at CFGUARD_SITL_URI";
        ASSERT_TRUE(take_off(*vehicle_));
    }
    std::optional<Vehicle> vehicle_;
};

crtp::Override straight_down() {
    crtp::Override o{};
    o.action = core::Action::kDescent;
    o.levelout_timeout_ms = 0;
    o.descent_timeout_ms = 3000;
    o.descent.set(Axis::kX, AxisMode::kVelocity, 0.0);
    o.descent.set(Axis::kY, AxisMode::kVelocity, 0.0);
    o.descent.set(Axis::kZ, AxisMode::kAbs, 0.0);
    return o;
}

TEST_F(FirmwareStockOverride, AStraightDescentLandsUnderTheHighLevelCommander) {
    auto& v = vehicle_;
    const auto start = Clock::now();
    session::StockOverride stock(straight_down(), 0.5f, v->s->info().protocol_version, start);
    v->stock = &stock;
    // The planner lands from wherever the estimate is (the SITL has no physics), over at least
    // 1 s, and stops the motors at the end of the landing.
    const bool stopped = v->run_until([&] { return v->stopped(); }, 5s);
    EXPECT_EQ(stock.handover(), session::StockOverride::Handover::kLanding)
        << "the firmware answered GO_TO and LAND_2";
    EXPECT_TRUE(stopped) << "motors " << v->motors[0];
    truth("descent, straight down", "GO_TO (v1 below protocol 8), LAND_2, NOTIFY_SETPOINT_STOP",
          stopped ? std::chrono::duration<double>(Clock::now() - start).count() : -1.0, *v);
}

TEST_F(FirmwareStockOverride, AStreamedDescentFliesUntilItsStopSetpoint) {
    auto& v = vehicle_;
    // Roll and pitch held level, z velocity down: altHold, which LAND_2 cannot fly.
    crtp::Override o{};
    o.action = core::Action::kLeveloutThenDescent;
    o.levelout_timeout_ms = 1000;
    o.descent_timeout_ms = 1500;
    o.levelout.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    o.levelout.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    o.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    o.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    o.descent.set(Axis::kZ, AxisMode::kVelocity, -0.3);
    const auto start = Clock::now();
    session::StockOverride stock(o, 0.5f, v->s->info().protocol_version, start);
    stock.descend_now(start + 1000ms);
    v->stock = &stock;
    ASSERT_EQ(stock.handover(), session::StockOverride::Handover::kNone);
    // While the stream runs (levelout, then descent) the commander flies it: motors on.
    bool spun_throughout = true;
    v->run_until(
        [&] {
            spun_throughout = spun_throughout && v->spinning();
            return Clock::now() - start > 2300ms;
        },
        3s);
    EXPECT_TRUE(spun_throughout) << "the streamed setpoints keep the motors running";
    EXPECT_NE(v->bits & kFlying, 0) << "still flying while streamed";
    // Then the stop setpoint (2.5 s in, for 300 ms): motors off.
    const bool stopped = v->run_until([&] { return v->stopped(); }, 2s);
    EXPECT_TRUE(stopped) << "motors " << v->motors[0];
    truth("levelout then descent, streamed (zDistance, then altHold)",
          "setpoints at 50 Hz for 2.5 s, then the stop setpoint",
          stopped ? std::chrono::duration<double>(Clock::now() - start).count() : -1.0, *v);
}

TEST_F(FirmwareStockOverride, TheStopSetpointCutsTheMotorsAtOnce) {
    auto& v = vehicle_;
    const auto start = Clock::now();
    const auto stop = std::get<crtp::Packet>(crtp::encode_setpoint(crtp::StopSetpoint{}));
    // Repeated at 50 Hz until the motors stop, as the gateway streams its stop setpoint: the
    // SITL's link queue drops a single packet now and then (sitl.sh).
    auto sent = start - 1s;
    const bool stopped = v->run_until(
        [&] {
            if (Clock::now() - sent >= 20ms) {
                v->s->send(stop);
                sent = Clock::now();
            }
            return v->stopped();
        },
        1s);
    EXPECT_TRUE(stopped) << "motors " << v->motors[0];
    truth("the stop setpoint alone", "commander setpoint type 0, at 50 Hz until stopped",
          stopped ? std::chrono::duration<double>(Clock::now() - start).count() : -1.0, *v);
}

TEST_F(FirmwareStockOverride, FreefallIsTheEmergencyStopAndLocksTheSupervisor) {
    auto& v = vehicle_;
    const int protocol = v->s->info().protocol_version;
    const auto start = Clock::now();
    // Sent as the gateway sends it: again every 20 ms for 0.5 s, since one packet can be lost.
    const auto estop = session::stock_emergency_stop(protocol);
    auto sent = start - 1s;
    const bool stopped = v->run_until(
        [&] {
            if (Clock::now() - start <= 500ms && Clock::now() - sent >= 20ms) {
                v->s->send(estop);
                sent = Clock::now();
            }
            return v->stopped();
        },
        1s);
    const double stop_s = std::chrono::duration<double>(Clock::now() - start).count();
    EXPECT_TRUE(stopped) << "motors " << v->motors[0];
    const bool locked = v->run_until([&] { return (v->bits & kLocked) != 0; }, 3s);
    EXPECT_TRUE(locked) << "supervisor.info " << v->bits;
    std::printf("truth-note: freefall: motors 0 after %.2f s, the supervisor locked after %.2f s\n",
                stop_s, std::chrono::duration<double>(Clock::now() - start).count());
    // Latched: a take-off is refused now.
    v->s->send(crtp::hl_takeoff(0.5f, 0.0f, true, 1.0f));
    EXPECT_FALSE(v->run_until([&] { return v->spinning(); }, 1s)) << "no take-off once locked";
    truth("freefall",
          protocol >= 12 ? "supervisor EMERGENCY_STOP, every 20 ms for 0.5 s"
                         : "localization EMERGENCY_STOP, every 20 ms for 0.5 s",
          stopped ? stop_s : -1.0, *v);
}

// Not an override: the stock outage path's inputs as the real firmware gives them. Its deck
// memory names a Lighthouse deck, its log says no station is in use (the deck sees no light),
// and the detector engine fed with them, as cfguard-outage is, reports the total outage 1.1 s
// after it first sees the vehicle flying (fed from the hover on).
TEST(FirmwareStockOutage, AFlyingVehicleWhoseDeckSeesNoLightIsATotalOutage) {
    if (std::getenv("CFGUARD_SITL_URI") == nullptr) {
        GTEST_SKIP() << "CFGUARD_SITL_URI not set";
    }
    auto v = connect_and_take_off();
    ASSERT_TRUE(v) << "no vehicle at CFGUARD_SITL_URI";
    const auto& info = v->s->info();
    EXPECT_TRUE(info.memory_errors.empty()) << info.memory_errors.front();
    EXPECT_EQ(info.deck_names(), "Lighthouse4, Flow2") << "from the one-wire memories";
    ASSERT_TRUE(info.has_lighthouse_deck());
    const auto lighthouse = v->s->add_block({"lighthouse", {"lighthouse.bsActive"}, 10, {}});
    ASSERT_TRUE(std::holds_alternative<std::uint8_t>(lighthouse));
    core::DetectorEngine engine(core::default_detector_config());
    std::vector<core::DetectionEvent> events;
    std::optional<std::int64_t> took_off_us;
    std::optional<std::uint16_t> bs_active;
    ASSERT_TRUE(take_off(*v));
    const auto on_motors = v->s->on_log;
    v->s->on_log = [&](const session::LogSample& x) {
        if (*x.block == "lighthouse") {
            bs_active = static_cast<std::uint16_t>(x.values[0]);
            return;
        }
        on_motors(x);
        const bool flying = (v->bits & kFlying) != 0;
        const std::int64_t t_us = std::int64_t{x.vehicle_ms} * 1000;
        if (flying && !took_off_us) {
            took_off_us = t_us;
        }
        core::StateSample s{t_us, "sitl", {0.0, 0.0, 0.0}, {0.0, 0.0, 0.5}, flying};
        s.bs_active = bs_active;
        s.lighthouse_deck = info.has_lighthouse_deck();
        engine.process(s, events);
    };
    v->run_until([&] { return !events.empty(); }, 3s);
    ASSERT_TRUE(bs_active.has_value());
    EXPECT_EQ(*bs_active, 0) << "no light, no station in use";
    ASSERT_EQ(events.size(), 1u);
    EXPECT_EQ(events[0].detector, core::Detector::kOutage);
    EXPECT_EQ(events[0].channel, core::kLighthouseChannel);
    EXPECT_TRUE(events[0].active);
    ASSERT_TRUE(took_off_us);
    const double after_s = static_cast<double>(events[0].t_us - *took_off_us) / 1e6;
    EXPECT_GE(after_s, 1.1);
    EXPECT_LE(after_s, 1.2) << "the 20 Hz evaluation after 1.1 s of silence while flying";
    std::printf("truth-note: no light: the lighthouse outage %.2f s into the flight\n", after_s);
}

// Not an override: what a stock vehicle's sweep angles are predicted from. The official client
// wrote base station 1's geometry and calibration into the firmware's Lighthouse memory
// (lighthouse_write_sitl.py, the values of tests/fixtures/lighthouse_memory/cflib_bytes.py);
// the session reads them back at connect, and no other station (the firmware's 4 pages, the
// other three never given a geometry).
TEST(FirmwareStockLighthouse, TheStationTheOfficialClientWroteIsReadAtConnect) {
    if (std::getenv("CFGUARD_SITL_LIGHTHOUSE_WRITTEN") == nullptr) {
        GTEST_SKIP() << "needs lighthouse_write_sitl.py run first";
    }
    auto opened = link::open_link(std::getenv("CFGUARD_SITL_URI"));
    ASSERT_TRUE(std::holds_alternative<std::unique_ptr<link::Link>>(opened));
    session::Session s(std::move(std::get<std::unique_ptr<link::Link>>(opened)));
    std::optional<std::string> error = s.connect();
    for (int attempt = 1; error && attempt < 10; ++attempt) {
        std::this_thread::sleep_for(500ms);
        error = s.connect();
    }
    ASSERT_FALSE(error) << *error;
    const auto& info = s.info();
    EXPECT_TRUE(info.memory_errors.empty()) << info.memory_errors.front();
    ASSERT_EQ(info.lighthouse.size(), 1u);
    const auto& bs = info.lighthouse[0];
    EXPECT_EQ(bs.id, 1);
    EXPECT_FLOAT_EQ(bs.geometry.origin[0], -1.9F);
    EXPECT_EQ(bs.geometry.origin[1], 2.25F);
    EXPECT_EQ(bs.geometry.rotation[1][2], -2.0F);
    EXPECT_EQ(bs.geometry.rotation[2][0], 3.5F);
    ASSERT_TRUE(bs.calibration);
    EXPECT_FLOAT_EQ(bs.calibration->sweep[0].phase, -0.005F);
    EXPECT_FLOAT_EQ(bs.calibration->sweep[1].tilt, 1.04F);
    EXPECT_FLOAT_EQ(bs.calibration->sweep[1].gibphase, 3.1F);
    EXPECT_EQ(bs.calibration->uid, 0xC0FFEE42U);
    std::printf("truth-note: lighthouse memory: the station cflib wrote read back at connect\n");
}

}  // namespace
}  // namespace cfguard::gateway
