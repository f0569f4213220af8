// SPDX-License-Identifier: Apache-2.0
// The UDP link on loopback only: a client and a server in one process.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<UdpServer> server() {
    auto s = UdpServer::bind("127.0.0.1", 0);
    EXPECT_TRUE(std::holds_alternative<std::unique_ptr<UdpServer>>(s)) << std::get<std::string>(s);
    return std::move(std::get<std::unique_ptr<UdpServer>>(s));
}

std::unique_ptr<Link> client(std::uint16_t port) {
    auto c = open_link("udp://127.0.0.1:" + std::to_string(port));
    EXPECT_TRUE(std::holds_alternative<std::unique_ptr<Link>>(c)) << std::get<std::string>(c);
    return std::move(std::get<std::unique_ptr<Link>>(c));
}

TEST(UdpLink, OneCrtpPacketPerDatagramBothWays) {
    auto s = server();
    ASSERT_NE(s->port(), 0);
    auto c = client(s->port());
    EXPECT_FALSE(s->send(crtp::reset_log()));  // nobody to answer yet
    ASSERT_TRUE(c->send(crtp::toc_info_request()));
    EXPECT_EQ(s->receive(1000ms), crtp::toc_info_request());
    ASSERT_TRUE(s->send(crtp::reset_log()));  // to whoever spoke last
    EXPECT_EQ(c->receive(1000ms), crtp::reset_log());
    EXPECT_EQ(c->stats().sent, 1u);
    EXPECT_EQ(c->stats().received, 1u);
    EXPECT_EQ(c->quality(), std::nullopt) << "UDP has no acks to measure a quality by";
}

TEST(UdpLink, DatagramsThatAreNoPacketAreCountedAndSkipped) {
    auto s = server();
    const int raw = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(s->port());
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const std::array<std::uint8_t, 40> oversize{};
    ::sendto(raw, oversize.data(), oversize.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    ::sendto(raw, oversize.data(), 0, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);  // empty
    const std::array<std::uint8_t, 2> good{0x50, 0x03};
    ::sendto(raw, good.data(), good.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    ::close(raw);
    EXPECT_EQ(s->receive(1000ms), crtp::toc_info_request());
    EXPECT_EQ(s->stats().malformed, 2u);
}

TEST(UdpLink, APacedDrainGetsEveryQueuedPacketInOrder) {
    // More than one batch of datagrams (the link reads up to 16 per system call), with a
    // malformed one from another sender in the middle: all good packets, in order, then none.
    auto s = server();
    auto c = client(s->port());
    const int raw = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(s->port());
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    constexpr std::uint16_t kPackets = 40;
    for (std::uint16_t i = 0; i < kPackets; ++i) {
        ASSERT_TRUE(c->send(crtp::param_toc_item_request(i)));
        if (i == 20) {
            const std::array<std::uint8_t, 40> oversize{};
            ::sendto(raw, oversize.data(), oversize.size(), 0, reinterpret_cast<sockaddr*>(&to),
                     sizeof to);
        }
    }
    ::close(raw);
    ASSERT_EQ(s->receive(1000ms), crtp::param_toc_item_request(0));
    std::this_thread::sleep_for(50ms);  // the rest queued on loopback
    for (std::uint16_t i = 1; i < kPackets; ++i) {
        EXPECT_EQ(s->receive(0ms), crtp::param_toc_item_request(i)) << "packet " << i;
    }
    EXPECT_FALSE(s->receive(0ms));
    EXPECT_EQ(s->stats().received, kPackets);
    EXPECT_EQ(s->stats().malformed, 1u);
    // The reply goes to the sender of the last good packet, not to the malformed one's.
    ASSERT_TRUE(s->send(crtp::reset_log()));
    EXPECT_EQ(c->receive(1000ms), crtp::reset_log());
}

TEST(UdpLink, ReceiveGivesUpAtItsTimeout) {
    auto s = server();
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_FALSE(s->receive(20ms));
    EXPECT_GE(std::chrono::steady_clock::now() - t0, 15ms);
}

}  // namespace
}  // namespace cfguard::gateway::link
