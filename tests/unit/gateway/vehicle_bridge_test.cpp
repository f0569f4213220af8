// SPDX-License-Identifier: Apache-2.0
// The gateway's bridge on a stepped clock: a simulated Crazyflie (the simulator and its CRTP
// side, as cfguard-sim serves them) is the other end of its link, and the test's clock is the
// vehicle's time, so every timeout and period below is exact and the test takes no real time.
// Expected packets are read with the byte layouts of reference §6 (commander, high-level
// commander, supervisor) and docs/protocol.md (the extension), not with the bridge's encoders.
#include "vehicle_bridge.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>

#include "cfguard/sim/crtp_vehicle.hpp"
#include "cfguard/sim/scenario.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::gateway::app {
namespace {

using namespace std::chrono_literals;
using crtp::Packet;
using Ms = std::chrono::milliseconds;

/// The test's time: it moves only when the world runs.
class SteppedClock final : public session::Clock {
public:
    [[nodiscard]] time_point now() const override { return t_; }
    [[nodiscard]] std::uint64_t stamp_ns() const override {
        return static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::nanoseconds>(t_.time_since_epoch()).count());
    }
    void advance(Ms d) { t_ += d; }

private:
    time_point t_{std::chrono::hours(1)};
};

/// One simulated Crazyflie at 1 kHz on the stepped clock, and what the bridge sent it.
class World {
public:
    World(const sim::Scenario& scenario, sim::CrtpVehicleOptions options)
        : sim_(scenario, 7), vehicle_(sim_, options) {}

    /// `ms` of the vehicle's time: the simulator stepped, what it streams queued for the bridge.
    void run(Ms ms) {
        for (Ms i{0}; i < ms; ++i) {
            step_once();
        }
    }
    /// Until the simulator's clock reads `t_s`.
    void run_until(double t_s) {
        while (sim_.t_us() < static_cast<std::int64_t>(t_s * 1e6)) {
            step_once();
        }
    }
    void from_bridge(const Packet& p) {
        sent_.push_back({sim_.t_us(), p});
        if (drop && drop(p)) {
            return;
        }
        scratch_.clear();
        vehicle_.receive(p, scratch_);
        to_inbox();
    }
    /// The next packet for the bridge; an empty inbox waits (the clock moves) up to `wait`.
    std::optional<Packet> to_bridge(Ms wait) {
        for (Ms waited{0}; inbox_.empty() && waited < wait; ++waited) {
            step_once();
        }
        if (inbox_.empty()) {
            return std::nullopt;
        }
        Packet p = inbox_.front();
        inbox_.pop_front();
        return p;
    }

    struct Sent {
        std::int64_t t_us;  // the vehicle's time when the bridge sent it
        Packet packet;
    };
    [[nodiscard]] const std::vector<Sent>& sent() const { return sent_; }
    [[nodiscard]] const sim::Simulator& sim() const { return sim_; }
    [[nodiscard]] const sim::CrtpVehicle& vehicle() const { return vehicle_; }
    SteppedClock& clock() { return clock_; }
    /// Packets from the bridge, and to it, this drops (a lossy link); none when unset.
    std::function<bool(const Packet&)> drop;
    std::function<bool(const Packet&)> drop_to_bridge;
    /// What becomes of a packet to the bridge on its way (a link without a checksum).
    std::function<Packet(const Packet&)> corrupt_to_bridge;

private:
    void step_once() {
        sim_.step(nullptr, nullptr);
        scratch_.clear();
        vehicle_.tick(scratch_);
        to_inbox();
        clock_.advance(1ms);
    }
    void to_inbox() {
        for (const auto& p : scratch_) {
            if (!drop_to_bridge || !drop_to_bridge(p)) {
                inbox_.push_back(corrupt_to_bridge ? corrupt_to_bridge(p) : p);
            }
        }
    }

    sim::Simulator sim_;
    sim::CrtpVehicle vehicle_;
    SteppedClock clock_;
    std::deque<Packet> inbox_;
    std::vector<Packet> scratch_;
    std::vector<Sent> sent_;
};

/// The bridge's end of the world's link.
class WorldLink final : public link::Link {
public:
    explicit WorldLink(World& w) : w_(w) {}
    bool send(const Packet& p) override {
        ++stats_.sent;
        w_.from_bridge(p);
        return true;
    }
    std::optional<Packet> receive(Ms timeout) override {
        auto p = w_.to_bridge(timeout);
        stats_.received += p ? 1 : 0;
        return p;
    }
    [[nodiscard]] link::LinkStats stats() const override { return stats_; }

private:
    World& w_;
    link::LinkStats stats_;
};

struct Published {
    std::vector<msg::InnovationBatch> innovations;
    std::vector<msg::OverrideAck> acks;
    std::vector<msg::State> states;
    std::vector<msg::Capability> capabilities;
    std::vector<msg::Decks> decks;
    std::vector<msg::LinkStatus> links;
};

// Packets as reference §6 and docs/protocol.md lay them out.
bool is_extension_message(const Packet& p, std::uint8_t type) {
    return p.port() == 13 && p.channel() == 2 && p.payload().size() >= 2 && p.payload()[1] == type;
}
bool is_override(const Packet& p) { return is_extension_message(p, 1); }
bool is_override_setpoints(const Packet& p) { return is_extension_message(p, 4); }
bool is_log_start(const Packet& p) {  // START_BLOCK_V2 (log control, command 8)
    return p.port() == 5 && p.channel() == 1 && !p.payload().empty() && p.payload()[0] == 8;
}
bool is_commander_setpoint(const Packet& p) {
    return p.port() == 3 || (p.port() == 7 && p.channel() == 0);
}
bool is_notify_setpoint_stop(const Packet& p) {
    return p.port() == 7 && p.channel() == 1 && !p.payload().empty() && p.payload()[0] == 0;
}
bool is_high_level(const Packet& p, std::uint8_t command) {
    return p.port() == 8 && p.channel() == 0 && !p.payload().empty() && p.payload()[0] == command;
}
float float_at(std::span<const std::uint8_t> bytes, std::size_t at) {  // little-endian f32
    float f = 0.0f;
    std::memcpy(&f, bytes.data() + at, sizeof f);
    return f;
}
/// A log data packet: block id, 24-bit ms timestamp (little-endian), values (reference §2).
bool is_log_data(const Packet& p) {
    return p.port() == 5 && p.channel() == 2 && p.payload().size() >= 4;
}
/// The decks block's: its only variable, cfguard.decks, is one uint8 (docs/protocol.md).
bool is_deck_count(const Packet& p) { return is_log_data(p) && p.payload().size() == 5; }
/// The attitude block's (docs/protocol.md): roll, pitch, yaw as floats, supervisor.info (u16,
/// payload bytes 16-17), pm.vbat, stabilizer.thrust, bsActive, bsReceive: 26 bytes of values,
/// as many as the IMU block's, which has no battery voltage at bytes 18-21.
bool is_attitude(const Packet& p) {
    if (!is_log_data(p) || p.payload().size() != 30) {
        return false;
    }
    const float vbat = float_at(p.payload(), 18);
    return vbat > 3.0f && vbat < 4.5f;
}
/// `p` with byte `at` of its payload xor'ed with `mask`: one corrupted byte.
Packet with_byte_flipped(const Packet& p, std::size_t at, std::uint8_t mask) {
    std::array<std::uint8_t, Packet::kMaxPayload + 1> raw{};
    const std::size_t n = p.serialize(raw);
    raw[1 + at] ^= mask;
    return std::get<Packet>(Packet::parse(std::span<const std::uint8_t>(raw.data(), n)));
}
constexpr std::uint8_t kLand2 = 8;
constexpr std::uint8_t kGoTo2 = 12;
bool is_emergency_stop(const Packet& p) {  // the supervisor port's, protocol 12
    return p.port() == 9 && p.channel() == 1 && p.payload().size() == 1 && p.payload()[0] == 3;
}

/// One IDL axis list: (axis index as core::kAxisNames orders them: roll, pitch, x, y, z; mode;
/// value); the others unset.
using Axes = std::vector<std::tuple<int, msg::AxisMode, float>>;
void set_axes(std::array<msg::AxisSetpoint, 5>& out, const Axes& axes) {
    for (auto& a : out) {
        a.mode(msg::AXIS_UNSET);
    }
    for (const auto& [i, mode, value] : axes) {
        out[static_cast<std::size_t>(i)].mode(mode);
        out[static_cast<std::size_t>(i)].value(value);
    }
}
// Hold where it is, then sink at 0.3 m/s: what fits the high-level commander's LAND_2.
const Axes kHold{
    {2, msg::AXIS_VELOCITY, 0.0f}, {3, msg::AXIS_VELOCITY, 0.0f}, {4, msg::AXIS_VELOCITY, 0.0f}};
const Axes kSink{
    {2, msg::AXIS_VELOCITY, 0.0f}, {3, msg::AXIS_VELOCITY, 0.0f}, {4, msg::AXIS_VELOCITY, -0.3f}};

msg::OverrideCommand command(std::uint32_t seq, msg::Action action, const std::string& phase,
                             std::uint32_t levelout_ms = 2000, std::uint32_t descent_ms = 6000) {
    msg::OverrideCommand c;
    c.vehicle("cf1");
    c.seq(seq);
    c.action(action);
    c.reason("scalar_freq");
    c.phase(phase);
    set_axes(c.levelout(), kHold);
    set_axes(c.descent(), kSink);
    c.levelout_timeout_ms(levelout_ms);
    c.descent_timeout_ms(descent_ms);
    return c;
}

/// A bridge on the world's link and clock, its samples kept.
class Rig {
public:
    explicit Rig(sim::CrtpVehicleOptions options = {}, sim::Scenario scenario = {})
        : world_(scenario, options),
          ticker_(10ms),
          bridge_(
              "cf1", "sim://cf1", {}, writers(), ticker_, {}, {}, nullptr, world_.clock(),
              [this](std::string_view) -> std::variant<std::unique_ptr<link::Link>, std::string> {
                  return std::make_unique<WorldLink>(world_);
              }) {}

    /// Flies to `t_s` of the scenario (hovering at 1 m from 2.5 s by default), then connects.
    void connect_at(double t_s) {
        world_.run_until(t_s);
        ASSERT_TRUE(bridge_.connect());
    }
    /// One connection attempt now; then a second of the vehicle's time passes whatever came
    /// of it (the gateway's own thread retries once a second).
    bool try_connect() {
        const bool connected = bridge_.connect();
        if (!connected) {
            world_.run(1000ms);
        }
        return connected;
    }
    /// `n` ticks of 10 ms, the bridge stepped after each, as the gateway's ticker does.
    void tick(int n = 1) {
        for (int i = 0; i < n; ++i) {
            world_.run(10ms);
            ASSERT_TRUE(bridge_.step()) << "link lost";
        }
    }
    void send(const msg::OverrideCommand& c) { bridge_.enqueue(c); }

    /// What the bridge sent from `from` on that `pick` takes.
    [[nodiscard]] std::vector<World::Sent> sent(bool (*pick)(const Packet&),
                                                std::size_t from = 0) const {
        std::vector<World::Sent> out;
        for (std::size_t i = from; i < world_.sent().size(); ++i) {
            if (pick(world_.sent()[i].packet)) {
                out.push_back(world_.sent()[i]);
            }
        }
        return out;
    }
    [[nodiscard]] std::size_t sent_count() const { return world_.sent().size(); }
    [[nodiscard]] std::int64_t t_us() const { return world_.sim().t_us(); }
    World& world() { return world_; }
    VehicleBridge& bridge() { return bridge_; }
    Published& out() { return out_; }

private:
    Writers writers() {
        return {[this](const msg::State& s) { out_.states.push_back(s); },
                [this](const msg::InnovationBatch& b) { out_.innovations.push_back(b); },
                [](const msg::ImuBatch&) {},
                [this](const msg::Decks& d) { out_.decks.push_back(d); },
                [](const msg::NamedValues&) {},
                [this](const msg::LinkStatus& l) { out_.links.push_back(l); },
                [this](const msg::Capability& c) { out_.capabilities.push_back(c); },
                [this](const msg::OverrideAck& a) { out_.acks.push_back(a); }};
    }

    Published out_;
    World world_;
    Ticker ticker_;
    VehicleBridge bridge_;
};

/// The default hover with one fault injected at `at_s`.
sim::Scenario with_fault(sim::FaultInjection::Type type, double at_s) {
    sim::Scenario s;
    sim::FaultInjection f;
    f.type = type;
    f.at_s = at_s;
    s.faults.push_back(f);
    return s;
}

sim::CrtpVehicleOptions stock() {
    sim::CrtpVehicleOptions o;
    o.extension = false;
    return o;
}

TEST(VehicleBridge, ConnectsToTheSimulatedVehicleAndPublishesItsStateEveryLogPeriod) {
    Rig rig;
    rig.connect_at(3.0);
    ASSERT_EQ(rig.out().capabilities.size(), 1u);
    EXPECT_GT(rig.out().capabilities[0].extension(), 0);
    rig.tick(100);  // 1 s
    // The state block is logged at 100 Hz (docs/protocol.md): 100 samples in 1 s, give or
    // take the one on the edge.
    EXPECT_NEAR(static_cast<double>(rig.out().states.size()), 100.0, 1.0);
    ASSERT_FALSE(rig.out().states.empty());
    EXPECT_NEAR(rig.out().states.back().pos_m()[2], 1.0, 0.1);  // the hover's altitude
}

TEST(VehicleBridge, AGarbledReplyToABlocksStartIsAskedAgainAndNoVariableIsLost) {
    // The first START_BLOCK_V2 reply (log control, command 8) arrives with its result byte
    // flipped, as a datagram corrupted on a link without a checksum: once asked again, the
    // vehicle says 0 and every block runs, as on a clean link.
    Rig clean;
    clean.connect_at(3.0);
    ASSERT_EQ(clean.out().capabilities.size(), 1u);
    Rig rig;
    int starts = 0;
    rig.world().corrupt_to_bridge = [&](const Packet& p) {
        const auto b = p.payload();
        const bool start = is_log_start(p) && b.size() >= 3;
        starts += start ? 1 : 0;
        return start && starts == 1 ? with_byte_flipped(p, 2, 0x02) : p;
    };
    rig.connect_at(3.0);
    ASSERT_EQ(rig.out().capabilities.size(), 1u);
    const auto& c = rig.out().capabilities[0];
    EXPECT_TRUE(c.missing().empty()) << c.missing().size() << " variables lost";
    EXPECT_EQ(c.missing().size(), clean.out().capabilities[0].missing().size());
    EXPECT_EQ(c.subscribed().size(), clean.out().capabilities[0].subscribed().size());
    EXPECT_EQ(starts, clean.sent(is_log_start).size() + 1) << "the garbled one asked again";
    rig.tick(100);
    ASSERT_FALSE(rig.out().states.empty());
    EXPECT_NEAR(rig.out().states.back().pos_m()[2], 1.0, 0.1) << "the state block runs";
}

TEST(VehicleBridge, AnOverrideGoesToTheExtensionOnceAndItsAckIsPublishedAsDelivered) {
    Rig rig;
    rig.connect_at(3.0);
    const std::size_t before = rig.sent_count();
    rig.send(command(1, msg::ACTION_DESCENT, "descent"));
    rig.tick(10);
    const auto overrides = rig.sent(is_override, before);
    ASSERT_EQ(overrides.size(), 1u);  // acked at once: never sent again
    EXPECT_EQ(rig.world().vehicle().stats().overrides, 1u);
    ASSERT_EQ(rig.out().acks.size(), 1u);
    const auto& ack = rig.out().acks[0];
    EXPECT_EQ(ack.seq(), 1u);
    EXPECT_EQ(ack.status(), msg::ACK_DELIVERED);
    EXPECT_EQ(ack.via(), "extension");
    EXPECT_GE(ack.hops().acked_ns(), ack.hops().override_sent_ns());
}

TEST(VehicleBridge, AReleaseGivesTheExtensionsLeveloutBackAndALaterOverrideIsSentAgain) {
    Rig rig;
    rig.connect_at(3.0);
    rig.send(command(1, msg::ACTION_LEVELOUT, "levelout"));
    rig.tick(20);
    EXPECT_EQ(rig.world().sim().supervisor_state(), sim::SupervisorState::kLevelout);
    const std::size_t before = rig.sent_count();
    rig.send(command(2, msg::ACTION_NONE, "released"));
    rig.tick(20);
    ASSERT_EQ(rig.sent(is_override, before).size(), 1u) << "the release goes to the vehicle";
    ASSERT_EQ(rig.out().acks.size(), 2u);
    EXPECT_EQ(rig.out().acks[1].status(), msg::ACK_DELIVERED);
    EXPECT_EQ(rig.out().acks[1].via(), "extension");
    EXPECT_EQ(rig.world().sim().supervisor_state(), sim::SupervisorState::kFlying);
    rig.send(command(3, msg::ACTION_LEVELOUT, "levelout"));
    rig.tick(20);
    EXPECT_EQ(rig.world().vehicle().stats().overrides, 3u) << "not taken for a repeat";
    EXPECT_EQ(rig.world().sim().supervisor_state(), sim::SupervisorState::kLevelout);
    // Nothing ran: a release is nothing for the vehicle to do.
    Rig idle;
    idle.connect_at(3.0);
    const std::size_t idle_before = idle.sent_count();
    idle.send(command(1, msg::ACTION_NONE, "flying"));
    idle.tick(10);
    EXPECT_TRUE(idle.sent(is_override, idle_before).empty());
    ASSERT_EQ(idle.out().acks.size(), 1u);
    EXPECT_EQ(idle.out().acks[0].detail(), "nothing for the vehicle to do");
}

TEST(VehicleBridge, AnUnackedOverrideIsSentFourTimes300msApartThenReportedFailed) {
    Rig rig;
    rig.connect_at(3.0);
    rig.world().drop = is_override;  // the link loses every override, so no ack comes
    const std::size_t before = rig.sent_count();
    const std::int64_t t0 = rig.t_us() + 10'000;  // the next tick executes it
    rig.send(command(1, msg::ACTION_DESCENT, "descent"));
    rig.tick(119);  // to t0 + 1180 ms
    const auto sends = rig.sent(is_override, before);
    ASSERT_EQ(sends.size(), 4u);
    for (std::size_t i = 0; i < sends.size(); ++i) {
        EXPECT_EQ(sends[i].t_us - t0, static_cast<std::int64_t>(i) * 300'000) << "send " << i;
    }
    EXPECT_TRUE(rig.out().acks.empty()) << "reported before the last send timed out";
    rig.tick(2);  // t0 + 1200 ms: the fourth send's 300 ms are up
    ASSERT_EQ(rig.out().acks.size(), 1u);
    EXPECT_EQ(rig.out().acks[0].status(), msg::ACK_FAILED);
    EXPECT_EQ(rig.out().acks[0].detail(), "no ack from the vehicle after 4 sends");
    EXPECT_EQ(rig.sent(is_override, before).size(), 4u);
}

TEST(VehicleBridge, AnOverrideUnackedWhenTheLinkIsLostIsReportedFailed) {
    Rig rig;
    rig.connect_at(3.0);
    rig.world().drop_to_bridge = [](const Packet&) { return true; };  // the vehicle goes away
    rig.send(command(1, msg::ACTION_DESCENT, "descent"));
    // Sent at 10 ms and again at 310 ms; nothing heard since 0: the link is lost at 510 ms.
    for (int i = 0; i < 60; ++i) {
        rig.world().run(10ms);
        if (!rig.bridge().step()) {
            break;
        }
    }
    ASSERT_EQ(rig.out().acks.size(), 1u);
    EXPECT_EQ(rig.out().acks[0].status(), msg::ACK_FAILED);
    EXPECT_EQ(rig.out().acks[0].detail(), "link lost before the vehicle acked it (2 sends)");
}

TEST(VehicleBridge, StockFirmwareFliesTheLeveloutAsSetpointsAt50Hz) {
    Rig rig(stock());
    rig.connect_at(3.0);
    ASSERT_EQ(rig.out().capabilities[0].extension(), 0);
    const std::size_t before = rig.sent_count();
    rig.send(command(1, msg::ACTION_LEVELOUT_THEN_DESCENT, "levelout"));
    rig.tick(100);  // 1 s from the tick that executed it
    ASSERT_EQ(rig.out().acks.size(), 1u);
    EXPECT_EQ(rig.out().acks[0].status(), msg::ACK_DELIVERED);
    EXPECT_EQ(rig.out().acks[0].via(), "stock");
    // Every 20 ms from the first tick on: ticks at 0, 10, ..., 990 ms send at 0, 20, ..., 980.
    const auto setpoints = rig.sent(is_commander_setpoint, before);
    EXPECT_EQ(setpoints.size(), 50u);
    for (std::size_t i = 1; i < setpoints.size(); ++i) {
        EXPECT_EQ(setpoints[i].t_us - setpoints[i - 1].t_us, 20'000) << i;
    }
    // The levelout's x, y, z velocity 0 as velocityWorld (type 8 from protocol 9): the type
    // byte and three floats of 0, then the yaw rate.
    ASSERT_FALSE(setpoints.empty());
    const auto payload = setpoints.front().packet.payload();
    ASSERT_EQ(payload.size(), 17u);
    EXPECT_EQ(payload[0], 8);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(float_at(payload, 1 + 4 * i), 0.0f) << "axis " << i;
    }
    EXPECT_TRUE(rig.world().sim().commander_has_priority());
}

TEST(VehicleBridge, StockDescentIsHandedToTheHighLevelCommanderWhichLandsTheVehicle) {
    Rig rig(stock());
    rig.connect_at(3.0);
    // Its levelout is 0.5 s; the arbiter moves it on once that is up.
    rig.send(command(1, msg::ACTION_LEVELOUT_THEN_DESCENT, "levelout", 500));
    rig.tick(50);
    const std::size_t before = rig.sent_count();
    rig.send(command(2, msg::ACTION_LEVELOUT_THEN_DESCENT, "descent", 500));
    rig.tick(50);
    ASSERT_EQ(rig.out().acks.size(), 2u);
    EXPECT_EQ(rig.out().acks[1].detail(), "descending");
    // GO_TO_2 to where it is wakes the planner, LAND_2 lands it, NOTIFY_SETPOINT_STOP hands
    // the commander over: each once, in that order, and no CRTP setpoint after the first.
    const auto go_to = rig.sent([](const Packet& p) { return is_high_level(p, kGoTo2); }, before);
    const auto land = rig.sent([](const Packet& p) { return is_high_level(p, kLand2); }, before);
    const auto notify = rig.sent(is_notify_setpoint_stop, before);
    ASSERT_EQ(go_to.size(), 1u);
    ASSERT_EQ(land.size(), 1u);
    ASSERT_EQ(notify.size(), 1u);
    EXPECT_LE(go_to[0].t_us, land[0].t_us);
    EXPECT_LE(land[0].t_us, notify[0].t_us);
    for (const auto& s : rig.sent(is_commander_setpoint, before)) {
        EXPECT_LT(s.t_us, go_to[0].t_us) << "a setpoint after the hand-over stops the planner";
    }
    // LAND_2 from 1 m at 0.4 m/s: 2.5 s; on the floor within it and a second of margin.
    rig.tick(350);
    EXPECT_LT(rig.world().sim().quadrotor().state().pos_m.z(), 0.05);
    EXPECT_FALSE(rig.world().sim().flying());
}

TEST(VehicleBridge, StockReleaseStopsTheStreamAndHandsControlBack) {
    Rig rig(stock());
    rig.connect_at(3.0);
    rig.send(command(1, msg::ACTION_LEVELOUT_THEN_DESCENT, "levelout"));
    rig.tick(20);
    const std::size_t before = rig.sent_count();
    rig.send(command(2, msg::ACTION_NONE, "idle"));
    rig.tick(50);
    ASSERT_EQ(rig.out().acks.size(), 2u);
    EXPECT_EQ(rig.out().acks[1].status(), msg::ACK_DELIVERED);
    EXPECT_EQ(rig.out().acks[1].detail(), "setpoint stream stopped, control released");
    EXPECT_EQ(rig.sent(is_notify_setpoint_stop, before).size(), 1u);
    EXPECT_TRUE(rig.sent(is_commander_setpoint, before).empty());
}

TEST(VehicleBridge, StockFreefallRepeatsTheEmergencyStopEvery20msForHalfASecond) {
    Rig rig(stock());
    rig.connect_at(3.0);
    const std::size_t before = rig.sent_count();
    rig.send(command(1, msg::ACTION_FREEFALL, "freefall"));
    rig.tick(100);
    // One at once, then at 20, 40, ..., 500 ms: 26.
    const auto stops = rig.sent(is_emergency_stop, before);
    ASSERT_EQ(stops.size(), 26u);
    EXPECT_EQ(stops.back().t_us - stops.front().t_us, 500'000);
    ASSERT_EQ(rig.out().acks.size(), 1u);
    EXPECT_EQ(rig.out().acks[0].via(), "stock");
}

/// Thesis 5.3's circle at 2 m/s (config/scenarios), its Lighthouse lost at 12 s for `outage_s`,
/// without its scripted override: the test sends the override.
sim::Scenario circle_with_outage(double outage_s) {
    std::ifstream in(std::string(CFGUARD_SOURCE_DIR) +
                     "/config/scenarios/thesis-5.3-circle-2ms.json");
    std::stringstream text;
    text << in.rdbuf();
    auto parsed = sim::parse_scenario(text.str());
    EXPECT_TRUE(parsed.scenario.has_value()) << parsed.error.pointer << ": " << parsed.error.reason;
    sim::Scenario s = parsed.scenario.value_or(sim::Scenario{});
    std::erase_if(s.faults, [](const sim::FaultInjection& f) {
        return f.type == sim::FaultInjection::Type::kOverride;
    });
    for (auto& f : s.faults) {
        f.duration_s = outage_s;
    }
    return s;
}

TEST(VehicleBridge, PositionsLostDuringAnOverrideCorrectItsVelocityAndTheirReturnRestoresIt) {
    Rig rig({}, circle_with_outage(1.0));
    rig.connect_at(10.0);
    rig.tick(250);  // 12.5 s: positions lost for 0.5 s
    const std::size_t before = rig.sent_count();
    rig.send(command(1, msg::ACTION_DESCENT, "descent", 0, 10'000));
    rig.tick(150);  // to 14.0 s: positions back at 13.0 s
    const auto sends = rig.sent(is_override_setpoints, before);
    ASSERT_FALSE(sends.empty()) << "never corrected";
    std::vector<crtp::OverrideSetpoints> decoded;
    for (const auto& x : sends) {
        const auto d = crtp::decode_override_setpoints(x.packet);
        ASSERT_TRUE(std::holds_alternative<crtp::OverrideSetpoints>(d));
        decoded.push_back(std::get<crtp::OverrideSetpoints>(d));
    }
    // The plan's own descent: x and y velocity 0, z velocity -0.3 m/s.
    core::Setpoints own;
    own.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    own.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    own.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.3);
    const auto restored = [&](const crtp::OverrideSetpoints& o) {
        for (std::size_t a = 0; a < own.axes.size(); ++a) {
            const auto& want = own.axes[a];
            const auto& got = o.descent.axes[a];
            if (want.has_value() != got.has_value() ||
                (want && (want->mode != got->mode || std::abs(want->value - got->value) > 1e-3))) {
                return false;
            }
        }
        return true;
    };
    // Corrected while the positions are lost (12.5 to 13.0 s), every 50 ms; then the plan's own
    // setpoints 10 times, every 50 ms (half a second, docs/arbiter.md), then nothing.
    std::size_t corrected = 0;
    while (corrected < decoded.size() && !restored(decoded[corrected])) {
        EXPECT_LT(sends[corrected].t_us, 13'100'000) << "corrected after the positions came back";
        ++corrected;
    }
    EXPECT_GE(corrected, 8u);
    EXPECT_LE(corrected, 11u);
    ASSERT_EQ(decoded.size() - corrected, 10u);
    for (std::size_t i = 1; i < sends.size(); ++i) {
        EXPECT_EQ(sends[i].t_us - sends[i - 1].t_us, 50'000) << i;
    }
    for (std::size_t i = corrected; i < decoded.size(); ++i) {
        EXPECT_TRUE(restored(decoded[i])) << i;
        EXPECT_EQ(decoded[i].sequence, decoded[0].sequence);
    }
}

TEST(VehicleBridge, AConnectWhoseBlockStartWentUnansweredDoesNotCountAndTheNextHasEverything) {
    // A lossy link can lose a request on every attempt. Here every reply to a block's start
    // (log control, reference §3: START_BLOCK 3 or START_BLOCK_V2 8) is lost during the first
    // connect: it must fail, publish no capability, and the next connect must have every block.
    Rig rig;
    bool lose_starts = true;
    rig.world().drop_to_bridge = [&lose_starts](const Packet& p) {
        return lose_starts && p.port() == 5 && p.channel() == 1 && !p.payload().empty() &&
               (p.payload()[0] == 3 || p.payload()[0] == 8);
    };
    rig.world().run_until(3.0);
    EXPECT_FALSE(rig.try_connect());
    EXPECT_TRUE(rig.out().capabilities.empty()) << "a capability from a connect that failed";
    lose_starts = false;
    ASSERT_TRUE(rig.try_connect());
    ASSERT_EQ(rig.out().capabilities.size(), 1u);
    EXPECT_TRUE(rig.out().capabilities[0].missing().empty());
    rig.tick(100);
    EXPECT_NEAR(static_cast<double>(rig.out().states.size()), 100.0, 1.0);
    EXPECT_FALSE(rig.out().innovations.empty()) << "no innovation stream";
}

TEST(VehicleBridge, ATumbleIsPublishedFromTheSecondStateThatCarriesTheBit) {
    // One state's bit could be one corrupted byte (log packets have no checksum); a tumbled
    // vehicle's supervisor holds it (reference §7.4), so the next state confirms it.
    Rig rig({}, with_fault(sim::FaultInjection::Type::kTumble, 4.0));
    rig.connect_at(3.0);
    rig.tick(300);
    const auto& states = rig.out().states;
    constexpr std::uint16_t kTumbledBit = 1u << 5;  // supervisor.info, reference §6.6
    const auto first = std::find_if(states.begin(), states.end(), [](const msg::State& m) {
        return (m.supervisor_bits() & kTumbledBit) != 0;
    });
    ASSERT_NE(first, states.end()) << "the simulated vehicle never tumbled";
    ASSERT_NE(first + 1, states.end());
    EXPECT_FALSE(first->tumbled()) << "one state's bit is not yet a tumble";
    EXPECT_NE((first + 1)->supervisor_bits() & kTumbledBit, 0);
    EXPECT_TRUE((first + 1)->tumbled());
    EXPECT_TRUE(
        std::none_of(states.begin(), first, [](const msg::State& m) { return m.tumbled(); }));
}

TEST(VehicleBridge, ACorruptedLogTimestampMovesNoSamplesTime) {
    Rig rig;
    rig.connect_at(3.0);
    rig.tick(10);
    const std::size_t states_before = rig.out().states.size();
    int log_packets = 0;
    rig.world().corrupt_to_bridge = [&](const Packet& p) {
        if (!is_log_data(p)) {
            return p;
        }
        ++log_packets;
        if (log_packets == 20) {
            return with_byte_flipped(p, 3, 0x10);  // bit 20: 1048.6 s ahead
        }
        if (log_packets == 60) {
            return with_byte_flipped(p, 2, 0x80);  // bit 15: 32.8 s back, or ahead
        }
        return p;
    };
    rig.tick(100);  // 1 s
    const auto& states = rig.out().states;
    for (std::size_t i = states_before; i < states.size(); ++i) {
        ASSERT_GE(states[i].t_us(), states[i - 1].t_us()) << "state " << i << " went back";
        ASSERT_LE(states[i].t_us(), rig.t_us()) << "state " << i << " is ahead of the vehicle";
    }
    // 100 states in the second; the two whose packets were corrupted (at most) are dropped.
    EXPECT_GE(states.size() - states_before, 97u);
    ASSERT_FALSE(rig.out().links.empty());
    EXPECT_EQ(rig.out().links.back().implausible(), 2u) << "the two samples dropped, counted";
}

TEST(TimeUnwrapper, ARebootMovesTheTimeBackFromTheSecondSampleOn) {
    TimeUnwrapper u;
    EXPECT_EQ(u.to_us(60000), std::nullopt) << "the first timestamp waits for its follower";
    EXPECT_EQ(u.to_us(60010), 60'010'000);
    EXPECT_EQ(u.to_us(3), std::nullopt) << "back: one corrupted timestamp, or a reboot";
    EXPECT_EQ(u.to_us(13), 13'000) << "its follower confirms the reboot";
    EXPECT_EQ(u.to_us(23), 23'000);
}

TEST(TimeUnwrapper, ALinkSilentForSecondsResumesFromTheSecondSample) {
    TimeUnwrapper u;
    u.to_us(60000);
    EXPECT_EQ(u.to_us(60010), 60'010'000);
    EXPECT_EQ(u.to_us(62010), std::nullopt) << "2 s ahead";
    EXPECT_EQ(u.to_us(62020), 62'020'000);
}

TEST(TimeUnwrapper, OneCorruptedTimestampIsDroppedAndTheTimelineGoesOn) {
    TimeUnwrapper u;
    u.to_us(5000);
    EXPECT_EQ(u.to_us(5010), 5'010'000);
    EXPECT_EQ(u.to_us(5010 + (1 << 20)), std::nullopt) << "bit 20 flipped: 1048 s ahead";
    EXPECT_EQ(u.to_us(5020), 5'020'000);
    EXPECT_EQ(u.to_us(5030 - (1 << 12)), std::nullopt) << "bit 12 flipped: 4 s back";
    EXPECT_EQ(u.to_us(5040), 5'040'000);
    EXPECT_EQ(u.to_us(5040 + 101), std::nullopt) << "kMaxStepMs is 100";
    EXPECT_EQ(u.to_us(5040 + 100), 5'140'000);
    EXPECT_EQ(u.to_us(5140), 5'140'000) << "blocks logged on the same ms";
}

TEST(TimeUnwrapper, LogTimestampsUnwrapAcrossTheTwentyFourBitRange) {
    TimeUnwrapper u;
    u.to_us(0xFFFFC0);
    EXPECT_EQ(u.to_us(0xFFFFF0), 0xFFFFF0LL * 1000);
    EXPECT_EQ(u.to_us(0x10), (0x1000000LL + 0x10) * 1000) << "wrapped after 4.66 h";
    EXPECT_EQ(u.to_us(0x0F), std::nullopt) << "a step back";
    EXPECT_EQ(u.to_us(0x20), (0x1000000LL + 0x20) * 1000);
}

TEST(VehicleBridge, ACorruptedDeckCountIsNotPublishedAndARealChangeIs) {
    Rig rig({}, with_fault(sim::FaultInjection::Type::kDeckDetach, 6.0));
    int deck_packets = 0;
    rig.world().corrupt_to_bridge = [&](const Packet& p) {
        if (!is_deck_count(p) || ++deck_packets != 3) {
            return p;
        }
        return with_byte_flipped(p, 4, 0x04);  // the third count read 4 more
    };
    rig.connect_at(3.0);
    rig.tick(500);  // to 8 s
    const auto& decks = rig.out().decks;
    ASSERT_GE(deck_packets, 8) << "the decks block is logged at 2 Hz";
    ASSERT_FALSE(decks.empty());
    const int boot = decks.front().count();
    EXPECT_GT(decks.front().t_us(), 3'000'000);
    const auto changed = std::find_if(decks.begin(), decks.end(),
                                      [&](const msg::Decks& d) { return d.count() != boot; });
    ASSERT_NE(changed, decks.end()) << "the deck that came loose was never published";
    EXPECT_EQ(changed->count(), boot - 1);
    // The first count after 6 s shows the loss; the next, 500 ms later, confirms it.
    EXPECT_GT(changed->t_us(), 6'400'000);
    EXPECT_LE(changed->t_us(), 7'100'000);
    EXPECT_TRUE(std::all_of(changed, decks.end(),
                            [&](const msg::Decks& d) { return d.count() == boot - 1; }));
    ASSERT_FALSE(rig.out().links.empty());
    EXPECT_EQ(rig.out().links.back().implausible(), 1u) << "the corrupted count, not the change";
}

TEST(VehicleBridge, ATumbledBitInOneCorruptedReadingIsNoTumbleWhenTheNextReadingIsLost) {
    Rig rig;
    rig.connect_at(3.0);
    rig.tick(50);
    int attitudes = 0;
    rig.world().drop_to_bridge = [&](const Packet& p) {
        attitudes += is_attitude(p) ? 1 : 0;
        return is_attitude(p) && attitudes == 11;  // the reading after the corrupted one
    };
    rig.world().corrupt_to_bridge = [&](const Packet& p) {
        // supervisor.info bit 5, is tumbled (reference §6.6), in the tenth reading
        return is_attitude(p) && attitudes == 10 ? with_byte_flipped(p, 16, 0x20) : p;
    };
    const std::size_t before = rig.out().states.size();
    rig.tick(100);
    ASSERT_GE(attitudes, 90) << "the attitude block is logged at 100 Hz";
    const auto& states = rig.out().states;
    constexpr std::uint16_t kTumbledBit = 1u << 5;
    const auto with_bit =
        std::count_if(states.begin() + static_cast<std::ptrdiff_t>(before), states.end(),
                      [](const msg::State& m) { return (m.supervisor_bits() & kTumbledBit) != 0; });
    EXPECT_GE(with_bit, 2) << "both states before the next reading carry the corrupted bit";
    EXPECT_TRUE(std::none_of(states.begin(), states.end(),
                             [](const msg::State& m) { return m.tumbled(); }));
}

TEST(VehicleBridge, AShadowCommandIsAckedAsShadowAndNothingIsSent) {
    Rig rig;
    rig.connect_at(3.0);
    const std::size_t before = rig.sent_count();
    auto c = command(1, msg::ACTION_DESCENT, "descent");
    c.shadow(true);
    rig.send(c);
    rig.tick(10);
    EXPECT_TRUE(rig.sent(is_override, before).empty());
    ASSERT_EQ(rig.out().acks.size(), 1u);
    EXPECT_EQ(rig.out().acks[0].status(), msg::ACK_SHADOW);
}

TEST(VehicleBridge, ACommandRepeatedWithTheSameSequenceIsExecutedOnce) {
    Rig rig;
    rig.connect_at(3.0);
    const std::size_t before = rig.sent_count();
    rig.send(command(1, msg::ACTION_DESCENT, "descent"));
    rig.send(command(1, msg::ACTION_DESCENT, "descent"));  // the durable topic's history
    rig.tick(10);
    EXPECT_EQ(rig.sent(is_override, before).size(), 1u);
    EXPECT_EQ(rig.out().acks.size(), 1u);
}

}  // namespace
}  // namespace cfguard::gateway::app
