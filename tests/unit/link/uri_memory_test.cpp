// SPDX-License-Identifier: Apache-2.0
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cfguard/crtp/log.hpp"
#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

LinkUri ok(std::string_view s) {
    auto r = parse_uri(s);
    EXPECT_TRUE(std::holds_alternative<LinkUri>(r)) << s << ": " << std::get<std::string>(r);
    return std::holds_alternative<LinkUri>(r) ? std::get<LinkUri>(r) : LinkUri{};
}
std::string bad(std::string_view s) {
    auto r = parse_uri(s);
    EXPECT_TRUE(std::holds_alternative<std::string>(r)) << s;
    return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "";
}

TEST(LinkUri, UdpHostAndPort) {
    const auto u = ok("udp://127.0.0.1:19850");
    EXPECT_EQ(u.scheme, LinkUri::Scheme::kUdp);
    EXPECT_EQ(u.host, "127.0.0.1");
    EXPECT_EQ(u.port, 19850);
    EXPECT_THAT(bad("udp://127.0.0.1"), HasSubstr("HOST:PORT"));
    EXPECT_THAT(bad("udp://127.0.0.1:70000"), HasSubstr("1..65535"));
    EXPECT_THAT(bad("udp://:19850"), HasSubstr("HOST:PORT"));
}

TEST(LinkUri, RadioFieldsLikeTheOfficialClient) {
    const auto u = ok("radio://0/80/2M/E7E7E7E7E7?safelink=1");
    EXPECT_EQ(u.scheme, LinkUri::Scheme::kRadio);
    EXPECT_EQ(u.dongle, 0);
    EXPECT_EQ(u.channel, 80);
    EXPECT_EQ(u.rate, LinkUri::DataRate::k2M);
    EXPECT_EQ(u.address, 0xE7E7E7E7E7ull);
    EXPECT_EQ(u.safelink, LinkUri::Safelink::kOn);
    EXPECT_EQ(ok("radio://1/10/250K").rate, LinkUri::DataRate::k250K);
    // What is left out: cflib's defaults (radiodriver.py parse_uri: channel 2, 2M, E7E7E7E7E7).
    EXPECT_EQ(ok("radio://0").channel, 2);
    EXPECT_EQ(ok("radio://0").address, 0xE7E7E7E7E7ull);
    EXPECT_EQ(ok("radio://0/80").safelink, LinkUri::Safelink::kAuto);
    EXPECT_THAT(bad("radio://0/126/2M"), HasSubstr("channel must be 0..125"));
    EXPECT_THAT(bad("radio://0/80/3M"), HasSubstr("250K, 1M or 2M"));
    EXPECT_THAT(bad("radio://0/80/2M/E7E7E7E7E7E7"), HasSubstr("40 bits"));
    EXPECT_THAT(bad("radio://0/80/2M/XYZ"), HasSubstr("hex"));
    EXPECT_THAT(bad("radio://0/80/2M/E7?fast=1"), HasSubstr("unknown radio link option"));
    EXPECT_THAT(bad("usb://0"), HasSubstr("unknown link scheme"));
    EXPECT_THAT(bad("127.0.0.1:19850"), HasSubstr("no scheme"));
}

TEST(LinkUri, RadioUrisTheOfficialClientsWriteAreTaken) {
    // crazyflie-link-cpp's options, which cfclient puts on every radio URI.
    const auto u = ok("radio://0/80/2M/E7E7E7E7E7?safelink=0&autoping=0&ackfilter=0");
    EXPECT_EQ(u.safelink, LinkUri::Safelink::kOff);
    EXPECT_FALSE(u.autoping);
    EXPECT_FALSE(u.ackfilter);
    EXPECT_EQ(ok("radio://0/80/2M?rate_limit=100").rate_limit, 100);
    EXPECT_THAT(bad("radio://0/80/2M?rate_limit=0"), HasSubstr("rate_limit must be 1..10000"));
    EXPECT_THAT(bad("radio://0/80/2M?safelink=2"), HasSubstr("unknown radio link option"));
    // A dongle by its serial number: ten or more characters, or not a number.
    const auto s = ok("radio://ab12cd34ef/80/2M");
    EXPECT_EQ(s.serial, "AB12CD34EF");
    EXPECT_EQ(ok("radio://0123456789/80").serial, "0123456789");
    EXPECT_TRUE(ok("radio://3/80").serial.empty());
    EXPECT_THAT(bad("radio://16/80"), HasSubstr("0..15 or a serial number"));
    EXPECT_THAT(bad("radio://dongle!/80"), HasSubstr("0..15 or a serial number"));
}

TEST(MemoryLink, PacketsArriveInOrderAtTheOtherEnd) {
    auto [a, b] = make_memory_pair();
    a->send(crtp::toc_info_request());
    a->send(crtp::reset_log());
    EXPECT_EQ(b->receive(0ms), crtp::toc_info_request());
    EXPECT_EQ(b->receive(0ms), crtp::reset_log());
    EXPECT_FALSE(b->receive(0ms));
    EXPECT_FALSE(a->receive(0ms));  // nothing went the other way
    EXPECT_EQ(a->stats().sent, 2u);
    EXPECT_EQ(b->stats().received, 2u);
}

}  // namespace
}  // namespace cfguard::gateway::link
