// SPDX-License-Identifier: Apache-2.0
// The Crazyradio driver against a dongle and Crazyflie radios that behave as their firmware
// does (fake_radio.hpp: crazyradio-firmware main.c, crazyflie2-nrf-firmware esb.c), with the
// official client's driver (cflib crazyradio.py, radiodriver.py) as the reference for what the
// driver itself must do.
#include "cfguard/link/crazyradio.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "fake_radio.hpp"

namespace cfguard::gateway::link {
namespace {

using namespace std::chrono_literals;
using fake::Attempt;
using fake::Bytes;
using Safelink = LinkUri::Safelink;

constexpr std::uint64_t kDefaultAddress = 0xE7E7E7E7E7ull;

std::unique_ptr<Crazyradio> radio_on(const std::shared_ptr<fake::Air>& air) {
    return std::make_unique<Crazyradio>(std::make_unique<fake::Dongle>(air));
}

crtp::Packet packet(std::uint8_t port, std::uint8_t channel, std::vector<std::uint8_t> payload) {
    return std::get<crtp::Packet>(
        crtp::Packet::make(static_cast<crtp::Port>(port), channel, payload));
}
crtp::Packet numbered(std::uint8_t port, std::uint8_t n) {
    return packet(port, 1, {n, static_cast<std::uint8_t>(n + 1)});
}

Bytes bytes_of(const crtp::Packet& p) {
    std::array<std::uint8_t, 31> b{};
    const std::size_t n = p.serialize(b);
    return Bytes(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n));
}

template <typename F>
bool eventually(F done) {
    for (int i = 0; i < 600; ++i) {
        if (done()) {
            return true;
        }
        std::this_thread::sleep_for(5ms);
    }
    return done();
}

std::unique_ptr<RadioLink> start(const std::shared_ptr<fake::Air>& air, Safelink safelink,
                                 RadioLinkOptions o = {}) {
    auto started = RadioLink::start(radio_on(air), safelink, o);
    if (auto* e = std::get_if<std::string>(&started)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<RadioLink>>(started));
}

/// Queues the vehicle's packets for the host once the link has polled after its handshake: the
/// nRF drops the head of its queue at the first packet after a handshake (esb.c setupTx takes
/// the service packet's turn as a sent queue entry), so packets queued before it lose one.
void vehicle_sends(const std::shared_ptr<fake::Air>& air, const RadioLink& link,
                   const std::vector<Bytes>& packets, std::uint64_t a = kDefaultAddress) {
    ASSERT_TRUE(eventually([&] { return link.radio_stats().exchanges > 0; }));
    const std::lock_guard lock(air->m);
    for (const auto& p : packets) {
        air->v(a).txq.push_back(p);
    }
}

/// Holds the air and returns once the link's thread waits in an exchange (a null poll, since
/// nothing is queued yet): what the test queues next is all still waiting when it lets go.
void hold_air(const std::shared_ptr<fake::Air>& air) {
    {
        const std::lock_guard lock(air->m);
        air->flowing = false;
    }
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->held > 0;
    }));
}

std::size_t delivered(const std::shared_ptr<fake::Air>& air, std::uint64_t a = kDefaultAddress) {
    const std::lock_guard lock(air->m);
    return air->v(a).delivered().size();
}

TEST(Crazyradio, ConfiguresAsCflibThenAsTheUri) {
    auto air = std::make_shared<fake::Air>();
    air->cont_carrier = true;  // left so by another tool
    auto radio = radio_on(air);
    LinkUri uri;
    uri.scheme = LinkUri::Scheme::kRadio;
    uri.channel = 80;
    uri.rate = LinkUri::DataRate::k250K;
    uri.address = 0xE7E7E7E701ull;
    ASSERT_FALSE(radio->configure(uri));
    const Bytes e7(5, 0xE7);
    // cflib crazyradio.py __init__ for a 0.4+ dongle, then the URI.
    const std::vector<std::tuple<std::uint8_t, std::uint16_t, Bytes>> expected{
        {0x03, 2, {}},     // 2M
        {0x01, 2, {}},     // channel 2
        {0x20, 0, {}},     // continuous carrier off
        {0x02, 0, e7},     // address E7E7E7E7E7, most significant byte first
        {0x04, 3, {}},     // 0 dBm
        {0x06, 3, {}},     // ARC 3
        {0x05, 0xA0, {}},  // ARD 0x80 | 32 bytes
        {0x10, 1, {}},     // ACK on
        {0x01, 80, {}},    // then the URI: channel 80,
        {0x03, 0, {}},     // 250K,
        {0x02, 0, {0xE7, 0xE7, 0xE7, 0xE7, 0x01}},
    };
    EXPECT_EQ(air->controls, expected);
    EXPECT_FALSE(air->cont_carrier);
}

TEST(Crazyradio, AnOldDongleGetsWhatItsFirmwareHasAndOneTooOldIsRefused) {
    EXPECT_DOUBLE_EQ(dongle_version(0x0053), 0.53);
    EXPECT_DOUBLE_EQ(dongle_version(0x0004), 0.4);
    EXPECT_DOUBLE_EQ(dongle_version(0x0100), 1.0);
    auto air = std::make_shared<fake::Air>();
    air->bcd_device = 0x0003;  // 0.3: no continuous carrier, power, ARC, ARD or ACK requests
    LinkUri uri;
    uri.channel = 80;
    ASSERT_FALSE(radio_on(air)->configure(uri));
    ASSERT_GE(air->controls.size(), 2u);
    EXPECT_EQ(std::get<0>(air->controls[0]), 0x03);
    EXPECT_EQ(std::get<0>(air->controls[1]), 0x01);
    EXPECT_EQ(std::get<0>(air->controls[2]), 0x01) << "then the URI's channel";
    air->bcd_device = 0x0002;
    const auto e = radio_on(air)->configure(uri);
    ASSERT_TRUE(e);
    EXPECT_NE(e->find("0.3 or later"), std::string::npos) << *e;
}

TEST(Crazyradio, ALostPacketHasStatusZeroAndCountsEveryRetry) {
    auto air = std::make_shared<fake::Air>();
    air->v().txq.push_back({0x52, 9, 8});
    auto radio = radio_on(air);
    const Bytes p{0xFF};
    // Acked at the third attempt: 2 retries in the status byte, the nRF's packet with it.
    air->script = {Attempt::kUplinkLost, Attempt::kUplinkLost, Attempt::kOk};
    const auto ack = std::get<RadioAck>(radio->exchange(p));
    EXPECT_TRUE(ack.acked);
    EXPECT_EQ(ack.retries, 2);
    EXPECT_EQ(ack.payload, (Bytes{0x52, 9, 8}));
    // All four attempts lost: status 0x00, which says nothing of retries: ARC, as cflib.
    air->script.assign(4, Attempt::kUplinkLost);
    const auto lost = std::get<RadioAck>(radio->exchange(p));
    EXPECT_FALSE(lost.acked);
    EXPECT_EQ(lost.retries, 3);
    EXPECT_TRUE(lost.payload.empty());
    EXPECT_TRUE(std::holds_alternative<std::string>(radio->exchange(Bytes(33, 0))));
}

TEST(RadioLink, WithoutSafelinkItSendsCflibsLinkBitsAndPolls) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kOff);
    ASSERT_TRUE(link);
    EXPECT_FALSE(link->radio_stats().safelink);
    vehicle_sends(air, *link,
                  {bytes_of(numbered(5, 0)), bytes_of(numbered(5, 1)), bytes_of(numbered(5, 2))});
    for (std::uint8_t i = 10; i < 13; ++i) {
        ASSERT_TRUE(link->send(numbered(2, i)));
    }
    for (std::uint8_t i = 0; i < 3; ++i) {
        const auto p = link->receive(2s);
        ASSERT_TRUE(p);
        EXPECT_EQ(*p, numbered(5, i));
    }
    ASSERT_TRUE(eventually([&] { return delivered(air) == 3; }));
    const std::lock_guard lock(air->m);
    const auto& raw = air->v().to_stm;
    bool nulls = false;
    std::vector<Bytes> data;
    for (const auto& r : raw) {
        if ((r[0] & 0xF3) == 0xF3) {
            nulls = true;
        } else {
            EXPECT_EQ(r[0] & 0x0C, 0x0C) << "cflib sets the link bits to 11";
            data.push_back(r);
        }
    }
    EXPECT_TRUE(nulls) << "nothing to send: null packets keep the air busy";
    ASSERT_EQ(data.size(), 3u);
    EXPECT_EQ(data[0][0] & 0xF3, 0x21);
}

TEST(RadioLink, TheVehiclesNullAckIsTrafficSoTheLinkNeverIdlesBehindIt) {
    // cflib counts any ACK payload as traffic, and a Crazyflie always acks with at least
    // 0xF3: while one answers, the link polls without the 10 ms idle wait, and a reply to a
    // request is picked up at the next exchange.
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    ASSERT_TRUE(eventually([&] { return link->radio_stats().exchanges > 300; }));
    EXPECT_EQ(link->radio_stats().idle_waits, 0u);
    EXPECT_DOUBLE_EQ(link->radio_stats().quality, 1.0);
}

TEST(RadioLink, NobodyThereIsLostPacketsAndTheLinkFailsAfterAHundred) {
    auto air = std::make_shared<fake::Air>();
    air->vehicles.clear();
    auto link = start(air, Safelink::kAuto);  // no answer to the handshake: on without it
    ASSERT_TRUE(link);
    ASSERT_TRUE(eventually([&] { return link->radio_stats().failed; }));
    const auto s = link->radio_stats();
    EXPECT_EQ(s.lost, 100u);
    EXPECT_NE(s.failure.find("too many packets lost"), std::string::npos);
    // cfclient's quality of nothing but lost packets: (10 - ARC) / 10.
    EXPECT_NEAR(s.quality, 0.7, 1e-12);
    EXPECT_FALSE(link->send(numbered(2, 1)));
    EXPECT_EQ(link->stats().send_errors, 1u);
    EXPECT_FALSE(link->receive(10ms));
}

TEST(RadioLink, LinkQualityIsCfclientsTenLessTheRetries) {
    auto air = std::make_shared<fake::Air>();
    air->lose_first_attempts = 1;  // every exchange acked at its second attempt
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    ASSERT_TRUE(eventually([&] { return link->radio_stats().exchanges > 150; }));
    EXPECT_NEAR(link->radio_stats().quality, 0.9, 1e-12);
    EXPECT_NEAR(link->quality().value_or(0.0), 0.9, 1e-12) << "what the gateway publishes";
    const auto counted = link->air_stats();
    ASSERT_TRUE(counted);
    EXPECT_GE(counted->retries, counted->exchanges - 1) << "one retry per exchange";
    EXPECT_EQ(counted->lost, 0u);
}

TEST(RadioLink, SafelinkIsTriedAndUsedWhereTheVehicleAnswersIt) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    EXPECT_TRUE(link->radio_stats().safelink);
    const std::lock_guard lock(air->m);
    EXPECT_TRUE(air->v().has_safelink);
}

TEST(RadioLink, AVehicleWithoutSafelinkIsFlownWithoutItUnlessItWasRequired) {
    auto air = std::make_shared<fake::Air>();
    air->v().speaks_safelink = false;
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    EXPECT_FALSE(link->radio_stats().safelink);
    ASSERT_TRUE(link->send(numbered(2, 1)));
    EXPECT_TRUE(eventually([&] { return delivered(air) == 1; }));
    auto required = RadioLink::start(radio_on(air), Safelink::kOn);
    ASSERT_TRUE(std::holds_alternative<std::string>(required));
    EXPECT_NE(std::get<std::string>(required).find("safelink"), std::string::npos);
}

// 200 packets each way across 20 % lost ACKs; what each side got.
struct Transfer {
    std::vector<Bytes> up;           // what reached the STM32
    std::vector<crtp::Packet> down;  // what the link delivered
    RadioStats stats;
    int resent_uplinks_dropped = 0;  // by the nRF: the same packet again after a lost ACK
};
Transfer transfer_with_lost_acks(Safelink safelink) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, safelink);
    std::vector<Bytes> down;
    for (int i = 0; i < 200; ++i) {
        down.push_back(bytes_of(numbered(5, static_cast<std::uint8_t>(i))));
    }
    {
        // Before the downlinks are queued: the link's thread drains them as soon as they are.
        const std::lock_guard lock(air->m);
        air->random_ack_loss = 0.2;
    }
    vehicle_sends(air, *link, down);
    for (int i = 0; i < 200; ++i) {
        link->send(numbered(2, static_cast<std::uint8_t>(i)));
    }
    Transfer t;
    // Until both queues have run dry and the link has been polling for a while.
    eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().txq.empty() && air->exchanges > 1500;
    });
    while (auto p = link->receive(20ms)) {
        t.down.push_back(*p);
    }
    const std::lock_guard lock(air->m);
    t.up = air->v().delivered();
    t.stats = link->radio_stats();
    t.resent_uplinks_dropped = air->v().duplicates_dropped;
    return t;
}

TEST(RadioLink, WithSafelinkTwentyPercentLostAcksLoseDuplicateAndReorderNothing) {
    const Transfer t = transfer_with_lost_acks(Safelink::kAuto);
    ASSERT_TRUE(t.stats.safelink);
    ASSERT_EQ(t.up.size(), 200u);
    ASSERT_EQ(t.down.size(), 200u);
    for (int i = 0; i < 200; ++i) {
        EXPECT_EQ(t.up[static_cast<std::size_t>(i)],
                  bytes_of(numbered(2, static_cast<std::uint8_t>(i))));
        EXPECT_EQ(t.down[static_cast<std::size_t>(i)], numbered(5, static_cast<std::uint8_t>(i)));
    }
    EXPECT_GT(t.resent_uplinks_dropped, 0) << "lost ACKs made the dongle send packets again";
}

TEST(RadioLink, WithoutSafelinkLostAcksDuplicateUplinksAndLoseDownlinks) {
    // What the firmware does without safelink: a retransmission after a lost ACK is a new
    // packet to the nRF (passed on again), and the ACK's payload is gone (its queue moved on).
    const Transfer t = transfer_with_lost_acks(Safelink::kOff);
    ASSERT_FALSE(t.stats.safelink);
    std::printf(
        "without safelink, 20 %% lost ACKs: %zu of 200 uplinks delivered (duplicates "
        "included), %zu of 200 downlinks received\n",
        t.up.size(), t.down.size());
    EXPECT_GT(t.up.size(), 200u);
    EXPECT_LT(t.down.size(), 200u);
}

TEST(RadioLink, SafelinkLeftOnByAnotherProgramIsTurnedOffWhenNotWanted) {
    // cfclient turned safelink on since the vehicle powered up; the nRF keeps it. Without
    // FF 05 00 it would drop every other packet of a link that does not toggle the bits.
    auto air = std::make_shared<fake::Air>();
    air->v().has_safelink = true;
    auto link = start(air, Safelink::kOff);
    ASSERT_TRUE(link);
    {
        const std::lock_guard lock(air->m);
        EXPECT_FALSE(air->v().has_safelink);
    }
    for (std::uint8_t i = 0; i < 50; ++i) {
        ASSERT_TRUE(link->send(numbered(2, i)));
    }
    ASSERT_TRUE(eventually([&] { return delivered(air) == 50; }));
    const std::lock_guard lock(air->m);
    EXPECT_EQ(air->v().duplicates_dropped, 0);
}

TEST(RadioLink, ADongleLeftInCarrierModeAnswersOnceConfigured) {
    auto air = std::make_shared<fake::Air>();
    air->cont_carrier = true;
    auto radio = radio_on(air);
    ASSERT_FALSE(radio->configure(LinkUri{}));
    auto started = RadioLink::start(std::move(radio), Safelink::kAuto);
    ASSERT_TRUE(std::holds_alternative<std::unique_ptr<RadioLink>>(started));
    auto& link = std::get<std::unique_ptr<RadioLink>>(started);
    ASSERT_TRUE(link->send(numbered(2, 3)));
    EXPECT_TRUE(eventually([&] { return delivered(air) == 1; }));
}

TEST(RadioLink, TransientUsbErrorsAreLostExchangesAndManyInARowEndTheDongle) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    {
        const std::lock_guard lock(air->m);
        air->usb_failures = 3;
    }
    ASSERT_TRUE(link->send(numbered(2, 1)));
    ASSERT_TRUE(eventually([&] { return delivered(air) == 1; }));
    EXPECT_EQ(link->radio_stats().usb_errors, 3u);
    EXPECT_FALSE(link->radio_stats().failed);
    {
        const std::lock_guard lock(air->m);
        air->usb_error = "LIBUSB_ERROR_NO_DEVICE";
        air->usb_failures = 1000;  // unplugged
    }
    ASSERT_TRUE(eventually([&] { return link->radio_stats().failed; }));
    EXPECT_NE(link->radio_stats().failure.find("LIBUSB_ERROR_NO_DEVICE (10 in a row)"),
              std::string::npos)
        << link->radio_stats().failure;
}

TEST(RadioLink, TheNewestSetpointReplacesAWaitingOneAndCommandsKeepTheirOrder) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    hold_air(air);  // the air is busy: everything below waits
    const auto hover = [](std::uint8_t z) { return packet(7, 0, {10, 0, 0, 0, 0, z}); };
    ASSERT_TRUE(link->send(packet(2, 1, {0x05, 0x00})));  // a param read (bulk)
    for (std::uint8_t z = 1; z <= 5; ++z) {
        ASSERT_TRUE(link->send(hover(z)));
    }
    const auto takeoff = packet(8, 0, {7, 0, 0, 0, 0, 0x3F, 0, 0, 0, 0, 0, 0, 0, 0, 0x40});
    ASSERT_TRUE(link->send(takeoff));
    ASSERT_TRUE(link->send(hover(6)));  // after the take-off: its own place, not the old one's
    const auto estop = packet(6, 1, {3});
    ASSERT_TRUE(link->send(estop));
    {
        const std::lock_guard lock(air->m);
        air->flowing = true;
    }
    ASSERT_TRUE(eventually([&] { return delivered(air) == 5; }));
    const std::lock_guard lock(air->m);
    const auto got = air->v().delivered();
    ASSERT_EQ(got.size(), 5u);
    EXPECT_EQ(got[0], bytes_of(estop)) << "the emergency stop before everything";
    EXPECT_EQ(got[1], bytes_of(hover(5))) << "only the newest of the five waiting setpoints";
    EXPECT_EQ(got[2], bytes_of(takeoff));
    EXPECT_EQ(got[3], bytes_of(hover(6)));
    EXPECT_EQ(got[4], bytes_of(packet(2, 1, {0x05, 0x00}))) << "bulk last";
    EXPECT_EQ(link->radio_stats().setpoints_replaced, 4u);
    EXPECT_GT(link->radio_stats().setpoint_age_max_us, 0);
}

TEST(RadioLink, CfguardsOwnOverrideGoesBeforeQueuedTraffic) {
    auto air = std::make_shared<fake::Air>();
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    hold_air(air);
    for (std::uint8_t i = 0; i < 20; ++i) {
        ASSERT_TRUE(link->send(numbered(2, i)));  // a TOC download's worth of requests
    }
    const auto override_message = packet(13, 2, {0xC1, 0x01, 0x00, 0x00, 0x00});
    ASSERT_TRUE(link->send(override_message));
    {
        const std::lock_guard lock(air->m);
        air->flowing = true;
    }
    ASSERT_TRUE(eventually([&] { return delivered(air) == 21; }));
    const std::lock_guard lock(air->m);
    EXPECT_EQ(air->v().delivered().front(), bytes_of(override_message));
}

TEST(RadioLink, NullHeaderPayloadsAreReadRssiAndOtherwiseDelivered) {
    auto air = std::make_shared<fake::Air>();
    air->v().rssi_ack = true;  // F3 01 2D: -45 dBm
    auto link = start(air, Safelink::kAuto);
    ASSERT_TRUE(link);
    vehicle_sends(air, *link, {{0xF3, 0xFE, 0x01, 0x02}});  // a bootloader reply, null header
    const auto p = link->receive(2s);
    ASSERT_TRUE(p);
    EXPECT_EQ(bytes_of(*p), (Bytes{0xF3, 0xFE, 0x01, 0x02}));
    ASSERT_TRUE(eventually([&] { return link->radio_stats().rssi_dbm.has_value(); }));
    EXPECT_DOUBLE_EQ(*link->radio_stats().rssi_dbm, -45.0);
    EXPECT_DOUBLE_EQ(link->rssi_dbm().value_or(0.0), -45.0);
}

constexpr std::uint64_t kA = 0xE7E7E7E701ull;
constexpr std::uint64_t kB = 0xE7E7E7E702ull;

/// The air with two Crazyflies on it, at addresses kA and kB, and nobody else.
std::shared_ptr<fake::Air> two_vehicles() {
    auto air = std::make_shared<fake::Air>();
    air->vehicles.clear();
    air->v(kA);
    air->v(kB);
    return air;
}

TEST(RadioHub, SeveralVehiclesOnOneDongleEachGetTheirOwnPackets) {
    auto air = two_vehicles();
    RadioHub hub(radio_on(air));
    auto a = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kA}, Safelink::kAuto));
    auto b = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kB}, Safelink::kOff));
    std::vector<Bytes> to_a;
    std::vector<Bytes> to_b;
    for (std::uint8_t i = 0; i < 5; ++i) {
        to_a.push_back(bytes_of(numbered(5, i)));
        to_b.push_back(bytes_of(numbered(5, static_cast<std::uint8_t>(50 + i))));
    }
    vehicle_sends(air, *a, to_a, kA);
    vehicle_sends(air, *b, to_b, kB);
    for (std::uint8_t i = 0; i < 5; ++i) {
        ASSERT_TRUE(a->send(numbered(2, static_cast<std::uint8_t>(10 + i))));
        ASSERT_TRUE(b->send(numbered(2, static_cast<std::uint8_t>(20 + i))));
    }
    for (std::uint8_t i = 0; i < 5; ++i) {
        const auto pa = a->receive(2s);
        const auto pb = b->receive(2s);
        ASSERT_TRUE(pa && pb);
        EXPECT_EQ(*pa, numbered(5, i));
        EXPECT_EQ(*pb, numbered(5, static_cast<std::uint8_t>(50 + i)));
    }
    ASSERT_TRUE(eventually([&] { return delivered(air, kA) == 5 && delivered(air, kB) == 5; }));
    const std::lock_guard lock(air->m);
    for (std::uint8_t i = 0; i < 5; ++i) {
        EXPECT_EQ(air->v(kA).delivered()[i],
                  bytes_of(numbered(2, static_cast<std::uint8_t>(10 + i))));
        EXPECT_EQ(air->v(kB).delivered()[i],
                  bytes_of(numbered(2, static_cast<std::uint8_t>(20 + i))));
    }
    EXPECT_TRUE(a->radio_stats().safelink);
    EXPECT_FALSE(b->radio_stats().safelink);
    EXPECT_EQ(air->vehicles.size(), 2u);  // nobody talked to a third address
}

TEST(RadioHub, ALongQueueDoesNotStarveTheOtherVehicle) {
    // A has 200 packets queued alongside B's 10: round-robin, B's are all through after about
    // 10 of A's, not after A's 200.
    auto air = two_vehicles();
    RadioHub hub(radio_on(air));
    auto a = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kA}, Safelink::kAuto));
    auto b = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kB}, Safelink::kAuto));
    hold_air(air);  // hold the air still while both queues fill
    for (int i = 0; i < 200; ++i) {
        ASSERT_TRUE(a->send(numbered(2, static_cast<std::uint8_t>(i))));
    }
    for (std::uint8_t i = 0; i < 10; ++i) {
        ASSERT_TRUE(b->send(numbered(4, i)));
    }
    {
        const std::lock_guard lock(air->m);
        air->delivery_order.clear();
        air->flowing = true;
    }
    ASSERT_TRUE(eventually([&] { return delivered(air, kA) == 200 && delivered(air, kB) == 10; }));
    const std::lock_guard lock(air->m);
    int a_before = 0;
    int b_seen = 0;
    for (const std::uint64_t who : air->delivery_order) {
        if (who == kB && ++b_seen == 10) {
            break;
        }
        a_before += who == kA ? 1 : 0;
    }
    EXPECT_EQ(b_seen, 10);
    EXPECT_LE(a_before, 11);
    EXPECT_EQ(air->v(kA).delivered().front(), bytes_of(numbered(2, 0)));  // A's order kept
    EXPECT_EQ(air->v(kA).delivered().back(), bytes_of(numbered(2, 199)));
}

TEST(RadioHub, RetunesOnlyWhatDiffersBetweenVehicles) {
    auto air = std::make_shared<fake::Air>();
    auto radio = radio_on(air);
    LinkUri uri;
    uri.channel = 80;
    ASSERT_FALSE(radio->configure(uri));
    const std::size_t after_configure = air->controls.size();
    ASSERT_FALSE(radio->tune({80, LinkUri::DataRate::k2M, 0xE7E7E7E7E7ull}));  // already there
    EXPECT_EQ(air->controls.size(), after_configure);
    ASSERT_FALSE(radio->tune({80, LinkUri::DataRate::k2M, 0xE7E7E7E701ull}));
    ASSERT_EQ(air->controls.size(), after_configure + 1);
    EXPECT_EQ(std::get<0>(air->controls.back()), radio_request::kSetAddress);
    ASSERT_FALSE(radio->tune({20, LinkUri::DataRate::k1M, 0xE7E7E7E701ull}));
    ASSERT_EQ(air->controls.size(), after_configure + 3);
    EXPECT_EQ(air->controls[after_configure + 1],
              std::make_tuple(std::uint8_t{0x01}, std::uint16_t{20}, Bytes{}));
    EXPECT_EQ(air->controls[after_configure + 2],
              std::make_tuple(std::uint8_t{0x03}, std::uint16_t{1}, Bytes{}));
}

TEST(RadioHub, AVehicleThatFailsLeavesTheOthersFlying) {
    auto air = std::make_shared<fake::Air>();
    constexpr std::uint64_t kGone = 0xE7E7E7E709ull;
    RadioLinkOptions o;
    o.lost_in_a_row_limit = 20;
    RadioHub hub(radio_on(air), o);
    auto ok = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kDefaultAddress}, Safelink::kAuto));
    auto gone = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kGone}, Safelink::kAuto));
    ASSERT_TRUE(eventually([&] { return gone->radio_stats().failed; }));
    EXPECT_FALSE(ok->radio_stats().failed);
    ASSERT_TRUE(ok->send(numbered(2, 1)));
    EXPECT_TRUE(eventually([&] { return delivered(air) == 1; }));
}

TEST(OpenRadio, WithoutADongleSaysSo) {
    // No Crazyradio is attached here: opening one is an error sentence, never a crash.
    auto r = open_link("radio://0/80/2M/E7E7E7E7E7");
    ASSERT_TRUE(std::holds_alternative<std::string>(r));
    const std::string& e = std::get<std::string>(r);
    EXPECT_TRUE(e.find("Crazyradio") != std::string::npos || e.find("libusb") != std::string::npos)
        << e;
    EXPECT_TRUE(std::holds_alternative<std::string>(open_link("radio://3/80/2M")));
    EXPECT_TRUE(std::holds_alternative<std::string>(open_link("radio://ABCDEF0123/80/2M")));
}

}  // namespace
}  // namespace cfguard::gateway::link
