// SPDX-License-Identifier: Apache-2.0
// Byte layouts from reference §1.3, §4, §6.4-§6.7 worked out by hand.
#include "cfguard/crtp/commands.hpp"

#include <gtest/gtest.h>

#include "crtp_test_support.hpp"

#include <algorithm>
#include <bit>
#include <fstream>
#include <limits>
#include <random>

#include "cfguard/crtp/log.hpp"

namespace cfguard::gateway::crtp {
namespace {

using testing::bytes_of;
using testing::err;
using testing::ok;
using testing::pkt;

TEST(Link, PingIsNineBytesAndEchoes) {
    const Packet ping = link_ping(12.5);
    EXPECT_EQ(ping.header(), 0xF0);
    EXPECT_EQ(ping.payload().size(), 9u);         // [0x00, float64] (reference §1.3)
    EXPECT_EQ(ok(decode_link_ping(ping)), 12.5);  // an echo is the packet sent back unchanged
    EXPECT_EQ(ok(decode_link_source(pkt({0xF1, 'B', 'i', 't', 'c', 'r', 'a', 'z', 'e', ' ', 'C',
                                         'r',  'a', 'z', 'y', 'f', 'l', 'i', 'e', 0,   0,   0}))),
              "Bitcraze Crazyflie");
}

TEST(Platform, VersionAndDeviceType) {
    EXPECT_EQ(bytes_of(protocol_version_request()), (std::vector<std::uint8_t>{0xD1, 0x00}));
    EXPECT_EQ(ok(decode_protocol_version(pkt({0xD1, 0x00, 12, 0, 0, 0}))), 12);
    EXPECT_EQ(ok(decode_protocol_version(pkt({0xD1, 0x00, 9}))), 9);  // older one-byte reply
    EXPECT_EQ(ok(decode_device_type(pkt({0xD1, 0x02, 'C', 'F', '2', '.', '1'}))), "CF2.1");
    EXPECT_EQ(ok(decode_firmware_version(pkt({0xD1, 0x01, '2', '0', '2', '6', '.', '0', '8'}))),
              "2026.08");
    EXPECT_EQ(err(decode_device_type(pkt({0xD1, 0x01, 'x'}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_device_type(pkt({0xD1, 0x02, 0xC3}))), Error::kBadName);
}

TEST(Params, TypeByteMeaning) {
    EXPECT_EQ(ParamType{0x08}.size(), 1u);  // uint8
    EXPECT_TRUE(ParamType{0x08}.is_unsigned());
    EXPECT_EQ(ParamType{0x02}.size(), 4u);    // int32
    EXPECT_TRUE(ParamType{0x06}.is_float());  // float
    EXPECT_EQ(ParamType{0x05}.size(), 2u);    // FP16
    EXPECT_TRUE(ParamType{0x48}.read_only());
    EXPECT_TRUE(ParamType{0x18}.extended());
}

TEST(Params, TocItemAndInfo) {
    const auto item = ok(decode_param_toc_item(
        pkt({0x20, 0x02, 0x05, 0x00, 0x08, 's', 't', 'a', 'b', 0, 'e', 's', 't', 0})));
    ASSERT_TRUE(item);
    EXPECT_EQ(item->id, 5);
    EXPECT_EQ(item->group, "stab");
    EXPECT_EQ(item->name, "est");
    EXPECT_FALSE(ok(decode_param_toc_item(pkt({0x20, 0x02}))));  // out of range
    EXPECT_EQ(err(decode_param_toc_item(pkt({0x20, 0x02, 5, 0, 0x88, 'a', 0, 'b', 0}))),
              Error::kBadValue);  // group entries never go on the wire
    const auto info = ok(decode_param_toc_info(pkt({0x20, 0x03, 0x10, 0x00, 1, 2, 3, 4})));
    EXPECT_EQ(info.count, 16);
    EXPECT_EQ(info.crc, 0x04030201u);
}

TEST(Params, ReadWriteAndTheirReplies) {
    EXPECT_EQ(bytes_of(param_read_request(0x0105)), (std::vector<std::uint8_t>{0x21, 0x05, 0x01}));
    const ParamType u8{0x08};
    const ParamType f32{0x06};
    const ParamType i16{0x01};
    EXPECT_EQ(ok(decode_param_read(pkt({0x21, 5, 0, 0, 2}), u8)).value, 2.0);
    const auto missing = ok(decode_param_read(pkt({0x21, 5, 0, 2}), u8));
    EXPECT_EQ(missing.status, 2);  // ENOENT
    EXPECT_FALSE(missing.value);
    EXPECT_EQ(ok(decode_param_read(pkt({0x21, 5, 0, 0, 0xFE, 0xFF}), i16)).value, -2.0);
    // Writing 2 to a uint8 (stabilizer.estimator = Kalman): the ack echoes [id, 2].
    const Packet w = ok(param_write_request(5, u8, 2.0));
    EXPECT_EQ(bytes_of(w), (std::vector<std::uint8_t>{0x22, 5, 0, 2}));
    EXPECT_EQ(ok(decode_param_write_ack(w, u8)).value, 2.0);
    const auto wf = ok(param_write_request(9, f32, 0.5));
    EXPECT_EQ(ok(decode_param_write_ack(wf, f32)).value, 0.5);
    EXPECT_EQ(ok(decode_param_write_ack(pkt({0x22, 9, 0, 2}), f32)).status, 2);      // unknown id
    EXPECT_EQ(err(param_write_request(5, u8, 300.0)), Error::kBadValue);             // out of range
    EXPECT_EQ(err(param_write_request(5, ParamType{0x48}, 1.0)), Error::kBadValue);  // read-only
    EXPECT_EQ(ok(decode_param_value_updated(pkt({0x23, 0x01, 5, 0, 7}), u8)).value, 7.0);
}

TEST(Params, SetByName) {
    const Packet p = ok(param_set_by_name("kalman", "resetEstimation", ParamType{0x08}, 1.0));
    EXPECT_EQ(p.header(), 0x23);
    const std::vector<std::uint8_t> expected{0x23, 0x00, 'k', 'a', 'l', 'm', 'a', 'n',  0,
                                             'r',  'e',  's', 'e', 't', 'E', 's', 't',  'i',
                                             'm',  'a',  't', 'i', 'o', 'n', 0,   0x08, 1};
    EXPECT_EQ(bytes_of(p), expected);
    EXPECT_EQ(ok(decode_param_set_by_name_reply(pkt({0x23, 0x00, 'a', 0, 'b', 0, 13}))),
              13);  // EACCES
    EXPECT_EQ(
        err(param_set_by_name("a_very_long_group_name", "a_very_long_param", ParamType{0x06}, 1.0)),
        Error::kTooLong);
}

TEST(HighLevel, TakeoffLandStopGoToAndReply) {
    const Packet t = hl_takeoff(1.0f, 0.0f, true, 2.0f);
    EXPECT_EQ(t.header(), 0x80);
    EXPECT_EQ(t.payload().size(), 15u);  // TAKEOFF_2 (reference §6.4)
    EXPECT_EQ(t.payload()[0], 7);
    EXPECT_EQ(hl_land(0.0f, 0.0f, true, 2.0f).payload()[0], 8);
    EXPECT_EQ(bytes_of(hl_stop()), (std::vector<std::uint8_t>{0x80, 3, 0}));
    const Packet g = hl_go_to(1, 2, 3, 0.5f, 4, false);
    EXPECT_EQ(g.payload().size(), 24u);  // GO_TO_2
    EXPECT_EQ(g.payload()[0], 12);
    const Packet g1 = hl_go_to_v1(1, 2, 3, 0.5f, 4, true);
    EXPECT_EQ(g1.payload().size(), 23u);  // GO_TO: command, group, relative, 5 floats
    EXPECT_EQ(g1.payload()[0], 4);
    const auto d1 = ok(decode_hl_command(g1));
    EXPECT_EQ(d1.kind, HlCommand::Kind::kGoTo);
    EXPECT_TRUE(d1.relative);
    EXPECT_FALSE(d1.linear);
    EXPECT_EQ(d1.z, 3.0f);
    EXPECT_EQ(d1.duration_s, 4.0f);
    const auto r = ok(decode_hl_reply(pkt({0x80, 7, 0, 0, 16})));
    EXPECT_EQ(r.command, 7);
    EXPECT_EQ(r.result, 16);  // EBUSY: the supervisor does not allow flying
    EXPECT_EQ(err(decode_hl_reply(pkt({0x80, 7, 0, 0, 5}))), Error::kBadValue);
    EXPECT_EQ(err(decode_hl_reply(pkt({0x80, 7, 0}))), Error::kTooShort);
}

TEST(HighLevel, RequestsDecodeAsTheyWereEncoded) {
    const auto t = ok(decode_hl_command(hl_takeoff(1.25f, 0.5f, true, 2.0f, 3)));
    EXPECT_EQ(t.kind, HlCommand::Kind::kTakeoff);
    EXPECT_EQ(t.group, 3);
    EXPECT_FLOAT_EQ(t.z, 1.25f);
    EXPECT_FLOAT_EQ(t.yaw_rad, 0.5f);
    EXPECT_TRUE(t.use_current_yaw);
    EXPECT_FLOAT_EQ(t.duration_s, 2.0f);
    const auto l = ok(decode_hl_command(hl_land(0.0f, 0.0f, false, 3.5f)));
    EXPECT_EQ(l.kind, HlCommand::Kind::kLand);
    EXPECT_FALSE(l.use_current_yaw);
    EXPECT_FLOAT_EQ(l.duration_s, 3.5f);
    EXPECT_EQ(ok(decode_hl_command(hl_stop())).kind, HlCommand::Kind::kStop);
    const auto g = ok(decode_hl_command(hl_go_to(1, -2, 3, 0.25f, 4, true, true)));
    EXPECT_EQ(g.kind, HlCommand::Kind::kGoTo);
    EXPECT_FLOAT_EQ(g.x, 1.0f);
    EXPECT_FLOAT_EQ(g.y, -2.0f);
    EXPECT_FLOAT_EQ(g.z, 3.0f);
    EXPECT_FLOAT_EQ(g.yaw_rad, 0.25f);
    EXPECT_FLOAT_EQ(g.duration_s, 4.0f);
    EXPECT_TRUE(g.relative);
    EXPECT_TRUE(g.linear);
}

TEST(HighLevel, BadRequestsAreTypedErrors) {
    EXPECT_EQ(err(decode_hl_command(pkt({0x80}))), Error::kTooShort);
    EXPECT_EQ(err(decode_hl_command(pkt({0x80, 8, 0, 0, 0}))), Error::kTooShort);
    EXPECT_EQ(err(decode_hl_command(pkt({0x80, 5, 0, 0, 0}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_hl_command(pkt({0x80, 3, 0, 9}))), Error::kTrailingBytes);
    EXPECT_EQ(err(decode_hl_command(pkt({0x81, 3, 0}))), Error::kWrongPort);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(err(decode_hl_command(hl_land(0.0f, 0.0f, true, nan))), Error::kBadValue);
    EXPECT_EQ(err(decode_hl_command(hl_go_to(nan, 0, 1, 0, 2, false))), Error::kBadValue);
}

TEST(Localization, EmergencyStopPathsBeforeProtocol12) {
    EXPECT_EQ(bytes_of(loc_emergency_stop()), (std::vector<std::uint8_t>{0x61, 3}));
    EXPECT_EQ(bytes_of(loc_emergency_stop_watchdog()), (std::vector<std::uint8_t>{0x61, 4}));
    EXPECT_EQ(loc_ext_position(1, 2, 3).payload().size(), 12u);
}

TEST(Supervisor, CommandsRepliesAndBitfield) {
    EXPECT_EQ(bytes_of(sup_arm(true)), (std::vector<std::uint8_t>{0x91, 0x01, 1}));
    EXPECT_EQ(bytes_of(sup_emergency_stop()), (std::vector<std::uint8_t>{0x91, 0x03}));
    EXPECT_EQ(bytes_of(sup_emergency_stop_watchdog()), (std::vector<std::uint8_t>{0x91, 0x04}));
    EXPECT_EQ(bytes_of(sup_state_request()), (std::vector<std::uint8_t>{0x90, 0x0C}));
    const auto arm = ok(decode_sup_command_reply(pkt({0x91, 0x81, 1, 1})));
    EXPECT_EQ(arm.command, 1);
    EXPECT_TRUE(arm.success);
    EXPECT_TRUE(arm.state);
    EXPECT_EQ(err(decode_sup_command_reply(pkt({0x91, 0x01, 1, 1}))), Error::kUnknownCommand);
    // canBeArmed | canFly | isFlying | deck fault
    const auto bits = ok(decode_sup_state(pkt({0x90, 0x8C, 0x19, 0x08})));
    EXPECT_TRUE(bits.can_be_armed());
    EXPECT_TRUE(bits.can_fly());
    EXPECT_TRUE(bits.flying());
    EXPECT_TRUE(bits.deck_fault());
    EXPECT_FALSE(bits.armed());
    EXPECT_FALSE(bits.locked());
    EXPECT_EQ(err(decode_sup_state(pkt({0x90, 0x8C, 0, 0x10}))), Error::kBadValue);
}

constexpr std::array<std::uint8_t, 6> kParamTypes{0x08, 0x01, 0x06, 0x05, 0x0A, 0x07};

TEST(Robustness, RandomBytesThroughTheCommandDecoders) {
    std::size_t decoded = 0;
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> len(1, 31);
    std::uniform_int_distribution<int> byte(0, 255);
    const std::array<std::uint8_t, 7> headers{0xF0, 0xF1, 0xD1, 0x20, 0x21, 0x22, 0x23};
    for (int i = 0; i < 100000; ++i) {
        std::vector<std::uint8_t> b(static_cast<std::size_t>(len(rng)));
        for (auto& x : b) {
            x = static_cast<std::uint8_t>(byte(rng));
        }
        if (i % 2 == 0) {
            b[0] = headers[static_cast<std::size_t>(i / 2) % headers.size()];
        }
        const Packet p = std::get<Packet>(Packet::parse(b));
        for (const std::uint8_t t : kParamTypes) {
            decoded +=
                std::holds_alternative<ParamValue>(decode_param_read(p, ParamType{t})) ? 1 : 0;
            static_cast<void>(decode_param_write_ack(p, ParamType{t}));
            static_cast<void>(decode_param_value_updated(p, ParamType{t}));
        }
        static_cast<void>(decode_param_toc_item(p));
        static_cast<void>(decode_param_toc_info(p));
        static_cast<void>(decode_param_set_by_name_reply(p));
        static_cast<void>(decode_link_ping(p));
        static_cast<void>(decode_link_source(p));
        static_cast<void>(decode_protocol_version(p));
        static_cast<void>(decode_device_type(p));
        static_cast<void>(decode_hl_reply(p));
        static_cast<void>(decode_hl_command(p));
        static_cast<void>(decode_sup_command_reply(p));
        static_cast<void>(decode_sup_state(p));
    }
    // Nothing above may crash or read out of bounds (the ASan run checks); and random packets
    // do reach the decoders' success paths.
    EXPECT_GT(decoded, 0u);
}

TEST(Memory, CountAndInfo) {
    // Reference §5: ch0 [0x01] -> [0x01, n]; [0x02, id] -> [0x02, id, type, size u32, addr u64].
    EXPECT_EQ(bytes_of(mem_count_request()), (std::vector<std::uint8_t>{0x40, 0x01}));
    EXPECT_EQ(ok(decode_mem_count(pkt({0x40, 0x01, 3}))), 3);
    EXPECT_EQ(bytes_of(mem_info_request(2)), (std::vector<std::uint8_t>{0x40, 0x02, 2}));
    const MemInfo m = ok(decode_mem_info(pkt({0x40, 0x02, 2, 0x12, 0x00, 0x10, 0x00, 0x00, 0x88,
                                              0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11})));
    EXPECT_EQ(m.id, 2);
    EXPECT_EQ(m.type, 0x12);
    EXPECT_EQ(m.size, 4096u);
    EXPECT_EQ(m.address, 0x1122334455667788ull);
    EXPECT_EQ(err(decode_mem_info(pkt({0x40, 0x02, 2, 0x12, 0x00, 0x10}))), Error::kTooShort);
    EXPECT_EQ(err(decode_mem_count(pkt({0x40, 0x02, 3}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_mem_count(pkt({0x41, 0x01, 3}))), Error::kWrongPort);
    EXPECT_EQ(err(decode_mem_count(pkt({0x40, 0x01, 3, 4}))), Error::kTrailingBytes);
}

// A Lighthouse deck's memory as the firmware's emulated one-wire bus writes it (vid 0xBC,
// pid 0x10, name "bcLighthouse4", revision "C", the rest 0xFF). The two check bytes were
// computed with Python's zlib.crc32: 0x43 over the 7 header bytes, 0x0F over the 20 TLV bytes.
std::vector<std::uint8_t> lighthouse_deck_memory() {
    std::vector<std::uint8_t> m(kDeckMemorySize, 0xFF);
    const std::vector<std::uint8_t> head{0xEB, 0, 0, 0, 0, 0xBC, 0x10, 0x43, 0, 18, 1, 13};
    std::copy(head.begin(), head.end(), m.begin());
    const std::string name = "bcLighthouse4";
    std::copy(name.begin(), name.end(), m.begin() + 12);
    m[25] = 2;
    m[26] = 1;
    m[27] = 'C';
    m[28] = 0x0F;
    return m;
}

TEST(Memory, ADeckMemoryDecodesAsTheFirmwareReadsIt) {
    const auto d = ok(decode_deck_memory(lighthouse_deck_memory()));
    EXPECT_EQ(d.vid, 0xBC);
    EXPECT_EQ(d.pid, 0x10);
    EXPECT_EQ(d.used_pins, 0u);
    EXPECT_EQ(d.name, "bcLighthouse4");
    EXPECT_EQ(d.revision, "C");
}

TEST(Memory, AnEncodedDeckMemoryIsTheFirmwaresBytes) {
    // The simulator's memories: the same 112 bytes as the fixture (CRCs from Python's zlib).
    const auto raw = encode_deck_memory(DeckMemory{0, 0xBC, 0x10, "bcLighthouse4", "C"});
    EXPECT_EQ(std::vector<std::uint8_t>(raw.begin(), raw.end()), lighthouse_deck_memory());
}

TEST(Memory, ADamagedDeckMemoryIsAnErrorNotADeck) {
    auto m = lighthouse_deck_memory();
    m[5] = 0xBD;  // vid changed under its check byte
    EXPECT_EQ(err(decode_deck_memory(m)), Error::kBadCrc);
    m = lighthouse_deck_memory();
    m[15] = 'X';  // a name byte
    EXPECT_EQ(err(decode_deck_memory(m)), Error::kBadCrc);
    m = lighthouse_deck_memory();
    m[0] = 0xFF;  // an empty (erased) memory
    EXPECT_EQ(err(decode_deck_memory(m)), Error::kBadValue);
    m = lighthouse_deck_memory();
    m[9] = 120;  // elements past the 112 bytes
    EXPECT_EQ(err(decode_deck_memory(m)), Error::kBadValue);
    m = lighthouse_deck_memory();
    m.resize(100);
    EXPECT_EQ(err(decode_deck_memory(m)), Error::kTooShort);
}

/// The bytes the official client packs (tests/fixtures/lighthouse_memory): "geometry HEX" or
/// "calibration HEX".
std::vector<std::uint8_t> cflib_bytes(const std::string& what) {
    std::ifstream f(std::string(CFGUARD_SOURCE_DIR) +
                    "/tests/fixtures/lighthouse_memory/cflib_bytes.txt");
    std::string key;
    std::string hex;
    while (f >> key >> hex) {
        if (key == what) {
            std::vector<std::uint8_t> out;
            for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
                out.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
            }
            return out;
        }
    }
    ADD_FAILURE() << "no " << what << " line in the fixture";
    return {};
}

TEST(LighthouseMemory, GeometryDecodesAsTheOfficialClientPackedIt) {
    const auto raw = cflib_bytes("geometry");
    ASSERT_EQ(raw.size(), kLighthouseGeometrySize);
    const auto g = ok(decode_lighthouse_geometry(raw));
    // cflib_bytes.py's values.
    EXPECT_FLOAT_EQ(g.origin[0], -1.9F);
    EXPECT_EQ(g.origin[1], 2.25F);
    EXPECT_FLOAT_EQ(g.origin[2], 2.6F);
    EXPECT_EQ(g.rotation[0][1], -0.25F);  // rows: [0][1] is the first row's second element
    EXPECT_EQ(g.rotation[1][2], -2.0F);
    EXPECT_EQ(g.rotation[2][0], 3.5F);
    EXPECT_TRUE(g.valid);
    const auto again = encode_lighthouse_geometry(g);
    EXPECT_EQ(std::vector<std::uint8_t>(again.begin(), again.end()), raw);
}

TEST(LighthouseMemory, CalibrationDecodesAsTheOfficialClientPackedIt) {
    const auto raw = cflib_bytes("calibration");
    ASSERT_EQ(raw.size(), kLighthouseCalibrationSize);
    const auto c = ok(decode_lighthouse_calibration(raw));
    for (std::size_t k = 0; k < 2; ++k) {
        const auto& s = c.sweep[k];
        const float i = static_cast<float>(k);  // cflib packed sweep k with values k apart
        EXPECT_FLOAT_EQ(s.phase, -0.005F - i);
        EXPECT_FLOAT_EQ(s.tilt, 0.04F + i);
        EXPECT_EQ(s.curve, 0.25F + i);
        EXPECT_FLOAT_EQ(s.gibmag, -0.0035F - i);
        EXPECT_FLOAT_EQ(s.gibphase, 2.1F + i);
        EXPECT_EQ(s.ogeemag, 0.5F + i);
        EXPECT_EQ(s.ogeephase, -1.25F - i);
    }
    EXPECT_EQ(c.uid, 0xC0FFEE42U);
    EXPECT_TRUE(c.valid);
    const auto again = encode_lighthouse_calibration(c);
    EXPECT_EQ(std::vector<std::uint8_t>(again.begin(), again.end()), raw);
}

TEST(LighthouseMemory, ShortOrDamagedBytesAreErrorsAndTheSizeTellsTheStations) {
    auto raw = cflib_bytes("geometry");
    EXPECT_EQ(err(decode_lighthouse_geometry(std::span(raw).first(48))), Error::kTooShort);
    raw[48] = 7;  // a bool the firmware never stores
    EXPECT_EQ(err(decode_lighthouse_geometry(raw)), Error::kBadValue);
    auto cal = cflib_bytes("calibration");
    EXPECT_EQ(err(decode_lighthouse_calibration(std::span(cal).first(60))), Error::kTooShort);
    cal[60] = 2;
    EXPECT_EQ(err(decode_lighthouse_calibration(cal)), Error::kBadValue);
    // handleMemGetSize: 0x1000 + stations * 61 (4 in the firmware of 2024.04, 16 today).
    EXPECT_EQ(lighthouse_station_count(0x1000 + 4 * 61), 4u);
    EXPECT_EQ(lighthouse_station_count(0x1000 + 16 * 61), 16u);
    EXPECT_EQ(lighthouse_station_count(0x1000 + 61 + 3), 0u);
    EXPECT_EQ(lighthouse_station_count(112), 0u);
}

TEST(Memory, ReadAndWrite) {
    // ch1 read [id, addr u32, len] -> [id, addr u32, status, data...]; ch2 write
    // [id, addr u32, data...] -> [id, addr u32, status].
    EXPECT_EQ(bytes_of(ok(mem_read_request(1, 0x00000100, 24))),
              (std::vector<std::uint8_t>{0x41, 1, 0x00, 0x01, 0x00, 0x00, 24}));
    EXPECT_EQ(err(mem_read_request(1, 0, 25)), Error::kBadValue);  // 24 fit a reply
    EXPECT_EQ(err(mem_read_request(1, 0, 0)), Error::kBadValue);
    const MemReply r = ok(decode_mem_read(pkt({0x41, 1, 0x00, 0x01, 0x00, 0x00, 0, 0xAA, 0xBB})));
    EXPECT_EQ(r.id, 1);
    EXPECT_EQ(r.address, 0x100u);
    EXPECT_EQ(r.status, 0);
    EXPECT_EQ(r.data, (std::vector<std::uint8_t>{0xAA, 0xBB}));
    const MemReply eio = ok(decode_mem_read(pkt({0x41, 1, 0, 0, 0, 0, 5})));
    EXPECT_EQ(eio.status, 5);
    EXPECT_TRUE(eio.data.empty());
    EXPECT_EQ(err(decode_mem_read(pkt({0x41, 1, 0, 0, 0, 0, 5, 0xAA}))), Error::kTrailingBytes);
    EXPECT_EQ(err(decode_mem_read(pkt({0x41, 1, 0, 0}))), Error::kTooShort);
    const std::vector<std::uint8_t> data(25, 0x5A);
    const auto w = bytes_of(ok(mem_write_request(7, 0x01020304, data)));
    ASSERT_EQ(w.size(), 1u + 5u + 25u);  // a full 30-byte payload
    EXPECT_EQ(std::vector<std::uint8_t>(w.begin(), w.begin() + 6),
              (std::vector<std::uint8_t>{0x42, 7, 0x04, 0x03, 0x02, 0x01}));
    EXPECT_EQ(err(mem_write_request(7, 0, std::vector<std::uint8_t>(26, 0))), Error::kBadValue);
    EXPECT_EQ(err(mem_write_request(7, 0, {})), Error::kBadValue);
    const MemReply ack = ok(decode_mem_write(pkt({0x42, 7, 0x04, 0x03, 0x02, 0x01, 0})));
    EXPECT_EQ(ack.address, 0x01020304u);
    EXPECT_EQ(ack.status, 0);
    EXPECT_EQ(err(decode_mem_write(pkt({0x42, 7, 0x04, 0x03, 0x02, 0x01}))), Error::kTooShort);
}

}  // namespace
}  // namespace cfguard::gateway::crtp
