// SPDX-License-Identifier: Apache-2.0
// The simulated vehicle's CRTP answers, packet by packet, against the byte layouts of
// reference §1-§6 (requests built with the client-side codec, replies read with its decoders).
#include "cfguard/sim/crtp_vehicle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "../crtp/crtp_test_support.hpp"
#include "cfguard/sim/serve.hpp"

namespace cfguard::gateway::sim {
namespace {

using crtp::LogErrno;
using crtp::LogType;
using crtp::Packet;
using crtp::testing::bytes_of;
using crtp::testing::ok;
using crtp::testing::pkt;

class CrtpVehicleTest : public ::testing::Test {
protected:
    explicit CrtpVehicleTest(CrtpVehicleOptions o = {}) : sim_(Scenario{}, 7), v_(sim_, o) {}

    /// The replies to one request (cflib's link bits set, as it always sends).
    std::vector<Packet> ask(const Packet& p) {
        std::vector<Packet> out;
        v_.receive(p.with_link_bits(3), out);
        return out;
    }
    Packet ask_one(const Packet& p) {
        const auto out = ask(p);
        EXPECT_EQ(out.size(), 1u) << "port " << int{p.port()} << " ch " << int{p.channel()};
        return out.empty() ? Packet{} : out.front();
    }
    /// Steps the simulator `ms` ticks, collecting what the vehicle streams.
    std::vector<Packet> run_ms(int ms) {
        std::vector<Packet> out;
        for (int i = 0; i < ms; ++i) {
            sim_.step(nullptr, nullptr);
            v_.tick(out);
        }
        return out;
    }
    std::uint16_t var(const std::string& full) const {
        const auto& toc = v_.log_toc();
        for (std::size_t i = 0; i < toc.size(); ++i) {
            if (std::string(toc[i].group) + "." + toc[i].name == full) {
                return static_cast<std::uint16_t>(i);
            }
        }
        ADD_FAILURE() << "no log variable " << full;
        return 0;
    }
    std::uint16_t param_id(const std::string& full) const {
        const auto& p = v_.params();
        for (std::size_t i = 0; i < p.size(); ++i) {
            if (std::string(p[i].group) + "." + p[i].name == full) {
                return static_cast<std::uint16_t>(i);
            }
        }
        ADD_FAILURE() << "no param " << full;
        return 0;
    }
    crtp::ControlReply create(std::uint8_t id, const std::vector<crtp::LogVariable>& vars) {
        return ok(crtp::decode_control_reply(ask_one(ok(crtp::create_block(id, vars)))));
    }
    crtp::LogVariable f(const std::string& name) {
        return {LogType::kFloat, LogType::kFloat, var(name)};
    }

    Simulator sim_;
    CrtpVehicle v_;
};

TEST_F(CrtpVehicleTest, LinkSourceIsThirtyBytesSayingBitcrazeCrazyflie) {
    const Packet r = ask_one(crtp::link_source_request());
    EXPECT_EQ(r.payload().size(), 30u);
    EXPECT_EQ(ok(crtp::decode_link_source(r)), "Bitcraze Crazyflie");
}

TEST_F(CrtpVehicleTest, EchoReturnsThePingAndTheScanProbeIsAnswered) {
    const Packet ping = crtp::link_ping(12.5);
    EXPECT_DOUBLE_EQ(ok(crtp::decode_link_ping(ask_one(ping))), 12.5);
    const Packet probe = ask_one(pkt({0xFF}));
    EXPECT_TRUE(probe.is_null());
}

TEST_F(CrtpVehicleTest, PlatformReportsProtocolTwelveFirmwareAndDevice) {
    EXPECT_EQ(ok(crtp::decode_protocol_version(ask_one(crtp::protocol_version_request()))), 12);
    EXPECT_EQ(ok(crtp::decode_device_type(ask_one(crtp::device_type_request()))), "CF2.1");
    EXPECT_FALSE(
        ok(crtp::decode_firmware_version(ask_one(crtp::firmware_version_request()))).empty());
}

TEST_F(CrtpVehicleTest, TheBootDecksAreOneWireMemoriesAsTheFirmwareListsThem) {
    // The default scenario boots with two decks: the Lighthouse and the Flow deck; the
    // Lighthouse deck's driver adds the Lighthouse memory after them.
    EXPECT_EQ(ok(crtp::decode_mem_count(ask_one(crtp::mem_count_request()))), 3);
    EXPECT_EQ(ok(crtp::decode_mem_info(ask_one(crtp::mem_info_request(2)))).type,
              crtp::kMemTypeLighthouse);
    std::vector<std::string> names;
    for (std::uint8_t id = 0; id < 2; ++id) {
        const auto info = ok(crtp::decode_mem_info(ask_one(crtp::mem_info_request(id))));
        EXPECT_EQ(info.type, crtp::kMemTypeOneWire);
        EXPECT_EQ(info.size, 112u);
        std::vector<std::uint8_t> raw;
        for (std::uint32_t at = 0; at < 112; at += 24) {
            const auto n = static_cast<std::uint8_t>(std::min<std::uint32_t>(24, 112 - at));
            const auto r =
                ok(crtp::decode_mem_read(ask_one(ok(crtp::mem_read_request(id, at, n)))));
            ASSERT_EQ(r.status, 0);
            raw.insert(raw.end(), r.data.begin(), r.data.end());
        }
        const auto d = ok(crtp::decode_deck_memory(raw));
        EXPECT_EQ(d.vid, 0xBC);
        names.push_back(d.name);
    }
    EXPECT_EQ(names, (std::vector<std::string>{"bcLighthouse4", "bcFlow2"}));
    // Beyond the memory: EIO, no data.
    const auto beyond = ok(crtp::decode_mem_read(ask_one(ok(crtp::mem_read_request(0, 100, 24)))));
    EXPECT_EQ(beyond.status, 5);
}

TEST_F(CrtpVehicleTest, LogTocInfoAndItemsDescribeTheTable) {
    const auto info = ok(crtp::decode_toc_info(ask_one(crtp::toc_info_request())));
    ASSERT_EQ(info.count, v_.log_toc().size());
    EXPECT_EQ(info.crc, v_.log_crc());
    EXPECT_EQ(info.max_blocks, 16);
    EXPECT_EQ(info.max_ops, 128);
    std::set<std::string> names;
    for (std::uint16_t id = 0; id < info.count; ++id) {
        const auto item = ok(crtp::decode_toc_item(ask_one(crtp::toc_item_request(id))));
        ASSERT_TRUE(item.has_value());
        EXPECT_EQ(item->id, id);
        EXPECT_LE(item->group.size() + item->name.size() + 2, 26u);  // the firmware's assert
        names.insert(item->group + "." + item->name);
    }
    EXPECT_EQ(names.size(), info.count) << "names are unique";
    for (const char* n : {"stateEstimate.x", "stateEstimate.vz", "acc.z", "gyro.x", "motor.m4",
                          "pm.vbat", "pm.vbatMV", "supervisor.info", "kalman.varPX"}) {
        EXPECT_TRUE(names.count(n)) << n;
    }
    // Beyond the TOC: the 1-byte reply.
    const auto beyond = ok(crtp::decode_toc_item(ask_one(crtp::toc_item_request(info.count))));
    EXPECT_FALSE(beyond.has_value());
}

TEST_F(CrtpVehicleTest, TocCrcChangesWhenTheTableChanges) {
    Simulator other_sim(Scenario{}, 7);
    CrtpVehicle stock(other_sim, CrtpVehicleOptions{12, false});
    EXPECT_NE(stock.param_crc(), v_.param_crc());
    EXPECT_NE(stock.log_crc(), v_.log_crc()) << "stock firmware logs no cfguard.* variable";
    EXPECT_EQ(stock.log_crc(), CrtpVehicle(other_sim, CrtpVehicleOptions{12, false}).log_crc());
    EXPECT_NE(v_.log_crc(), v_.param_crc());
    // zlib's CRC-32 of "123456789" is the standard check value.
    const std::string check = "123456789";
    EXPECT_EQ(crc32({reinterpret_cast<const std::uint8_t*>(check.data()), check.size()}),
              0xCBF43926u);
}

TEST_F(CrtpVehicleTest, LegacyStartStreamsAtTenMillisecondUnitsWithVehicleTimestamps) {
    run_ms(2500);  // airborne
    ASSERT_EQ(create(1, {f("stateEstimate.z"),
                         {LogType::kUint16, LogType::kUint16, var("supervisor.info")}})
                  .result,
              LogErrno::kOk);
    EXPECT_EQ(ok(crtp::decode_control_reply(ask_one(ok(crtp::start_block(1, 100))))).result,
              LogErrno::kOk);
    const auto out = run_ms(1000);
    std::vector<crtp::LogData> samples;
    for (const auto& p : out) {
        samples.push_back(ok(crtp::decode_log_data(p, {LogType::kFloat, LogType::kUint16})));
    }
    // One period after the start, then every 100 ms: t = 2600, 2700, ..., 3500.
    ASSERT_EQ(samples.size(), 10u);
    EXPECT_EQ(samples.front().timestamp_ms, 2600u);
    for (std::size_t i = 1; i < samples.size(); ++i) {
        EXPECT_EQ(samples[i].timestamp_ms - samples[i - 1].timestamp_ms, 100u);
    }
    EXPECT_EQ(samples.back().timestamp_ms, sim_.t_us() / 1000);
    EXPECT_GT(samples.back().values[0], 0.5);  // z of a hover climbing to 1 m
    EXPECT_EQ(static_cast<std::uint16_t>(samples.back().values[1]) & 16u, 16u);  // isFlying
}

TEST_F(CrtpVehicleTest, LogValuesAreTheSimulatorsStateInFirmwareUnits) {
    run_ms(3000);
    ASSERT_EQ(create(2, {f("stateEstimate.x"),
                         f("stateEstimate.z"),
                         f("acc.z"),
                         {LogType::kUint16, LogType::kFloat, var("pm.vbatMV")}})
                  .result,
              LogErrno::kOk);
    std::vector<Packet> out;
    v_.receive(crtp::start_block_v2(2, 0), out);  // period 0: one sample, at once
    ASSERT_EQ(out.size(), 1u);
    v_.tick(out);
    ASSERT_EQ(out.size(), 2u);
    const auto d = ok(crtp::decode_log_data(
        out[1], {LogType::kFloat, LogType::kFloat, LogType::kFloat, LogType::kUint16}));
    EXPECT_FLOAT_EQ(static_cast<float>(d.values[0]), static_cast<float>(sim_.ekf().position().x()));
    EXPECT_FLOAT_EQ(static_cast<float>(d.values[1]), static_cast<float>(sim_.ekf().position().z()));
    EXPECT_NEAR(d.values[2], 1.0, 0.2);  // hovering: about 1 g on the body z axis
    EXPECT_GT(d.values[3], 3500.0);      // millivolts of a 1S battery
    EXPECT_LT(d.values[3], 4300.0);
    EXPECT_TRUE(run_ms(50).empty()) << "period 0 sends one sample only";
}

TEST_F(CrtpVehicleTest, StockFirmwareLogsTheLighthouseAnglesAndNoExtensionVariable) {
    Simulator other_sim(Scenario{}, 7);
    CrtpVehicle stock(other_sim, CrtpVehicleOptions{12, false});
    const auto has = [](const CrtpVehicle& v, std::string_view group, std::string_view name) {
        return std::any_of(v.log_toc().begin(), v.log_toc().end(), [&](const auto& e) {
            return group == e.group && (name.empty() || name == e.name);
        });
    };
    EXPECT_FALSE(has(stock, "cfguard", ""));
    EXPECT_TRUE(has(v_, "cfguard", "accRawX"));
    for (const auto* name : {"rawAngle0xlh2", "rawAngle0ylh2", "rawAngle1xlh2", "rawAngle1ylh2"}) {
        EXPECT_TRUE(has(stock, "lighthouse", name)) << name;
    }
    // The logged angle is the simulator's latest raw angle of photodiode 0.
    run_ms(500);
    ASSERT_EQ(create(3, {f("lighthouse.rawAngle1ylh2")}).result, LogErrno::kOk);
    std::vector<Packet> out;
    v_.receive(crtp::start_block_v2(3, 0), out);
    v_.tick(out);
    ASSERT_EQ(out.size(), 2u);
    const auto d = ok(crtp::decode_log_data(out[1], {LogType::kFloat}));
    EXPECT_NE(d.values[0], 0.0) << "the station was seen by 500 ms";
    EXPECT_FLOAT_EQ(static_cast<float>(d.values[0]), static_cast<float>(sim_.raw_angle(1, 1)));
}

TEST_F(CrtpVehicleTest, BlockErrorsAreTheFirmwaresErrnos) {
    EXPECT_EQ(create(1, {f("stateEstimate.x")}).result, LogErrno::kOk);
    EXPECT_EQ(create(1, {f("stateEstimate.y")}).result, LogErrno::kExists);
    EXPECT_EQ(create(2, {{LogType::kFloat, LogType::kFloat, 999}}).result, LogErrno::kNoEntry);
    // Append beyond 26 bytes: 1 float present, 6 more make 28 (built by hand: the client-side
    // encoder refuses to write it).
    const std::uint8_t z = static_cast<std::uint8_t>(var("stateEstimate.z"));
    const auto appended = ok(crtp::decode_control_reply(
        ask_one(pkt({0x5D, 0x07, 0x01, 0x77, z,    0, 0x77, z,    0, 0x77, z,
                     0,    0x77, z,    0,    0x77, z, 0,    0x77, z, 0}))));
    EXPECT_EQ(appended.result, LogErrno::kTooBig);
    const auto missing =
        ok(crtp::decode_control_reply(ask_one(ok(crtp::append_block(9, {f("acc.x")}, 0)))));
    EXPECT_EQ(missing.result, LogErrno::kNoEntry);
    EXPECT_EQ(ok(crtp::decode_control_reply(ask_one(crtp::delete_block(5)))).result,
              LogErrno::kNoEntry);
    EXPECT_EQ(ok(crtp::decode_control_reply(ask_one(crtp::stop_block(5)))).result,
              LogErrno::kNoEntry);
    // Sixteen blocks at most.
    for (std::uint8_t id = 2; id <= 16; ++id) {
        EXPECT_EQ(create(id, {f("acc.x")}).result, LogErrno::kOk);
    }
    EXPECT_EQ(create(17, {f("acc.x")}).result, LogErrno::kNoMemory);
    // Reset deletes them all.
    const auto reset = ask_one(crtp::reset_log());
    EXPECT_EQ(bytes_of(reset), (std::vector<std::uint8_t>{0x51, 0x05, 0x00, 0x00}));
    EXPECT_EQ(create(17, {f("acc.x")}).result, LogErrno::kOk);
}

TEST_F(CrtpVehicleTest, OneHundredTwentyEightOperationsAtMost) {
    // 16 blocks x 8 ops = 128: the next op anywhere is refused.
    std::vector<crtp::LogVariable> eight(8, {LogType::kUint8, LogType::kUint16, var("motor.m1")});
    for (std::uint8_t id = 1; id <= 16; ++id) {
        ASSERT_EQ(create(id, eight).result, LogErrno::kOk);
    }
    ASSERT_EQ(ok(crtp::decode_control_reply(ask_one(crtp::delete_block(16)))).result,
              LogErrno::kOk);
    std::vector<crtp::LogVariable> nine(9, {LogType::kUint8, LogType::kUint16, var("motor.m1")});
    EXPECT_EQ(create(16, nine).result, LogErrno::kNoMemory);
    EXPECT_EQ(create(16, eight).result, LogErrno::kOk);
}

TEST_F(CrtpVehicleTest, ParamsReadWriteAndReadOnlyNeverAnswersAWrite) {
    const auto info = ok(crtp::decode_param_toc_info(ask_one(crtp::param_toc_info_request())));
    ASSERT_EQ(info.count, v_.params().size());
    const std::uint16_t low = param_id("pm.lowVoltage");
    const crtp::ParamType f32{0x06};
    EXPECT_FLOAT_EQ(
        static_cast<float>(
            *ok(crtp::decode_param_read(ask_one(crtp::param_read_request(low)), f32)).value),
        3.2f);
    const auto ack = ok(
        crtp::decode_param_write_ack(ask_one(ok(crtp::param_write_request(low, f32, 3.4))), f32));
    EXPECT_FLOAT_EQ(static_cast<float>(*ack.value), 3.4f);
    EXPECT_FLOAT_EQ(static_cast<float>(*v_.param("pm.lowVoltage")), 3.4f);

    const std::uint16_t flash = param_id("cpu.flash");
    // Built by hand: the client-side encoder refuses read-only params, as cflib does.
    EXPECT_TRUE(ask(pkt({0x2E, static_cast<std::uint8_t>(flash), 0x00, 0x00, 0x08})).empty());
    EXPECT_EQ(*v_.param("cpu.flash"), 1024.0);

    const auto unknown = ok(crtp::decode_param_read(ask_one(crtp::param_read_request(500)), f32));
    EXPECT_EQ(unknown.status, 2);  // ENOENT
    EXPECT_FALSE(unknown.value.has_value());
    // A write of the wrong size is refused, counted and not applied.
    const auto refused = v_.stats().refused;
    EXPECT_TRUE(ask(pkt({0x2E, static_cast<std::uint8_t>(low), 0x00, 0x01})).empty());
    EXPECT_EQ(v_.stats().refused, refused + 1);
    EXPECT_FLOAT_EQ(static_cast<float>(*v_.param("pm.lowVoltage")), 3.4f);
}

TEST_F(CrtpVehicleTest, SetByNameReportsEaccesAndEinval) {
    const auto set = [&](const char* g, const char* n, std::uint8_t type, double v) {
        return ok(crtp::decode_param_set_by_name_reply(
            ask_one(ok(crtp::param_set_by_name(g, n, crtp::ParamType{type}, v)))));
    };
    EXPECT_EQ(set("pm", "lowVoltage", 0x06, 3.0), 0);
    EXPECT_FLOAT_EQ(static_cast<float>(*v_.param("pm.lowVoltage")), 3.0f);
    EXPECT_EQ(set("cpu", "flash", 0x09, 1.0), 13);      // EACCES
    EXPECT_EQ(set("pm", "lowVoltage", 0x08, 1.0), 22);  // EINVAL: a uint8 for a float
    EXPECT_EQ(set("no", "such", 0x08, 1.0), 2);         // ENOENT
}

TEST_F(CrtpVehicleTest, DeckParamsFollowTheSimulatorsDecks) {
    EXPECT_EQ(*v_.param("deck.bcLighthouse4"), 1.0);
    EXPECT_EQ(*v_.param("deck.bcFlow2"), 1.0);
    EXPECT_EQ(*v_.param("cfguard.ext"), double{crtp::kExtensionWithSetpoints});  // revision 2
}

// The deck drivers set their params at boot; a deck lost later still reads 1 there (and in
// its one-wire memory, which stock firmware reads at boot only).
TEST_F(CrtpVehicleTest, DeckParamsAndMemoriesStayTheBootDecksAfterADetach) {
    Scenario s;
    FaultInjection detach;
    detach.type = FaultInjection::Type::kDeckDetach;
    detach.at_s = 0.1;
    s.faults = {detach, detach};
    Simulator sim(s, 7);
    CrtpVehicle v(sim, CrtpVehicleOptions{12, false});
    for (int i = 0; i < 300; ++i) {
        sim.step(nullptr, nullptr);
    }
    ASSERT_EQ(sim.decks(), 0);
    EXPECT_EQ(*v.param("deck.bcLighthouse4"), 1.0);
    EXPECT_EQ(*v.param("deck.bcFlow2"), 1.0);
    std::vector<Packet> out;
    v.receive(pkt({0x4C, 0x01}).with_link_bits(3), out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(bytes_of(out[0]), (std::vector<std::uint8_t>{0x40, 0x01, 0x03}));
}

// The range group is in every firmware build; a scenario's user counter is a uint32 there.
TEST_F(CrtpVehicleTest, TheRangerAndTheUserCounterAreLogVariables) {
    Scenario s;
    s.user_counter = "userMod.beat";
    Simulator sim(s, 7);
    CrtpVehicle v(sim, CrtpVehicleOptions{12, false});
    const auto type_of = [&](std::string_view group, std::string_view name) {
        for (const auto& e : v.log_toc()) {
            if (group == e.group && name == e.name) {
                return static_cast<int>(e.type);
            }
        }
        return -1;
    };
    EXPECT_EQ(type_of("range", "zrange"), static_cast<int>(LogType::kUint16));
    EXPECT_EQ(type_of("userMod", "beat"), static_cast<int>(LogType::kUint32));
}

TEST_F(CrtpVehicleTest, MemoryCountIsTheBootDecksAndTheLighthouseMemory) {
    const Packet r = ask_one(pkt({0x4C, 0x01}));
    EXPECT_EQ(bytes_of(r), (std::vector<std::uint8_t>{0x40, 0x01, 0x03}));
}

TEST_F(CrtpVehicleTest, SupervisorStateBitfieldAndQueries) {
    run_ms(3000);
    const auto bits = ok(crtp::decode_sup_state(ask_one(crtp::sup_state_request())));
    EXPECT_EQ(bits.bits, sim_.supervisor_bits());
    EXPECT_TRUE(bits.flying());
    EXPECT_TRUE(bits.armed());
    // Query 0x05 isFlying: [0x85, 1].
    EXPECT_EQ(bytes_of(ask_one(pkt({0x9C, 0x05}))), (std::vector<std::uint8_t>{0x90, 0x85, 0x01}));
    const auto arm = ok(crtp::decode_sup_command_reply(ask_one(crtp::sup_arm(true))));
    EXPECT_TRUE(arm.success);
    EXPECT_TRUE(arm.state);
}

TEST_F(CrtpVehicleTest, EmergencyStopLocksTheVehicle) {
    run_ms(3000);
    EXPECT_TRUE(ask(crtp::sup_emergency_stop()).empty());  // no reply, as the firmware
    run_ms(200);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kLocked);
    run_ms(300);  // the motors spin down through their lag
    for (const double m : sim_.quadrotor().pwm()) {
        EXPECT_LT(m, 1.0);
    }
}

TEST_F(CrtpVehicleTest, EmergencyStopWatchdogFiresAfterOneSecondOfSilence) {
    run_ms(3000);
    ask(crtp::sup_emergency_stop_watchdog());
    for (int i = 0; i < 5; ++i) {  // fed every 500 ms: nothing happens
        run_ms(500);
        ask(crtp::sup_emergency_stop_watchdog());
    }
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kFlying);
    run_ms(1200);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kLocked);
}

class CrtpVehicleOldProtocolTest : public CrtpVehicleTest {
protected:
    CrtpVehicleOldProtocolTest() : CrtpVehicleTest(CrtpVehicleOptions{10, true}) {}
};

TEST_F(CrtpVehicleOldProtocolTest, BelowTwelveTheSupervisorPortIsSilentAndLocalizationStops) {
    EXPECT_EQ(ok(crtp::decode_protocol_version(ask_one(crtp::protocol_version_request()))), 10);
    EXPECT_TRUE(ask(crtp::sup_state_request()).empty());
    run_ms(3000);
    ask(crtp::loc_emergency_stop());
    run_ms(200);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kLocked);
}

TEST_F(CrtpVehicleTest, LinkSilenceOfOneSecondResetsTheLogBlocks) {
    ASSERT_EQ(create(1, {f("stateEstimate.x")}).result, LogErrno::kOk);
    ask(crtp::start_block_v2(1, 10));
    EXPECT_EQ(run_ms(500).size(), 50u);  // t = 10, 20, ..., 500
    // No traffic from the client for 1 s: the firmware deletes its blocks.
    const auto rest = run_ms(1500);
    EXPECT_LE(rest.size(), 52u);
    EXPECT_GE(rest.size(), 49u);
    EXPECT_EQ(v_.stats().link_resets, 1u);
    EXPECT_FALSE(v_.connected());
    EXPECT_EQ(ok(crtp::decode_control_reply(ask_one(crtp::start_block_v2(1, 10)))).result,
              LogErrno::kNoEntry);
}

/// An outage override holding x, y, z velocity zero in the levelout (sequence 41).
crtp::Override velocity_levelout(core::Action action, std::uint16_t levelout_ms) {
    crtp::Override o{};
    o.sequence = 41;
    o.action = action;
    o.reason = crtp::WireReason::kScalarFreq;
    o.levelout_timeout_ms = levelout_ms;
    o.descent_timeout_ms = 4000;
    o.levelout.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    o.levelout.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    o.levelout.set(core::Axis::kZ, core::AxisMode::kVelocity, 0.0);
    return o;
}

TEST_F(CrtpVehicleTest, OverrideIsAckedAndFlownWithItsPlan) {
    run_ms(4000);
    crtp::Override o = velocity_levelout(core::Action::kLeveloutThenDescent, 500);
    o.descent.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.5);
    const auto ack = ok(crtp::decode_override_ack(ask_one(ok(crtp::encode_override(o)))));
    EXPECT_EQ(ack.sequence, 41);
    EXPECT_EQ(ack.status, crtp::AckStatus::kDelivered);
    run_ms(300);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kLevelout);
    run_ms(500);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kDescent);
    // A second override while one runs is refused, and says so.
    o.sequence = 42;
    const auto again = ok(crtp::decode_override_ack(ask_one(ok(crtp::encode_override(o)))));
    EXPECT_EQ(again.status, crtp::AckStatus::kRejected);
    // Descending at 0.5 m/s from 1 m: down within the 4 s timeout.
    run_ms(3500);
    EXPECT_TRUE(sim_.summary().landed_at_s.has_value());
    EXPECT_FALSE(sim_.summary().crashed);
}

TEST_F(CrtpVehicleTest, OverrideSetpointsRetargetOnlyTheRunningOverrideAndAreNotAcked) {
    run_ms(4000);
    const crtp::Override o = velocity_levelout(core::Action::kLevelout, 3000);
    ASSERT_EQ(ok(crtp::decode_override_ack(ask_one(ok(crtp::encode_override(o))))).status,
              crtp::AckStatus::kDelivered);
    crtp::OverrideSetpoints sp{40, o.levelout, o.descent};  // an older override's
    sp.levelout.set(core::Axis::kX, core::AxisMode::kVelocity, 0.5);
    EXPECT_TRUE(ask(ok(crtp::encode_override_setpoints(sp))).empty());
    EXPECT_EQ(v_.stats().override_setpoints, 0u);
    run_ms(1000);
    EXPECT_NEAR(sim_.quadrotor().state().vel_mps.x(), 0.0, 0.1);  // still holding
    sp.sequence = 41;
    EXPECT_TRUE(ask(ok(crtp::encode_override_setpoints(sp))).empty());
    EXPECT_EQ(v_.stats().override_setpoints, 1u);
    run_ms(1500);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kLevelout);  // the same phase, timeout
    EXPECT_NEAR(sim_.quadrotor().state().vel_mps.x(), 0.5, 0.1);     // at the new setpoint
}

TEST_F(CrtpVehicleTest, ABadOverrideIsRefusedWithoutAnAck) {
    crtp::Override o{};
    o.sequence = 1;
    o.action = core::Action::kDescent;
    auto bytes = bytes_of(ok(crtp::encode_override(o)));
    bytes.back() ^= 0x5A;  // CRC broken
    const auto refused = v_.stats().refused;
    EXPECT_TRUE(ask(ok(Packet::parse(bytes))).empty());
    EXPECT_EQ(v_.stats().refused, refused + 1);
    EXPECT_EQ(v_.stats().overrides, 0u);
}

TEST_F(CrtpVehicleTest, InnovationStreamCarriesEveryUpdateInAtMostOneHundredPacketsPerSecond) {
    run_ms(3000);
    const std::uint16_t id = param_id("cfguard.innovations");
    ask(ok(crtp::param_write_request(id, crtp::ParamType{0x08}, 1)));
    std::size_t updates = 0;
    std::size_t packets = 0;
    std::size_t made = 0;
    for (int i = 0; i < 2000; ++i) {
        std::vector<Packet> out;
        sim_.step(nullptr, nullptr);
        made += sim_.updates().size();
        v_.tick(out);
        if (i % 100 == 0) {
            ask(crtp::link_ping(0.0));  // keep the link alive, as a client does
        }
        for (const auto& p : out) {
            const auto b = ok(crtp::decode_innovations(p));
            updates += b.samples.size();
            ++packets;
            for (const auto& s : b.samples) {
                EXPECT_GE(s.nis, 0.0f);
            }
        }
    }
    // 50 Lighthouse results/s x (8 sweeps + 1 heading) = 450 updates/s.
    EXPECT_GE(made, 800u);
    EXPECT_LE(made - updates, 5u) << "at most the last partial batch is still pending";
    EXPECT_LE(packets, 200u) << "2 s at <= 100 packets/s";
}

TEST_F(CrtpVehicleTest, MalformedRequestsAreCountedAndNeverAnswered) {
    const std::vector<std::vector<std::uint8_t>> bad = {
        {0x5D},                    // log control without a command
        {0x5D, 0x06},              // create without a block id
        {0x5D, 0x03, 0x01},        // legacy start without a period
        {0x5D, 0x08, 0x01, 0x0A},  // v2 start with a 1-byte period
        {0x5C, 0x03, 0x00},        // TOC info with a trailing byte
        {0x5C, 0x02, 0x00},        // TOC item with a 1-byte id
        {0x5E, 0x01},              // log data channel is host-bound
        {0x2D},                    // param read without an id
        {0x2D, 0x00, 0x00, 0x00},  // param read with trailing bytes
        {0xDD},                    // platform version command missing
        {0xDD, 0x07},              // unknown version command
        {0x9D, 0x03, 0x00},        // e-stop with a trailing byte
        {0x9C, 0x0D},              // supervisor query beyond 0x0C
        {0xDE, 0xC1, 0x01},        // truncated override
        {0x4C, 0x02},              // memory info for a memory that does not exist
    };
    for (const auto& b : bad) {
        const auto p = ok(Packet::parse(b));
        EXPECT_TRUE(ask(p).empty()) << "header " << std::hex << int{b[0]};
    }
    EXPECT_EQ(v_.stats().refused, bad.size());
    // And the vehicle still answers properly afterwards.
    EXPECT_EQ(ok(crtp::decode_protocol_version(ask_one(crtp::protocol_version_request()))), 12);
}

Packet generic(crtp::SetpointType type, std::array<float, 4> v) {
    return ok(crtp::encode_setpoint(crtp::Setpoint{crtp::FourFloatSetpoint{type, v}}));
}

TEST(ControlSetpoint, CommanderTypesBecomeTheControllersModes) {
    using Mode = ControlSetpoint::Mode;
    using crtp::SetpointType;
    const auto vel = *control_setpoint(
        crtp::FourFloatSetpoint{SetpointType::kVelocityWorld, {0.5f, -0.25f, 0.1f, 30.0f}}, 0.0);
    EXPECT_EQ(vel.x, Mode::kVelocity);
    EXPECT_EQ(vel.z, Mode::kVelocity);
    EXPECT_EQ(vel.vel_mps, Eigen::Vector3d(0.5, -0.25, 0.1f));
    EXPECT_EQ(vel.yaw_rate_dps, 30.0);
    const auto zd = *control_setpoint(
        crtp::FourFloatSetpoint{SetpointType::kZDistance, {2.0f, -3.0f, 0.0f, 0.4f}}, 0.0);
    EXPECT_EQ(zd.x, Mode::kDisable);
    EXPECT_EQ(zd.z, Mode::kAbs);
    EXPECT_DOUBLE_EQ(zd.roll_deg, 2.0);
    EXPECT_DOUBLE_EQ(zd.pitch_deg, -3.0);
    EXPECT_DOUBLE_EQ(zd.pos_m.z(), static_cast<double>(0.4f));
    // hover: body-frame velocities; heading 90 deg turns body x into world y.
    const auto hv = *control_setpoint(
        crtp::FourFloatSetpoint{SetpointType::kHover, {1.0f, 0.0f, 0.0f, 0.5f}}, 90.0);
    EXPECT_NEAR(hv.vel_mps.x(), 0.0, 1e-9);
    EXPECT_NEAR(hv.vel_mps.y(), 1.0, 1e-9);
    EXPECT_EQ(hv.z, Mode::kAbs);
    const auto pos = *control_setpoint(
        crtp::FourFloatSetpoint{SetpointType::kPosition, {1.0f, 2.0f, 0.5f, 45.0f}}, 0.0);
    EXPECT_EQ(pos.x, Mode::kAbs);
    EXPECT_EQ(pos.pos_m, Eigen::Vector3d(1.0, 2.0, 0.5));
    EXPECT_FALSE(pos.yaw_rate_dps);
    EXPECT_TRUE(control_setpoint(crtp::StopSetpoint{}, 0.0)->motors_off);
    const auto rpyt = *control_setpoint(crtp::RpytSetpoint{0.0f, 0.0f, 0.0f, 40000});
    EXPECT_TRUE(rpyt.z_raw);
    EXPECT_EQ(rpyt.raw_thrust, 40000.0);
    EXPECT_TRUE(control_setpoint(crtp::RpytSetpoint{0.0f, 0.0f, 0.0f, 0})->motors_off);
    EXPECT_FALSE(control_setpoint(crtp::ManualSetpoint{0.0f, 0.0f, 0.0f, 30000, true}, 0.0));
}

TEST_F(CrtpVehicleTest, CommanderSetpointsOutrankTheTrajectoryUntilReleased) {
    run_ms(6000);  // hovering at the scenario's 1 m
    ASSERT_NEAR(sim_.quadrotor().state().pos_m.z(), 1.0, 0.1);
    for (int i = 0; i < 200; ++i) {  // 4 s of zDistance to 0.4 m at 50 Hz
        ask(generic(crtp::SetpointType::kZDistance, {0.0f, 0.0f, 0.0f, 0.4f}));
        run_ms(20);
    }
    EXPECT_TRUE(sim_.commander_has_priority());
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kFlying);
    EXPECT_NEAR(sim_.quadrotor().state().pos_m.z(), 0.4, 0.08);
    EXPECT_EQ(v_.stats().setpoints, 200u);
    EXPECT_TRUE(ask(crtp::notify_setpoint_stop()).empty());
    EXPECT_FALSE(sim_.commander_has_priority());
    run_ms(4000);  // the trajectory flies it back up, and no watchdog fires
    EXPECT_NEAR(sim_.quadrotor().state().pos_m.z(), 1.0, 0.1);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kFlying);
}

TEST_F(CrtpVehicleTest, CommanderWatchdogLevelsOutAfterHalfASecondAndStopsAfterTwo) {
    run_ms(6000);
    ask(generic(crtp::SetpointType::kHover, {0.0f, 0.0f, 0.0f, 1.0f}));
    run_ms(450);
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kFlying);
    run_ms(150);  // > 500 ms (the supervisor's 25 Hz tick within 40 ms)
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kWarningLevelOut);
    // z held as it was, after the sink of the mode change (the re-initialised vz integral).
    EXPECT_GT(sim_.quadrotor().state().pos_m.z(), 0.6);
    run_ms(1350);  // 1950 ms since the setpoint
    EXPECT_EQ(sim_.supervisor_state(), SupervisorState::kWarningLevelOut);
    run_ms(150);
    // Watchdog timeout: free fall, which locks the vehicle once it is down (reference §7.3).
    EXPECT_TRUE(sim_.supervisor_state() == SupervisorState::kExceptFreeFall ||
                sim_.supervisor_state() == SupervisorState::kLocked)
        << kSupervisorStateNames[static_cast<std::size_t>(sim_.supervisor_state())];
    for (const double m : sim_.quadrotor().pwm()) {
        EXPECT_LT(m, 20000.0);  // spinning down: the motors are cut
    }
}

TEST_F(CrtpVehicleTest, TheWatchdogsLevelOutStopsAStaleYawRate) {
    run_ms(6000);
    const auto yaw = [this] {
        const auto& q = sim_.quadrotor().state().att;
        return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()),
                          1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z())) *
               180.0 / 3.14159265358979;
    };
    const double before = yaw();
    ask(generic(crtp::SetpointType::kHover, {0.0f, 0.0f, 45.0f, 1.0f}));  // 45 deg/s
    run_ms(600);  // turning, then the 500 ms warning levels it out
    ASSERT_EQ(sim_.supervisor_state(), SupervisorState::kWarningLevelOut);
    const double at_levelout = yaw();
    EXPECT_GT(at_levelout - before, 10.0);  // it did turn while the setpoint was fresh
    run_ms(1000);
    // Settling onto the frozen target at most; a stale rate would have added another 45 deg.
    EXPECT_LT(std::abs(yaw() - at_levelout), 8.0);
}

TEST_F(CrtpVehicleTest, StopSetpointCutsTheMotorsAndAnUnknownTypeIsAStop) {
    run_ms(6000);
    ask(ok(crtp::encode_setpoint(crtp::Setpoint{crtp::StopSetpoint{}})));
    run_ms(700);  // 1 m falls in 0.45 s
    EXPECT_TRUE(sim_.quadrotor().on_ground());
    run_ms(3000);
    // An unknown type decodes as a stop too (the firmware zeroes the setpoint first).
    const Packet unknown = pkt({0x70, 12});
    ask(unknown);
    EXPECT_EQ(v_.stats().setpoints, 2u);
    run_ms(100);
    EXPECT_TRUE(sim_.quadrotor().on_ground());
}

TEST_F(CrtpVehicleTest, HighLevelCommandsAreRepliedWithThePlannersResult) {
    run_ms(6000);  // hovering at the scenario's 1 m
    // [cmd, group, byte 2 of the request, result] (reference §6.4).
    const auto land = ok(crtp::decode_hl_reply(ask_one(crtp::hl_land(0.0f, 0.0f, true, 3.0f))));
    EXPECT_EQ(land.command, 8);
    EXPECT_EQ(land.result, 0);
    EXPECT_EQ(ok(crtp::decode_hl_reply(ask_one(crtp::hl_land(0.0f, 0.0f, true, 3.0f)))).result, 1)
        << "already landing";
    EXPECT_EQ(ok(crtp::decode_hl_reply(ask_one(pkt({0x80, 5, 0, 0, 0})))).result, 8)
        << "START_TRAJECTORY: not run here, ENOEXEC";
    EXPECT_EQ(
        ok(crtp::decode_hl_reply(ask_one(crtp::hl_takeoff(1.0f, 0.0f, true, 2.0f, 4)))).result, 0)
        << "another group's command is ignored";
    EXPECT_EQ(sim_.hl_state(), HlPlanner::State::kLanding);
    ASSERT_EQ(v_.param("hlCommander.groupmask"), 0.0);
    const auto refused = v_.stats().refused;
    EXPECT_TRUE(ask(pkt({0x80, 8, 0, 0})).empty()) << "a truncated LAND_2 is not answered";
    EXPECT_EQ(v_.stats().refused, refused + 1);
    run_ms(4000);
    EXPECT_TRUE(sim_.summary().landed_at_s);
    EXPECT_FALSE(sim_.summary().crashed);
}

TEST(LinkShaper, UnlimitedPassesEverythingAtOnce) {
    LinkShaper s({}, 1);
    for (int i = 0; i < 50; ++i) {
        s.push(crtp::link_ping(i), 0.0);
    }
    std::vector<Packet> out;
    s.release(0.0, out);
    EXPECT_EQ(out.size(), 50u);
}

TEST(LinkShaper, LatencyDelaysAndRateLimitsSpreads) {
    LinkShaper s({100.0, 0.0, 20.0}, 1);  // 100 packets/s, 20 ms
    for (int i = 0; i < 100; ++i) {
        s.push(crtp::link_ping(i), 0.0);
    }
    std::vector<Packet> out;
    s.release(19.0, out);
    EXPECT_TRUE(out.empty());
    // From 20 ms on, one per 10 ms of link time (the credit earned while idle included).
    std::vector<std::size_t> released_by;
    for (int t = 20; t <= 1020; ++t) {
        s.release(t, out);
        released_by.push_back(out.size());
    }
    EXPECT_GE(out.size(), 95u);
    EXPECT_LE(released_by[0], 10u) << "a burst is at most 10 packets";
    EXPECT_GE(released_by[500], 50u);  // t = 520 ms: 1 + 52 packets of credit
    EXPECT_LE(released_by[500], 54u);
}

TEST(LinkShaper, LossRateIsTheConfiguredProbability) {
    LinkShaper s({0.0, 0.25, 0.0}, 3);
    for (int i = 0; i < 20000; ++i) {
        s.push(crtp::link_ping(i), 0.0);
    }
    // Binomial(20000, 0.25): sd = 61, so +-300 is about 5 sd.
    EXPECT_NEAR(static_cast<double>(s.lost()), 5000.0, 300.0);
    std::vector<Packet> out;
    s.release(0.0, out);
    EXPECT_EQ(out.size() + s.lost() + s.dropped(), 20000u);
    EXPECT_EQ(out.size(), LinkShaper::kQueueLimit) << "the queue holds 200, the rest is dropped";
}

}  // namespace
}  // namespace cfguard::gateway::sim
