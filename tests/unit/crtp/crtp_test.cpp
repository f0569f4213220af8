// SPDX-License-Identifier: Apache-2.0
// Byte layouts from reference §1, §3, §6.2 worked out by hand; cfguard's own messages from
// docs/protocol.md.
#include <gtest/gtest.h>

#include "crtp_test_support.hpp"

#include <bit>
#include <cmath>
#include <random>

#include "cfguard/core/emergency_strategy.hpp"
#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/crtp/setpoint.hpp"

namespace cfguard::gateway::crtp {
namespace {

using testing::bytes_of;
using testing::err;
using testing::ok;
using testing::pkt;

TEST(Packet, HeaderBitsAndCflibLinkBits) {
    const std::array<std::uint8_t, 1> b{0x03};
    const Packet p = ok(Packet::make(Port::kLog, 1, b));
    EXPECT_EQ(p.header(), 0x51);                    // port 5 << 4 | channel 1
    EXPECT_EQ(p.with_link_bits(3).header(), 0x5D);  // what cflib sends (reference §1.1)
    EXPECT_EQ(p.with_link_bits(3).port(), 5);
    EXPECT_EQ(p.with_link_bits(3).channel(), 1);
}

TEST(Packet, NullPacketsAndSizeLimits) {
    EXPECT_TRUE(pkt({0xFF}).is_null());
    EXPECT_TRUE(pkt({0xF3, 0x05}).is_null());
    EXPECT_FALSE(pkt({0xFC}).is_null());  // port 15 channel 0: echo
    std::vector<std::uint8_t> big(31, 0);
    EXPECT_EQ(err(Packet::make(Port::kLog, 0, big)), Error::kTooLong);
    std::vector<std::uint8_t> wire(32, 0);
    EXPECT_EQ(err(Packet::parse(wire)), Error::kTooLong);
    EXPECT_EQ(err(Packet::parse({})), Error::kEmpty);
    EXPECT_EQ(err(Packet::make(Port::kLog, 4, {})), Error::kBadValue);
}

TEST(Packet, ReadExactTakesFieldsInOrderAndRefusesShortOrLongPayloads) {
    // u16 0x1234, u8 0x56, u32 0x0A0B0C0D, little-endian.
    const std::array<std::uint8_t, 7> bytes{0x34, 0x12, 0x56, 0x0D, 0x0C, 0x0B, 0x0A};
    using Fields = std::tuple<std::uint16_t, std::uint8_t, std::uint32_t>;
    ByteReader r(bytes);
    EXPECT_EQ(ok(read_exact<std::uint16_t, std::uint8_t, std::uint32_t>(r)),
              (Fields{0x1234, 0x56, 0x0A0B0C0D}));
    ByteReader short_reader{std::span<const std::uint8_t>(bytes).first(6)};
    EXPECT_EQ(err(read_exact<std::uint16_t, std::uint8_t, std::uint32_t>(short_reader)),
              Error::kTooShort);
    ByteReader long_reader(bytes);
    EXPECT_EQ(err(read_exact<std::uint16_t, std::uint8_t, std::uint8_t>(long_reader)),
              Error::kTrailingBytes);

    // open_fields checks port, channel and command before the fields: port 9 channel 0.
    const auto sup = pkt({0x90, 0x8C, 0x01, 0x00});
    EXPECT_EQ(ok(open_fields<std::uint16_t>(sup, Port::kSupervisor, 0, 0x8C)),
              std::tuple<std::uint16_t>{0x0001});
    EXPECT_EQ(err(open_fields<std::uint16_t>(sup, Port::kLog, 0, 0x8C)), Error::kWrongPort);
    EXPECT_EQ(err(open_fields<std::uint16_t>(sup, Port::kSupervisor, 0, 0x8D)),
              Error::kUnknownCommand);
}

TEST(Fp16, KnownEncodingsAndExactRoundTrip) {
    EXPECT_EQ(float_to_half(1.0f), 0x3C00);
    EXPECT_EQ(float_to_half(0.5f), 0x3800);
    EXPECT_EQ(float_to_half(-2.0f), 0xC000);
    EXPECT_EQ(float_to_half(65504.0f), 0x7BFF);         // largest half
    EXPECT_EQ(float_to_half(6.103515625e-5f), 0x0400);  // smallest normal
    EXPECT_EQ(float_to_half(5.9604645e-8f), 0x0001);    // smallest subnormal
    EXPECT_EQ(float_to_half(1e6f), 0x7C00);             // overflow: infinity
    EXPECT_EQ(half_to_float(0x3555), 0.333251953125f);
    for (std::uint32_t h = 0; h < 0x10000; ++h) {
        const float f = half_to_float(static_cast<std::uint16_t>(h));
        if (!std::isnan(f)) {
            ASSERT_EQ(float_to_half(f), h) << std::hex << h;
        }
    }
}

TEST(Log, TocInfoV2) {
    // [0x03, count 0x0123, crc 0xDEADBEEF, 16 blocks, 128 ops]
    const auto i =
        ok(decode_toc_info(pkt({0x50, 0x03, 0x23, 0x01, 0xEF, 0xBE, 0xAD, 0xDE, 16, 128})));
    EXPECT_EQ(i.count, 0x0123);
    EXPECT_EQ(i.crc, 0xDEADBEEFu);
    EXPECT_EQ(i.max_blocks, 16);
    EXPECT_EQ(i.max_ops, 128);
    EXPECT_EQ(bytes_of(toc_info_request()), (std::vector<std::uint8_t>{0x50, 0x03}));
    EXPECT_EQ(err(decode_toc_info(pkt({0x50, 0x03, 0x23}))), Error::kTooShort);
    EXPECT_EQ(err(decode_toc_info(pkt({0x50, 0x01, 0, 0, 0, 0, 0, 0, 0}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_toc_info(pkt({0x20, 0x03}))), Error::kWrongPort);
}

TEST(Log, TocItemV2AndItsBadInputs) {
    // id 7, float (flags stripped from 0x27), "pm\0vbat\0"
    const auto item = ok(
        decode_toc_item(pkt({0x50, 0x02, 0x07, 0x00, 0x27, 'p', 'm', 0, 'v', 'b', 'a', 't', 0})));
    ASSERT_TRUE(item.has_value());
    EXPECT_EQ(item->id, 7);
    EXPECT_EQ(item->type, LogType::kFloat);
    EXPECT_EQ(item->group, "pm");
    EXPECT_EQ(item->name, "vbat");
    EXPECT_FALSE(ok(decode_toc_item(pkt({0x50, 0x02}))).has_value());  // id out of range
    EXPECT_EQ(bytes_of(toc_item_request(0x0102)),
              (std::vector<std::uint8_t>{0x50, 0x02, 0x02, 0x01}));
    EXPECT_EQ(err(decode_toc_item(pkt({0x50, 0x02, 7, 0, 0x07, 'p', 'm', 0, 'v'}))),
              Error::kBadName);
    EXPECT_EQ(err(decode_toc_item(pkt({0x50, 0x02, 7, 0, 0x07, 0xFF, 0xFE, 0, 'v', 0}))),
              Error::kBadName);  // not UTF-8
    EXPECT_EQ(err(decode_toc_item(pkt({0x50, 0x02, 7, 0, 0x07, 0, 'v', 0}))), Error::kBadName);
    EXPECT_EQ(err(decode_toc_item(pkt({0x50, 0x02, 7, 0, 0x09, 'a', 0, 'b', 0}))),
              Error::kBadValue);
    EXPECT_EQ(err(decode_toc_item(pkt({0x50, 0x02, 7, 0, 0x07, 'a', 0, 'b', 0, 1}))),
              Error::kTrailingBytes);
}

TEST(Log, ControlCommandsAndErrnoReplies) {
    const auto create = ok(create_block(
        1, {{LogType::kFloat, LogType::kFloat, 0x0010}, {LogType::kUint16, LogType::kUint16, 3}}));
    // cflib's fetch | stored << 4: 0x77 for a float, 0x22 for a uint16 (reference §3.3).
    EXPECT_EQ(bytes_of(create), (std::vector<std::uint8_t>{0x51, 6, 1, 0x77, 0x10, 0, 0x22, 3, 0}));
    EXPECT_EQ(bytes_of(ok(start_block(1, 100))), (std::vector<std::uint8_t>{0x51, 3, 1, 10}));
    EXPECT_EQ(err(start_block(1, 5)), Error::kBadValue);
    EXPECT_EQ(err(start_block(1, 2560)), Error::kBadValue);
    EXPECT_EQ(bytes_of(start_block_v2(2, 0x0102)), (std::vector<std::uint8_t>{0x51, 8, 2, 2, 1}));
    EXPECT_EQ(bytes_of(reset_log()), (std::vector<std::uint8_t>{0x51, 5}));
    // Seven floats are 28 bytes: beyond the 26 a block may carry.
    std::vector<LogVariable> seven(7, {LogType::kFloat, LogType::kFloat, 1});
    EXPECT_EQ(err(create_block(1, seven)), Error::kTooLong);
    EXPECT_EQ(err(append_block(1, {{LogType::kFloat, LogType::kFloat, 1}}, 24)), Error::kTooLong);
    const auto reply = ok(decode_control_reply(pkt({0x51, 6, 1, 17})));
    EXPECT_EQ(reply.command, LogCommand::kCreateBlockV2);
    EXPECT_EQ(reply.result, LogErrno::kExists);
    EXPECT_EQ(err(decode_control_reply(pkt({0x51, 6, 1, 3}))), Error::kBadValue);  // not an errno
    EXPECT_EQ(err(decode_control_reply(pkt({0x51, 0x42, 1, 0}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_control_reply(pkt({0x51, 6, 1}))), Error::kTooShort);
}

TEST(Log, DataWithEveryTypeAndThe24BitTimestamp) {
    const std::vector<LogType> layout{LogType::kUint8, LogType::kInt8,   LogType::kUint16,
                                      LogType::kInt16, LogType::kUint32, LogType::kInt32,
                                      LogType::kFloat, LogType::kFp16};
    const float f = 1.5f;
    const auto fb = std::bit_cast<std::uint32_t>(f);
    const Packet p = pkt({0x52,
                          9,
                          0x56,
                          0x34,
                          0x12,  // block 9, t = 0x123456 ms
                          200,
                          0xFE,  // 200, -2
                          0x34,
                          0x12,
                          0xFF,
                          0xFF,  // 0x1234, -1
                          0x78,
                          0x56,
                          0x34,
                          0x12,  // 0x12345678
                          0xFE,
                          0xFF,
                          0xFF,
                          0xFF,  // -2
                          static_cast<std::uint8_t>(fb),
                          static_cast<std::uint8_t>(fb >> 8),
                          static_cast<std::uint8_t>(fb >> 16),
                          static_cast<std::uint8_t>(fb >> 24),
                          0x00,
                          0xC0});  // FP16 -2
    EXPECT_EQ(ok(log_data_block(p)), 9);
    const auto d = ok(decode_log_data(p, layout));
    EXPECT_EQ(d.timestamp_ms, 0x123456u);
    EXPECT_EQ(d.values, (std::vector<double>{200, -2, 0x1234, -1, 0x12345678, -2, 1.5, -2}));
    EXPECT_EQ(err(decode_log_data(p, {LogType::kUint8})), Error::kTrailingBytes);
    const std::vector<LogType> too_many(layout.size() + 1, LogType::kFloat);
    EXPECT_EQ(err(decode_log_data(p, too_many)), Error::kTooShort);
    EXPECT_EQ(ok(encode_log_data(9, 0x123456, layout, d.values)), p);
}

TEST(Setpoints, ModernAndLegacyLayouts) {
    // velocityWorld (8): vx, vy, vz, yawrate as they are.
    const auto p8 =
        ok(encode_setpoint(FourFloatSetpoint{SetpointType::kVelocityWorld, {1, 2, 3, 4}}));
    EXPECT_EQ(p8.header(), 0x70);
    EXPECT_EQ(p8.payload().size(), 17u);
    EXPECT_EQ(p8.payload()[0], 8);
    // The legacy velocityWorld (1) carries -yawrate on the wire (reference §6.2).
    const auto p1 =
        ok(encode_setpoint(FourFloatSetpoint{SetpointType::kVelocityWorldLegacy, {1, 2, 3, 4}}));
    ByteReader r(p1.payload().subspan(13));
    EXPECT_EQ(r.f32(), -4.0f);
    const auto back = std::get<FourFloatSetpoint>(ok(decode_setpoint(p1)));
    EXPECT_EQ(back.v[3], 4.0f);
    // zDistance legacy: the rate is the third float.
    const auto p2 =
        ok(encode_setpoint(FourFloatSetpoint{SetpointType::kZDistanceLegacy, {5, 6, 7, 1}}));
    ByteReader r2(p2.payload().subspan(9));
    EXPECT_EQ(r2.f32(), -7.0f);
    EXPECT_EQ(bytes_of(ok(encode_setpoint(StopSetpoint{}))), (std::vector<std::uint8_t>{0x70, 0}));
    EXPECT_EQ(err(decode_setpoint(pkt({0x70, 12}))), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_setpoint(pkt({0x70, 7, 0, 0}))), Error::kTooShort);
    EXPECT_EQ(bytes_of(notify_setpoint_stop()), (std::vector<std::uint8_t>{0x71, 0, 0, 0, 0, 0}));
}

TEST(Setpoints, FullStateIs28BytesAndManualAndCppmRoundTrip) {
    FullStateSetpoint fs{
        {1000, -2000, 500}, {10, 20, 30}, {-1, -2, -3}, {0, 0, 0, 1}, {100, 200, -300}};
    const auto p = ok(encode_setpoint(fs));
    EXPECT_EQ(p.payload().size(), 29u);  // type + 28 (reference §6.2: the largest)
    const auto back = std::get<FullStateSetpoint>(ok(decode_setpoint(p)));
    EXPECT_EQ(back.pos_mm, fs.pos_mm);
    EXPECT_EQ(back.rate_mradps, fs.rate_mradps);
    const auto m = std::get<ManualSetpoint>(
        ok(decode_setpoint(ok(encode_setpoint(ManualSetpoint{1.5f, -2.5f, 30.0f, 40000, true})))));
    EXPECT_EQ(m.thrust, 40000);
    EXPECT_TRUE(m.rate_mode);
    CppmSetpoint c{1500, 1600, 1700, 1100, {1000, 2000}};
    const auto pc = ok(encode_setpoint(c));
    EXPECT_EQ(pc.payload().size(), 1u + 9u + 4u);  // size = 9 + 2n after the type
    EXPECT_EQ(std::get<CppmSetpoint>(ok(decode_setpoint(pc))).aux, c.aux);
    EXPECT_EQ(err(encode_setpoint(CppmSetpoint{0, 0, 0, 0, std::vector<std::uint16_t>(11, 0)})),
              Error::kTooLong);
}

TEST(Quaternion, CompressionOfIdentityAndRoundTrips) {
    EXPECT_EQ(compress_quaternion({0, 0, 0, 1}), 0xC0000000u);  // w largest, the rest 0
    // -q is the same rotation: the largest component comes back positive, the rest zero.
    const auto minus = decompress_quaternion(compress_quaternion({0, 0, 0, -1}));
    EXPECT_EQ(minus[3], 1.0f);
    EXPECT_EQ(std::abs(minus[0]) + std::abs(minus[1]) + std::abs(minus[2]), 0.0f);
    std::mt19937 rng(3);
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (int i = 0; i < 1000; ++i) {
        std::array<float, 4> q{n(rng), n(rng), n(rng), n(rng)};
        const float norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (auto& v : q) {
            v /= norm;
        }
        const auto d = decompress_quaternion(compress_quaternion(q));
        const float dot = q[0] * d[0] + q[1] * d[1] + q[2] * d[2] + q[3] * d[3];
        EXPECT_GT(std::abs(dot), 0.9995f);  // 9-bit magnitudes: about 0.1 degree
    }
}

TEST(Rpyt, FourteenBytes) {
    const auto p = encode_rpyt({1.0f, 2.0f, 3.0f, 40000});
    EXPECT_EQ(p.header(), 0x30);
    EXPECT_EQ(p.payload().size(), 14u);
    EXPECT_EQ(ok(decode_rpyt(p)).thrust, 40000);
}

Override sample_override() {
    core::StrategyConfig c;
    const auto plan = core::plan_emergency(core::FaultClass::kRunTest, c,
                                           core::StateSnapshot{{1, 0, 0}, 1.5, std::nullopt});
    return {513,
            core::Action::kDescent,
            WireReason::kRunTest,
            static_cast<std::uint16_t>(plan.levelout_timeout_ms),
            static_cast<std::uint16_t>(plan.descent_timeout_ms),
            plan.levelout,
            plan.descent};
}

// Codes from docs/protocol.md's override layout (byte 5).
TEST(App, FaultKindsGoAsTheReasonCodesOfTheProtocol) {
    EXPECT_EQ(static_cast<int>(wire_reason("run_test")), 0);
    EXPECT_EQ(static_cast<int>(wire_reason("scalar_freq")), 1);
    EXPECT_EQ(static_cast<int>(wire_reason("ow")), 2);
    EXPECT_EQ(static_cast<int>(wire_reason("user")), 3);
    EXPECT_EQ(static_cast<int>(wire_reason("unbalance")), 4);
    EXPECT_EQ(static_cast<int>(wire_reason("detector_lost")), 5);
    EXPECT_EQ(static_cast<int>(wire_reason("tumble")), 6);
    // Kinds the protocol has no code for, and names outside the vocabulary.
    EXPECT_EQ(static_cast<int>(wire_reason("station_lost")), 255);
    EXPECT_EQ(static_cast<int>(wire_reason("reboot")), 255);
    EXPECT_EQ(static_cast<int>(wire_reason("battery")), 255);
    EXPECT_EQ(wire_reason_kind(WireReason::kDetectorLost), "detector_lost");
    EXPECT_EQ(wire_reason_kind(WireReason::kTumble), "tumble");
    EXPECT_EQ(wire_reason_kind(WireReason::kOther), "other");
    EXPECT_EQ(wire_reason_kind(static_cast<WireReason>(9)), "other");
}

TEST(App, OverrideRoundTripsExactlyForAlgorithm4Plans) {
    const Override o = sample_override();
    const Packet p = ok(encode_override(o));
    EXPECT_EQ(p.header(), 0xD2);  // port 13, channel 2
    EXPECT_LE(p.payload().size(), Packet::kMaxPayload);
    const Override back = ok(decode_override(p));
    EXPECT_EQ(back.sequence, 513);
    EXPECT_EQ(back.action, core::Action::kDescent);
    EXPECT_EQ(back.levelout, o.levelout);
    EXPECT_EQ(back.descent, o.descent);  // raw 34000 travels as an integer, exactly
    EXPECT_EQ(back.levelout_timeout_ms, 800);
}

TEST(App, CorruptedVersionedAndOversizedMessagesAreRefused) {
    const Packet p = ok(encode_override(sample_override()));
    std::vector<std::uint8_t> wire = bytes_of(p);
    wire[5] ^= 0x01;
    EXPECT_EQ(err(decode_override(ok(Packet::parse(wire)))), Error::kBadCrc);
    wire = bytes_of(p);
    wire[1] = 0xC2;  // version 2
    EXPECT_EQ(err(decode_override(ok(Packet::parse(wire)))), Error::kUnknownVersion);
    Override wide = sample_override();
    for (const auto a :
         {core::Axis::kRoll, core::Axis::kPitch, core::Axis::kX, core::Axis::kY, core::Axis::kZ}) {
        wide.levelout.set(a, core::AxisMode::kVelocity, 0.0);
    }
    EXPECT_EQ(err(encode_override(wide)), Error::kTooLong);
    EXPECT_EQ(err(decode_override_ack(p)), Error::kUnknownCommand);
}

TEST(App, OverrideSetpointsRoundTripAndAreTheirOwnType) {
    core::Setpoints levelout;
    levelout.set(core::Axis::kX, core::AxisMode::kVelocity, 0.375);  // exact in half precision
    levelout.set(core::Axis::kY, core::AxisMode::kVelocity, -1.25);
    levelout.set(core::Axis::kZ, core::AxisMode::kVelocity, 0.0);
    core::Setpoints descent = levelout;
    descent.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.5);
    const Packet p = ok(encode_override_setpoints({513, levelout, descent}));
    EXPECT_EQ(p.header(), 0xD2);
    // magic+version, type 4, sequence, then 2 x (mask, modes, 3 halves), CRC
    EXPECT_EQ(p.payload().size(), 1u + 1u + 2u + 2u * (2u + 6u) + 1u);
    EXPECT_EQ(p.payload()[1], 4);
    const OverrideSetpoints back = ok(decode_override_setpoints(p));
    EXPECT_EQ(back.sequence, 513);
    EXPECT_EQ(back.levelout, levelout);
    EXPECT_EQ(back.descent, descent);
    // Neither decoder takes the other's message.
    EXPECT_EQ(err(decode_override(p)), Error::kUnknownCommand);
    EXPECT_EQ(err(decode_override_setpoints(ok(encode_override(sample_override())))),
              Error::kUnknownCommand);
    std::vector<std::uint8_t> wire = bytes_of(p);
    wire[4] ^= 0x01;
    EXPECT_EQ(err(decode_override_setpoints(ok(Packet::parse(wire)))), Error::kBadCrc);
}

TEST(App, AckRoundTrip) {
    const auto a = ok(decode_override_ack(encode_override_ack({7, AckStatus::kDelivered, 12})));
    EXPECT_EQ(a.sequence, 7);
    EXPECT_EQ(a.supervisor_state, 12);
}

TEST(App, FourHundredUpdatesPerSecondFitInAHundredPackets) {
    std::vector<InnovationSample> s;
    for (int i = 0; i < 400; ++i) {  // one second of sweeps every 2.5 ms
        s.push_back({WireChannel::kSweep, static_cast<std::uint8_t>(i % 4),
                     static_cast<std::uint8_t>((i / 8) % 2), true,
                     static_cast<std::uint32_t>(1000 + i * 5 / 2),
                     0.25f * static_cast<float>(i % 13)});
    }
    const auto batches = batch_innovations(s);
    EXPECT_LE(batches.size(), 100u);
    EXPECT_EQ(batches.size(), 80u);  // 5 per packet
    std::size_t k = 0;
    for (const auto& b : batches) {
        const auto back = ok(decode_innovations(ok(encode_innovations(b))));
        for (const auto& x : back.samples) {
            EXPECT_EQ(x.t_ms, s[k].t_ms);
            EXPECT_EQ(x.sensor, s[k].sensor);
            EXPECT_EQ(x.basestation, s[k].basestation);
            EXPECT_NEAR(x.nis, s[k].nis, 1e-3 * (1.0 + s[k].nis));  // FP16
            ++k;
        }
    }
    EXPECT_EQ(k, s.size());
}

// A deterministic stand-in for the fuzzer: random bytes through every decoder never read out
// of bounds (run under ASan by deploy/test.sh --sanitize) and never throw.
TEST(Robustness, RandomBytesThroughEveryDecoder) {
    std::mt19937 rng(99);
    std::uniform_int_distribution<int> len(0, 31);
    std::uniform_int_distribution<int> byte(0, 255);
    const std::vector<LogType> layout{LogType::kFloat, LogType::kFp16, LogType::kUint8};
    std::size_t decoded = 0;
    for (int i = 0; i < 200000; ++i) {
        std::vector<std::uint8_t> b(static_cast<std::size_t>(len(rng)));
        for (auto& x : b) {
            x = static_cast<std::uint8_t>(byte(rng));
        }
        if (i % 3 == 0 && !b.empty()) {
            b[0] = static_cast<std::uint8_t>((b[0] & 0x0F) | 0x50);  // aim at the log port
        } else if (i % 3 == 1 && b.size() > 1) {
            b[0] = 0xD2;  // and at cfguard's app channel
            b[1] = 0xC1;
        }
        const auto p = Packet::parse(b);
        if (!std::holds_alternative<Packet>(p)) {
            continue;
        }
        const Packet& q = std::get<Packet>(p);
        decoded += std::holds_alternative<TocInfo>(decode_toc_info(q)) ? 1 : 0;
        decoded += std::holds_alternative<std::optional<TocItem>>(decode_toc_item(q)) ? 1 : 0;
        decoded += std::holds_alternative<ControlReply>(decode_control_reply(q)) ? 1 : 0;
        decoded += std::holds_alternative<LogData>(decode_log_data(q, layout)) ? 1 : 0;
        decoded += std::holds_alternative<Setpoint>(decode_setpoint(q)) ? 1 : 0;
        decoded += std::holds_alternative<RpytSetpoint>(decode_rpyt(q)) ? 1 : 0;
        decoded += std::holds_alternative<Override>(decode_override(q)) ? 1 : 0;
        decoded += std::holds_alternative<OverrideAck>(decode_override_ack(q)) ? 1 : 0;
        decoded += std::holds_alternative<OverrideSetpoints>(decode_override_setpoints(q)) ? 1 : 0;
        decoded += std::holds_alternative<InnovationBatch>(decode_innovations(q)) ? 1 : 0;
    }
    EXPECT_GT(decoded, 0u);  // some random packets are valid: the decoders are exercised
}

}  // namespace
}  // namespace cfguard::gateway::crtp
