// SPDX-License-Identifier: Apache-2.0
// The Crazyradio driver against a fake dongle that answers as the real one does (reference
// §1.4): the status byte and ACK payload on bulk IN, lost uplinks, lost ACKs, retries, and an
// nRF behind it with or without safelink.
#include "cfguard/link/crazyradio.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <map>
#include <mutex>
#include <thread>

namespace cfguard::gateway::link {
namespace {

using namespace std::chrono_literals;
using Bytes = std::vector<std::uint8_t>;

enum class Air { kDeliver, kUplinkLost, kAckLost };

// One Crazyflie's nRF, as far as the radio link sees it.
struct Vehicle {
    bool speaks_safelink = true;
    bool safelink = false;
    bool last_up = true;
    bool nrf_down = false;
    std::deque<Bytes> to_host;     // what the Crazyflie wants to send
    std::vector<Bytes> delivered;  // what reached the STM32
    int nulls_seen = 0;
    int duplicates_dropped = 0;
};

constexpr std::uint64_t kDefaultAddress = 0xE7E7E7E7E7ull;

// The dongle, the air and the vehicles, shared with the test (the link's thread drives it).
struct FakeAir {
    std::mutex m;
    std::vector<std::tuple<std::uint8_t, std::uint16_t, Bytes>> controls;
    std::deque<Air> script;                      // outcome of the next exchanges (then kDeliver)
    int retries = 0;                             // reported in every status byte
    std::optional<std::string> usb_error_after;  // fail bulk OUT once `usb_ok_left` is 0
    int usb_ok_left = 0;
    std::map<std::uint64_t, Vehicle> vehicles{{kDefaultAddress, Vehicle{}}};
    std::uint64_t address = kDefaultAddress;    // what the dongle is tuned to
    std::vector<std::uint64_t> talked_to;       // the address of every exchange, in order
    std::vector<std::uint64_t> delivery_order;  // the address of every packet delivered
    int exchanges = 0;
    std::optional<Bytes> answer;  // for the next bulk IN

    Vehicle& v(std::uint64_t a = kDefaultAddress) { return vehicles[a]; }
};

class FakeDongle final : public UsbTransport {
public:
    explicit FakeDongle(std::shared_ptr<FakeAir> air) : air_(std::move(air)) {}

    std::optional<std::string> control_out(std::uint8_t request, std::uint16_t value, std::uint16_t,
                                           std::span<const std::uint8_t> data) override {
        const std::lock_guard lock(air_->m);
        air_->controls.emplace_back(request, value, Bytes(data.begin(), data.end()));
        if (request == radio_request::kSetAddress && data.size() == 5) {
            air_->address = 0;
            for (const std::uint8_t b : data) {
                air_->address = (air_->address << 8) | b;
            }
        }
        return std::nullopt;
    }

    std::optional<std::string> bulk_out(std::span<const std::uint8_t> data,
                                        std::chrono::milliseconds) override {
        const std::lock_guard lock(air_->m);
        FakeAir& a = *air_;
        if (a.usb_error_after) {
            if (a.usb_ok_left == 0) {
                return a.usb_error_after;
            }
            --a.usb_ok_left;
        }
        ++a.exchanges;
        a.talked_to.push_back(a.address);
        const Air outcome = a.script.empty() ? Air::kDeliver : a.script.front();
        if (!a.script.empty()) {
            a.script.pop_front();
        }
        const std::uint8_t status_retries = static_cast<std::uint8_t>(a.retries << 4);
        const auto vehicle = a.vehicles.find(a.address);
        if (outcome == Air::kUplinkLost || vehicle == a.vehicles.end()) {
            a.answer = Bytes{status_retries};  // no ack bit
            return std::nullopt;
        }
        const Bytes packet(data.begin(), data.end());
        const std::size_t before = vehicle->second.delivered.size();
        Bytes ack_payload = vehicle_receives(vehicle->second, packet);
        if (vehicle->second.delivered.size() > before) {
            a.delivery_order.push_back(a.address);
        }
        if (outcome == Air::kAckLost) {
            a.answer = Bytes{status_retries};
            return std::nullopt;
        }
        Bytes answer{static_cast<std::uint8_t>(status_retries | 0x01)};
        answer.insert(answer.end(), ack_payload.begin(), ack_payload.end());
        a.answer = answer;
        return std::nullopt;
    }

    std::variant<std::size_t, std::string> bulk_in(std::span<std::uint8_t> buffer,
                                                   std::chrono::milliseconds) override {
        const std::lock_guard lock(air_->m);
        if (!air_->answer) {
            return std::size_t{0};
        }
        const Bytes a = *air_->answer;
        air_->answer.reset();
        std::copy(a.begin(), a.end(), buffer.begin());
        return a.size();
    }

private:
    // The nRF: what it does with a packet that arrived, and the ACK payload it answers with.
    static Bytes vehicle_receives(Vehicle& a, const Bytes& p) {
        if (p == Bytes{0xFF, 0x05, 0x01}) {
            if (!a.speaks_safelink) {
                return Bytes{0xF3};
            }
            a.safelink = true;
            a.last_up = true;  // counters reset: the host's first up bit (0) is new
            a.nrf_down = false;
            return p;
        }
        const bool null = (p[0] & 0xF3) == 0xF3;
        if (a.safelink) {
            const bool up = (p[0] & 0x08) != 0;
            const bool host_down = (p[0] & 0x04) != 0;
            if (up != a.last_up) {
                a.last_up = up;
                if (null) {
                    ++a.nulls_seen;
                } else {
                    Bytes clean = p;
                    clean[0] &= 0xF3;
                    a.delivered.push_back(clean);
                }
            } else {
                ++a.duplicates_dropped;
            }
            // The host flipped its down bit: it has our last packet.
            if (host_down != a.nrf_down) {
                if (!a.to_host.empty()) {
                    a.to_host.pop_front();
                }
                a.nrf_down = host_down;
            }
            Bytes out = a.to_host.empty() ? Bytes{0xF3} : a.to_host.front();
            out[0] = static_cast<std::uint8_t>((out[0] & 0xF3) | (a.nrf_down ? 0x04 : 0));
            return out;
        }
        if (null) {
            ++a.nulls_seen;
        } else {
            a.delivered.push_back(p);
        }
        if (a.to_host.empty()) {
            return Bytes{0xF3};
        }
        Bytes out = a.to_host.front();
        a.to_host.pop_front();  // without safelink a lost ACK loses it
        return out;
    }

    std::shared_ptr<FakeAir> air_;
};

std::unique_ptr<Crazyradio> radio_on(const std::shared_ptr<FakeAir>& air) {
    return std::make_unique<Crazyradio>(std::make_unique<FakeDongle>(air));
}

crtp::Packet packet(std::uint8_t port, std::uint8_t n) {
    const std::uint8_t payload[] = {n, static_cast<std::uint8_t>(n + 1)};
    return std::get<crtp::Packet>(crtp::Packet::make(static_cast<crtp::Port>(port), 1, payload));
}

Bytes bytes_of(const crtp::Packet& p) {
    std::array<std::uint8_t, 31> b{};
    const std::size_t n = p.serialize(b);
    return Bytes(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n));
}

template <typename F>
bool eventually(F done) {
    for (int i = 0; i < 400; ++i) {
        if (done()) {
            return true;
        }
        std::this_thread::sleep_for(5ms);
    }
    return done();
}

TEST(Crazyradio, ConfiguresAsCflibThenAsTheUri) {
    auto air = std::make_shared<FakeAir>();
    auto radio = radio_on(air);
    LinkUri uri;
    uri.scheme = LinkUri::Scheme::kRadio;
    uri.channel = 80;
    uri.rate = LinkUri::DataRate::k250K;
    uri.address = 0xE7E7E7E701ull;
    ASSERT_FALSE(radio->configure(uri));
    const Bytes e7(5, 0xE7);
    const std::vector<std::tuple<std::uint8_t, std::uint16_t, Bytes>> expected{
        {0x03, 2, {}},     // 2M
        {0x01, 2, {}},     // channel 2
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
}

TEST(Crazyradio, ExchangeReadsTheStatusByteAndTheAckPayload) {
    auto air = std::make_shared<FakeAir>();
    air->retries = 2;
    air->v().to_host.push_back({0x52, 9, 8});
    auto radio = radio_on(air);
    const Bytes p{0xFF};
    auto r = radio->exchange(p);
    ASSERT_TRUE(std::holds_alternative<RadioAck>(r));
    const auto& ack = std::get<RadioAck>(r);
    EXPECT_TRUE(ack.acked);
    EXPECT_EQ(ack.retries, 2);
    EXPECT_EQ(ack.payload, (Bytes{0x52, 9, 8}));
    air->script.push_back(Air::kUplinkLost);
    const auto lost = std::get<RadioAck>(radio->exchange(p));
    EXPECT_FALSE(lost.acked);
    EXPECT_TRUE(lost.payload.empty());
    EXPECT_TRUE(std::holds_alternative<std::string>(radio->exchange(Bytes(33, 0))));
}

TEST(RadioLink, CarriesPacketsBothWaysAndPollsWithNullPackets) {
    auto air = std::make_shared<FakeAir>();
    for (std::uint8_t i = 0; i < 3; ++i) {
        air->v().to_host.push_back(bytes_of(packet(5, i)));
    }
    auto link = std::get<std::unique_ptr<RadioLink>>(RadioLink::start(radio_on(air), false));
    for (std::uint8_t i = 10; i < 13; ++i) {
        ASSERT_TRUE(link->send(packet(2, i)));
    }
    for (std::uint8_t i = 0; i < 3; ++i) {
        const auto p = link->receive(2s);
        ASSERT_TRUE(p);
        EXPECT_EQ(*p, packet(5, i));
    }
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().delivered.size() == 3 && air->v().nulls_seen > 0;
    }));
    const std::lock_guard lock(air->m);
    for (std::uint8_t i = 0; i < 3; ++i) {
        EXPECT_EQ(air->v().delivered[i], bytes_of(packet(2, static_cast<std::uint8_t>(10 + i))));
    }
    EXPECT_EQ(link->stats().sent, 3u);
    EXPECT_EQ(link->stats().received, 3u);
}

TEST(RadioLink, IdlesInsteadOfSpinningWhenNothingHappens) {
    // cflib: after more than 10 empty ACKs, wait up to 10 ms for something to send. A loop that
    // never waits would make thousands of exchanges in 300 ms with this instant fake.
    auto air = std::make_shared<FakeAir>();
    auto link = std::get<std::unique_ptr<RadioLink>>(RadioLink::start(radio_on(air), false));
    std::this_thread::sleep_for(300ms);
    const auto s = link->radio_stats();
    EXPECT_GT(s.exchanges, 11u);
    EXPECT_LT(s.exchanges, 11u + 300u / 10u + 20u);
    EXPECT_DOUBLE_EQ(s.quality, 1.0);
    EXPECT_EQ(static_cast<const Link&>(*link).quality(), 1.0) << "what the gateway publishes";
    // A packet to send still goes out at once, not after the idle wait's end.
    ASSERT_TRUE(link->send(packet(2, 1)));
    EXPECT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().delivered.size() == 1;
    }));
}

TEST(RadioLink, ResendsAnUnacknowledgedPacketAndCountsTheLosses) {
    auto air = std::make_shared<FakeAir>();
    air->script = {Air::kUplinkLost, Air::kUplinkLost};
    air->retries = 3;
    auto link = std::get<std::unique_ptr<RadioLink>>(RadioLink::start(radio_on(air), false));
    ASSERT_TRUE(link->send(packet(2, 7)));
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().delivered.size() == 1;
    }));
    const auto s = link->radio_stats();
    EXPECT_GE(s.lost, 2u);
    EXPECT_GE(s.retries, 3u * 3u);
    // 2 lost (score 0), the rest acked after 3 of 3 retries (score 1 - 3/4).
    EXPECT_LT(s.quality, 0.25);
    EXPECT_LT(link->quality().value_or(1.0), 0.25);
    EXPECT_FALSE(s.failed);
}

TEST(RadioLink, SafelinkDeliversEachPacketOnceDespiteLostAcks) {
    auto air = std::make_shared<FakeAir>();
    for (std::uint8_t i = 0; i < 20; ++i) {
        air->v().to_host.push_back(bytes_of(packet(5, i)));
    }
    // After the handshake: ACKs lost (the vehicle got the packet, the host did not hear back)
    // and uplinks lost, mixed in.
    air->script = {Air::kDeliver};
    for (int i = 0; i < 30; ++i) {
        air->script.push_back(i % 3 == 0 ? Air::kAckLost
                                         : (i % 5 == 0 ? Air::kUplinkLost : Air::kDeliver));
    }
    auto started = RadioLink::start(radio_on(air), true);
    ASSERT_TRUE(std::holds_alternative<std::unique_ptr<RadioLink>>(started))
        << std::get<std::string>(started);
    auto link = std::move(std::get<std::unique_ptr<RadioLink>>(started));
    for (std::uint8_t i = 100; i < 120; ++i) {
        ASSERT_TRUE(link->send(packet(2, i)));
    }
    for (std::uint8_t i = 0; i < 20; ++i) {
        const auto p = link->receive(2s);
        ASSERT_TRUE(p) << "packet " << int(i);
        EXPECT_EQ(*p, packet(5, i)) << "packet " << int(i);
    }
    EXPECT_FALSE(link->receive(50ms));  // nothing twice
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().delivered.size() >= 20;
    }));
    std::this_thread::sleep_for(50ms);
    const std::lock_guard lock(air->m);
    ASSERT_EQ(air->v().delivered.size(), 20u);
    for (std::uint8_t i = 0; i < 20; ++i) {
        EXPECT_EQ(air->v().delivered[i], bytes_of(packet(2, static_cast<std::uint8_t>(100 + i))));
    }
    EXPECT_GT(air->v().duplicates_dropped, 0);  // the lost ACKs did cause resends
    EXPECT_GE(link->radio_stats().lost, 10u);   // 10 lost ACKs and 4 lost uplinks were scripted
}

TEST(RadioLink, SafelinkHandshakeUnansweredIsAClearError) {
    auto air = std::make_shared<FakeAir>();
    air->v().speaks_safelink = false;
    auto started = RadioLink::start(radio_on(air), true);
    ASSERT_TRUE(std::holds_alternative<std::string>(started));
    EXPECT_NE(std::get<std::string>(started).find("safelink"), std::string::npos);
    EXPECT_EQ(air->exchanges, 10);  // cflib's 10 tries
}

TEST(RadioLink, FailsAfterAHundredLostInARow) {
    auto air = std::make_shared<FakeAir>();
    air->script.assign(100, Air::kUplinkLost);
    auto link = std::get<std::unique_ptr<RadioLink>>(RadioLink::start(radio_on(air), false));
    ASSERT_TRUE(eventually([&] { return link->radio_stats().failed; }));
    const auto s = link->radio_stats();
    EXPECT_EQ(s.lost, 100u);
    EXPECT_NE(s.failure.find("too many packets lost"), std::string::npos);
    EXPECT_FALSE(link->send(packet(2, 1)));
    EXPECT_EQ(link->stats().send_errors, 1u);
    EXPECT_FALSE(link->receive(10ms));
}

TEST(RadioLink, AUsbErrorEndsTheLinkWithItsReason) {
    auto air = std::make_shared<FakeAir>();
    air->usb_error_after = "LIBUSB_ERROR_NO_DEVICE";
    air->usb_ok_left = 5;
    auto link = std::get<std::unique_ptr<RadioLink>>(RadioLink::start(radio_on(air), false));
    ASSERT_TRUE(eventually([&] { return link->radio_stats().failed; }));
    EXPECT_NE(link->radio_stats().failure.find("LIBUSB_ERROR_NO_DEVICE"), std::string::npos);
    EXPECT_EQ(link->radio_stats().exchanges, 5u);
}

TEST(RadioHub, SeveralVehiclesOnOneDongleEachGetTheirOwnPackets) {
    auto air = std::make_shared<FakeAir>();
    constexpr std::uint64_t kA = 0xE7E7E7E701ull;
    constexpr std::uint64_t kB = 0xE7E7E7E702ull;
    air->vehicles.clear();
    for (std::uint8_t i = 0; i < 5; ++i) {
        air->v(kA).to_host.push_back(bytes_of(packet(5, i)));
        air->v(kB).to_host.push_back(bytes_of(packet(5, static_cast<std::uint8_t>(50 + i))));
    }
    RadioHub hub(radio_on(air));
    auto a =
        std::get<std::unique_ptr<RadioLink>>(hub.attach({80, LinkUri::DataRate::k2M, kA}, true));
    auto b =
        std::get<std::unique_ptr<RadioLink>>(hub.attach({80, LinkUri::DataRate::k2M, kB}, false));
    for (std::uint8_t i = 0; i < 5; ++i) {
        ASSERT_TRUE(a->send(packet(2, static_cast<std::uint8_t>(10 + i))));
        ASSERT_TRUE(b->send(packet(2, static_cast<std::uint8_t>(20 + i))));
    }
    for (std::uint8_t i = 0; i < 5; ++i) {
        const auto pa = a->receive(2s);
        const auto pb = b->receive(2s);
        ASSERT_TRUE(pa && pb);
        EXPECT_EQ(*pa, packet(5, i));
        EXPECT_EQ(*pb, packet(5, static_cast<std::uint8_t>(50 + i)));
    }
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v(kA).delivered.size() == 5 && air->v(kB).delivered.size() == 5;
    }));
    const std::lock_guard lock(air->m);
    for (std::uint8_t i = 0; i < 5; ++i) {
        EXPECT_EQ(air->v(kA).delivered[i], bytes_of(packet(2, static_cast<std::uint8_t>(10 + i))));
        EXPECT_EQ(air->v(kB).delivered[i], bytes_of(packet(2, static_cast<std::uint8_t>(20 + i))));
    }
    EXPECT_EQ(air->vehicles.size(), 2u);  // nobody talked to a third address
}

TEST(RadioHub, ALongQueueDoesNotStarveTheOtherVehicle) {
    // A has 200 packets queued alongside B's 10: round-robin, B's are all through after about
    // 10 of A's, not after A's 200.
    auto air = std::make_shared<FakeAir>();
    constexpr std::uint64_t kA = 0xE7E7E7E701ull;
    constexpr std::uint64_t kB = 0xE7E7E7E702ull;
    air->vehicles.clear();
    air->v(kA);
    air->v(kB);
    RadioHub hub(radio_on(air));
    auto a =
        std::get<std::unique_ptr<RadioLink>>(hub.attach({80, LinkUri::DataRate::k2M, kA}, false));
    auto b =
        std::get<std::unique_ptr<RadioLink>>(hub.attach({80, LinkUri::DataRate::k2M, kB}, false));
    {
        const std::lock_guard lock(air->m);  // hold the air still while both queues fill
        for (int i = 0; i < 200; ++i) {
            ASSERT_TRUE(a->send(packet(2, static_cast<std::uint8_t>(i))));
        }
        for (std::uint8_t i = 0; i < 10; ++i) {
            ASSERT_TRUE(b->send(packet(3, i)));
        }
    }
    ASSERT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v(kA).delivered.size() == 200 && air->v(kB).delivered.size() == 10;
    }));
    const std::lock_guard lock(air->m);
    // How many of A's packets went out before B's last one: 9 or 10 when they alternate, 200
    // if A's queue were served first.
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
    EXPECT_EQ(air->v(kA).delivered.front(), bytes_of(packet(2, 0)));  // A's order kept
    EXPECT_EQ(air->v(kA).delivered.back(), bytes_of(packet(2, 199)));
}

TEST(RadioHub, RetunesOnlyWhatDiffersBetweenVehicles) {
    auto air = std::make_shared<FakeAir>();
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
    auto air = std::make_shared<FakeAir>();
    constexpr std::uint64_t kGone = 0xE7E7E7E709ull;
    RadioLinkOptions o;
    o.lost_in_a_row_limit = 20;
    RadioHub hub(radio_on(air), o);
    auto ok = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kDefaultAddress}, false));
    auto gone = std::get<std::unique_ptr<RadioLink>>(
        hub.attach({80, LinkUri::DataRate::k2M, kGone}, false));
    ASSERT_TRUE(eventually([&] { return gone->radio_stats().failed; }));
    EXPECT_FALSE(ok->radio_stats().failed);
    ASSERT_TRUE(ok->send(packet(2, 1)));
    EXPECT_TRUE(eventually([&] {
        const std::lock_guard lock(air->m);
        return air->v().delivered.size() == 1;
    }));
}

TEST(OpenRadio, WithoutADongleSaysSo) {
    // No Crazyradio is attached here: opening one is an error sentence, never a crash.
    auto r = open_link("radio://0/80/2M/E7E7E7E7E7");
    ASSERT_TRUE(std::holds_alternative<std::string>(r));
    const std::string& e = std::get<std::string>(r);
    EXPECT_TRUE(e.find("Crazyradio") != std::string::npos || e.find("libusb") != std::string::npos)
        << e;
    auto other = open_link("radio://3/80/2M");
    ASSERT_TRUE(std::holds_alternative<std::string>(other));
}

}  // namespace
}  // namespace cfguard::gateway::link
