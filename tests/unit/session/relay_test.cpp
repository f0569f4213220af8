// SPDX-License-Identifier: Apache-2.0
// The relay's routing, block id remapping, budget and hold-back, with every expected byte
// written out from the reference's layouts (docs/protocol.md, reference §3-§6).
#include "cfguard/session/relay.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace cfguard::gateway::session {
namespace {

using crtp::Packet;
using Clock = Relay::Clock;

Packet pk(std::uint8_t header, std::vector<std::uint8_t> payload) {
    payload.insert(payload.begin(), header);
    return std::get<Packet>(Packet::parse(payload));
}

std::vector<std::uint8_t> bytes(const Packet& p) {
    std::array<std::uint8_t, 31> raw{};
    const auto n = p.serialize(raw);
    return {raw.begin(), raw.begin() + static_cast<std::ptrdiff_t>(n)};
}

std::string console_text(const std::vector<Packet>& ps) {
    std::string s;
    for (const auto& p : ps) {
        if (p.port() == 0) {
            s.append(p.payload().begin(), p.payload().end());
        }
    }
    return s;
}

RelayVehicle vehicle() {
    RelayVehicle v;
    v.log_toc.crc = 0xA1B2C3D4;
    v.log_toc.max_blocks = 16;
    v.log_toc.max_ops = 128;
    v.log_toc.entries = {
        {0, 7, "stateEstimate", "x"}, {1, 7, "stateEstimate", "z"}, {2, 2, "pm", "vbatMV"}};
    v.param_toc.crc = 0x01020304;
    v.param_toc.entries = {{0, 0x08, "deck", "bcLighthouse4"}, {1, 0x46, "pm", "lowVoltage"}};
    v.gateway_blocks = {1, 2, 3, 4};
    v.gateway_pps = 702.0;  // state and attitude at 100 Hz, imu at 500 Hz, decks at 2 Hz
    v.budget_pps = 1000.0;
    return v;
}

struct RelayTest : ::testing::Test {
    Relay relay{"cf1"};
    Clock::time_point now = Clock::time_point(std::chrono::seconds(100));
    Relay::Out out;

    void SetUp() override { relay.attach(vehicle(), out); }
    Relay::Out send(const Packet& p) {
        Relay::Out o;
        relay.from_client(p, now, o);
        return o;
    }
};

TEST_F(RelayTest, TheLogTocIsAnsweredFromTheGatewaysCopyByteForByte) {
    // cflib's header bits are 11: 0x5C is port 5 channel 0.
    auto o = send(pk(0x5C, {0x03}));
    ASSERT_TRUE(o.to_vehicle.empty());
    ASSERT_EQ(o.to_client.size(), 1u);
    EXPECT_EQ(bytes(o.to_client[0]),
              (std::vector<std::uint8_t>{0x50, 0x03, 0x03, 0x00, 0xD4, 0xC3, 0xB2, 0xA1, 16, 128}));
    o = send(pk(0x5C, {0x02, 0x01, 0x00}));
    ASSERT_EQ(o.to_client.size(), 1u);
    std::vector<std::uint8_t> item{0x50, 0x02, 0x01, 0x00, 0x07};
    for (const char c : std::string("stateEstimate")) {
        item.push_back(static_cast<std::uint8_t>(c));
    }
    item.push_back(0);
    item.push_back('z');
    item.push_back(0);
    EXPECT_EQ(bytes(o.to_client[0]), item);
    o = send(pk(0x5C, {0x02, 0x03, 0x00}));  // beyond the TOC: [0x02] alone
    EXPECT_EQ(bytes(o.to_client.at(0)), (std::vector<std::uint8_t>{0x50, 0x02}));
    EXPECT_EQ(relay.stats().answered, 3u);
    EXPECT_EQ(relay.stats().to_vehicle, 0u);
}

TEST_F(RelayTest, TheParamTocIsAnsweredFromTheGatewaysCopyAndReadsGoToTheVehicle) {
    auto o = send(pk(0x2C, {0x03}));
    EXPECT_EQ(bytes(o.to_client.at(0)),
              (std::vector<std::uint8_t>{0x20, 0x03, 0x02, 0x00, 0x04, 0x03, 0x02, 0x01}));
    o = send(pk(0x2C, {0x02, 0x01, 0x00}));
    const std::vector<std::uint8_t> item{0x20, 0x02, 0x01, 0x00, 0x46, 'p', 'm', 0,   'l', 'o',
                                         'w',  'V',  'o',  'l',  't',  'a', 'g', 'e', 0};
    EXPECT_EQ(bytes(o.to_client.at(0)), item);
    const Packet read = pk(0x2D, {0x01, 0x00});
    o = send(read);
    ASSERT_EQ(o.to_vehicle.size(), 1u);
    EXPECT_EQ(o.to_vehicle[0], read);
}

TEST_F(RelayTest, AClientsBlockGetsAnIdTheGatewayDoesNotUseBothWays) {
    // CREATE_BLOCK_V2 client block 1: stateEstimate.z as float.
    auto o = send(pk(0x5D, {0x06, 0x01, 0x77, 0x01, 0x00}));
    ASSERT_EQ(o.to_vehicle.size(), 1u);
    EXPECT_EQ(bytes(o.to_vehicle[0]), (std::vector<std::uint8_t>{0x5D, 0x06, 255, 0x77, 0x01, 0}));
    // The vehicle's reply and its data come back under the client's id.
    Relay::Out back;
    EXPECT_TRUE(relay.claim(pk(0x51, {0x06, 255, 0x00}), back));
    EXPECT_EQ(bytes(back.to_client.at(0)), (std::vector<std::uint8_t>{0x51, 0x06, 0x01, 0x00}));
    back = {};
    EXPECT_TRUE(relay.claim(pk(0x52, {255, 0x10, 0x20, 0x00, 0x00, 0x00, 0x00, 0x3F}), back));
    EXPECT_EQ(bytes(back.to_client.at(0)),
              (std::vector<std::uint8_t>{0x52, 0x01, 0x10, 0x20, 0x00, 0x00, 0x00, 0x00, 0x3F}));
    // The gateway's own block 1 stays the gateway's.
    back = {};
    EXPECT_FALSE(relay.claim(pk(0x52, {0x01, 0x10, 0x20, 0x00, 0x00}), back));
    EXPECT_TRUE(back.to_client.empty());
    // A second client block takes the next free id down.
    o = send(pk(0x5D, {0x06, 0x02, 0x77, 0x00, 0x00}));
    EXPECT_EQ(o.to_vehicle.at(0).payload()[1], 254);
}

TEST_F(RelayTest, AClientResetDeletesOnlyTheClientsBlocks) {
    send(pk(0x5D, {0x06, 0x01, 0x77, 0x01, 0x00}));
    send(pk(0x5D, {0x06, 0x02, 0x77, 0x00, 0x00}));
    auto o = send(pk(0x5D, {0x05}));
    // Two deletes (255, 254) to the vehicle, never a reset; the client's reset answered here.
    ASSERT_EQ(o.to_vehicle.size(), 2u);
    EXPECT_EQ(bytes(o.to_vehicle[0]), (std::vector<std::uint8_t>{0x51, 0x02, 255}));
    EXPECT_EQ(bytes(o.to_vehicle[1]), (std::vector<std::uint8_t>{0x51, 0x02, 254}));
    EXPECT_EQ(bytes(o.to_client.at(0)), (std::vector<std::uint8_t>{0x51, 0x05, 0x00, 0x00}));
    // Late samples and the deletes' acks are nobody's: kept from both.
    Relay::Out back;
    EXPECT_TRUE(relay.claim(pk(0x52, {255, 0, 0, 0}), back));
    EXPECT_TRUE(relay.claim(pk(0x51, {0x02, 255, 0x00}), back));
    EXPECT_TRUE(back.to_client.empty());
    EXPECT_EQ(relay.client_blocks(), 0u);
}

TEST_F(RelayTest, AStartBeyondTheRadioBudgetIsRefusedWithEnomem) {
    // 702 packets/s are the gateway's; 100 Hz blocks cost 100 each: two fit, a third does not.
    for (std::uint8_t id = 1; id <= 3; ++id) {
        send(pk(0x5D, {0x06, id, 0x77, 0x01, 0x00}));
    }
    EXPECT_EQ(send(pk(0x5D, {0x03, 0x01, 1})).to_vehicle.size(), 1u);      // 10 ms
    EXPECT_EQ(send(pk(0x5D, {0x08, 0x02, 10, 0})).to_vehicle.size(), 1u);  // v2, 10 ms
    const auto o = send(pk(0x5D, {0x03, 0x03, 1}));
    EXPECT_TRUE(o.to_vehicle.empty());
    EXPECT_EQ(bytes(o.to_client.at(0)), (std::vector<std::uint8_t>{0x51, 0x03, 0x03, 12}));
    EXPECT_EQ(relay.stats().refused_blocks, 1u);
    EXPECT_DOUBLE_EQ(relay.client_pps(), 200.0);
    // A slower start fits: 10 Hz.
    EXPECT_EQ(send(pk(0x5D, {0x03, 0x03, 10})).to_vehicle.size(), 1u);
    // Restarting a running block replaces its cost rather than adding to it.
    EXPECT_EQ(send(pk(0x5D, {0x03, 0x01, 1})).to_vehicle.size(), 1u);
    EXPECT_DOUBLE_EQ(relay.client_pps(), 210.0);
}

TEST_F(RelayTest, CommandsToAnUnknownBlockAreAnsweredEnoent) {
    const auto o = send(pk(0x5D, {0x03, 0x09, 10}));
    EXPECT_TRUE(o.to_vehicle.empty());
    EXPECT_EQ(bytes(o.to_client.at(0)), (std::vector<std::uint8_t>{0x51, 0x03, 0x09, 2}));
}

TEST_F(RelayTest, AnOverrideHoldsCommandsBackAndLetsEmergencyStopsThrough) {
    Relay::Out o;
    send(pk(0xFC, {0x00, 1, 2, 3, 4, 5, 6, 7, 8}));  // the client's echo: it is attached
    relay.hold("descent", o);
    EXPECT_NE(console_text(o.to_client).find("cf1 is under a descent override"), std::string::npos);
    const Packet takeoff = pk(0x8C, {0x07, 0x00, 0, 0, 0, 0x3F, 0, 0, 0, 0, 0, 0, 0, 0, 0x40});
    EXPECT_TRUE(send(takeoff).to_vehicle.empty());
    EXPECT_TRUE(send(pk(0x3C, std::vector<std::uint8_t>(14, 0))).to_vehicle.empty());
    EXPECT_TRUE(send(pk(0x7C, {0x0A, 0, 0, 0, 0})).to_vehicle.empty());
    EXPECT_TRUE(send(pk(0x9D, {0x01, 0x01})).to_vehicle.empty());  // arm waits too
    EXPECT_EQ(relay.stats().held, 4u);
    // Both emergency stops pass: localization (protocol < 12) and supervisor.
    EXPECT_EQ(send(pk(0x6D, {0x03})).to_vehicle.size(), 1u);
    EXPECT_EQ(send(pk(0x9D, {0x03})).to_vehicle.size(), 1u);
    // Told once, not per packet.
    o = {};
    relay.hold("descent", o);
    EXPECT_TRUE(o.to_client.empty());
    relay.release(o);
    EXPECT_NE(console_text(o.to_client).find("override ended"), std::string::npos);
    // What was held is gone; the next command goes through.
    EXPECT_EQ(send(takeoff).to_vehicle.size(), 1u);
}

TEST_F(RelayTest, TheClientsEchoesComeBackToItAndTheGatewaysPingsDoNot) {
    const Packet echo = pk(0xFC, {0x00, 9, 9, 9, 9, 9, 9, 9, 9});
    EXPECT_EQ(send(echo).to_vehicle.size(), 1u);
    Relay::Out back;
    EXPECT_TRUE(relay.claim(pk(0xF0, {0x00, 9, 9, 9, 9, 9, 9, 9, 9}), back));
    EXPECT_EQ(back.to_client.size(), 1u);
    EXPECT_FALSE(relay.claim(pk(0xF0, {0x00, 1, 1, 1, 1, 1, 1, 1, 1}), back));
    EXPECT_FALSE(relay.claim(pk(0xF0, {0x00, 9, 9, 9, 9, 9, 9, 9, 9}), back));  // once
}

TEST_F(RelayTest, OnlyTheGatewaySendsCfguardMessagesAndLogData) {
    EXPECT_TRUE(send(pk(0xDE, {0xC1, 0x01, 0x00})).to_vehicle.empty());
    EXPECT_TRUE(send(pk(0x5E, {0x01, 0, 0, 0})).to_vehicle.empty());
    EXPECT_EQ(relay.stats().refused, 2u);
    EXPECT_EQ(send(pk(0xDE, {0x42, 0x01})).to_vehicle.size(), 1u);  // a user's app message
}

TEST_F(RelayTest, WhileTheVehicleIsAwayOnlyTheScanProbeIsAnswered) {
    relay.detach();
    auto o = send(pk(0xFF, {}));
    EXPECT_EQ(o.to_client.size(), 1u);
    o = send(pk(0x2D, {0x01, 0x00}));
    EXPECT_TRUE(o.to_vehicle.empty());
    EXPECT_EQ(relay.stats().not_connected, 1u);
    Relay::Out back;
    EXPECT_FALSE(relay.claim(pk(0x52, {255, 0, 0, 0}), back));
}

TEST_F(RelayTest, AfterAReconnectTheClientsBlocksAreMadeAgainAndTheirRepliesKept) {
    send(pk(0x5D, {0x06, 0x01, 0x77, 0x01, 0x00}));
    send(pk(0x5D, {0x07, 0x01, 0x22, 0x02, 0x00}));
    send(pk(0x5D, {0x03, 0x01, 10}));
    relay.detach();
    RelayVehicle again = vehicle();
    again.gateway_blocks = {1, 2, 3, 4, 255};  // 255 is the gateway's now
    Relay::Out o;
    relay.attach(again, o);
    ASSERT_EQ(o.to_vehicle.size(), 3u);
    EXPECT_EQ(bytes(o.to_vehicle[0]), (std::vector<std::uint8_t>{0x5D, 0x06, 254, 0x77, 1, 0}));
    EXPECT_EQ(bytes(o.to_vehicle[1]), (std::vector<std::uint8_t>{0x5D, 0x07, 254, 0x22, 2, 0}));
    EXPECT_EQ(bytes(o.to_vehicle[2]), (std::vector<std::uint8_t>{0x5D, 0x03, 254, 10}));
    Relay::Out back;
    for (const std::uint8_t cmd : {std::uint8_t{0x06}, std::uint8_t{0x07}, std::uint8_t{0x03}}) {
        EXPECT_TRUE(relay.claim(pk(0x51, {cmd, 254, 0}), back));
    }
    EXPECT_TRUE(back.to_client.empty());
    EXPECT_TRUE(relay.claim(pk(0x52, {254, 0, 0, 0}), back));
    EXPECT_EQ(back.to_client.at(0).payload()[0], 1);
    EXPECT_EQ(relay.stats().blocks_recreated, 1u);
}

TEST_F(RelayTest, AReconnectToAnotherLogTocDropsTheClientsBlocksAndSaysSo) {
    send(pk(0x5D, {0x06, 0x01, 0x77, 0x01, 0x00}));
    relay.detach();
    RelayVehicle other = vehicle();
    other.log_toc.crc = 0x55555555;
    Relay::Out o;
    relay.attach(other, o);
    EXPECT_TRUE(o.to_vehicle.empty());
    EXPECT_NE(console_text(o.to_client).find("another log TOC"), std::string::npos);
    EXPECT_EQ(relay.client_blocks(), 0u);
}

TEST_F(RelayTest, AClientCountsAsAttachedForTwoSecondsAfterItsLastPacket) {
    EXPECT_FALSE(relay.client_attached(now));
    send(pk(0xFC, {0x00, 1, 2, 3, 4, 5, 6, 7, 8}));
    EXPECT_TRUE(relay.client_attached(now + std::chrono::milliseconds(1999)));
    EXPECT_FALSE(relay.client_attached(now + std::chrono::milliseconds(2000)));
    // What the gateway does not use reaches only an attached client.
    Relay::Out back;
    relay.forward(pk(0x00, {'h', 'i'}), now + std::chrono::milliseconds(10), back);
    EXPECT_EQ(back.to_client.size(), 1u);
    relay.forward(pk(0x00, {'h', 'i'}), now + std::chrono::seconds(3), back);
    EXPECT_EQ(back.to_client.size(), 1u);
}

}  // namespace
}  // namespace cfguard::gateway::session
