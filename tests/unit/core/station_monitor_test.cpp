// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/station_monitor.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;

// Samples every 10 ms from `from` to `to` (inclusive) with the given bits.
void feed(StationMonitor& m, std::int64_t from_ms, std::int64_t to_ms, std::uint16_t bits,
          bool flying, std::vector<StationChange>& out) {
    for (std::int64_t t = from_ms; t <= to_ms; t += 10) {
        m.on_sample(t * kMs, bits, flying, out);
    }
}

// Stations 0 and 1 in use; station 1 unused from 5.01 s: lost at the first sample 1.1 s after
// its last use (5.00 s), 6.10 s; back at 7.00 s.
TEST(StationMonitor, OneStationUnusedWhileAnotherIsInUseIsLostAfterTheTimeout) {
    StationMonitor m(1100 * kMs);
    std::vector<StationChange> out;
    feed(m, 0, 5000, 0b11, true, out);
    feed(m, 5010, 6090, 0b01, true, out);
    EXPECT_TRUE(out.empty());
    feed(m, 6100, 6990, 0b01, true, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 6100 * kMs);
    EXPECT_EQ(out[0].station, 1);
    EXPECT_TRUE(out[0].active);
    EXPECT_DOUBLE_EQ(out[0].silent_s, 1.1);
    EXPECT_TRUE(m.active(1));
    EXPECT_FALSE(m.active(0));
    feed(m, 7000, 7000, 0b11, true, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[1].t_us, 7000 * kMs);
    EXPECT_FALSE(out[1].active);
}

// Every station gone is the outage detector's: no station is blamed.
TEST(StationMonitor, NoStationIsLostWhenNoneIsInUse) {
    StationMonitor m(1100 * kMs);
    std::vector<StationChange> out;
    feed(m, 0, 5000, 0b11, true, out);
    feed(m, 5010, 9000, 0b00, true, out);
    EXPECT_TRUE(out.empty());
    // Both going within 100 ms of each other: the one left alone for 50 ms is not lost either.
    StationMonitor n(1100 * kMs);
    feed(n, 0, 5000, 0b11, true, out);
    feed(n, 5010, 5050, 0b01, true, out);
    feed(n, 5060, 9000, 0b00, true, out);
    EXPECT_TRUE(out.empty());
    // After the outage station 0 returns first: station 1 counts from the outage's end (the
    // last sample without a station, 9.00 s), not from its own last use at 5.00 s.
    feed(n, 9010, 10090, 0b01, true, out);
    EXPECT_TRUE(out.empty());
    feed(n, 10100, 10100, 0b01, true, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].station, 1);
    EXPECT_DOUBLE_EQ(out[0].silent_s, 1.1);
}

// On the ground nothing is lost, silence counts from take-off, and landing clears a loss.
TEST(StationMonitor, OnlyInFlightAndFromTakeOff) {
    StationMonitor m(1100 * kMs);
    std::vector<StationChange> out;
    feed(m, 0, 1000, 0b11, false, out);
    feed(m, 1010, 5000, 0b01, false, out);
    EXPECT_TRUE(out.empty()) << "station 1 unused for 4 s on the ground";
    // Take-off at 5.01 s: station 1 lost at 6.11 s, 1.1 s after it, not at once.
    feed(m, 5010, 6100, 0b01, true, out);
    EXPECT_TRUE(out.empty());
    feed(m, 6110, 6110, 0b01, true, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 6110 * kMs);
    EXPECT_DOUBLE_EQ(out[0].silent_s, 1.1);
    feed(m, 6120, 6120, 0b01, false, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
    // A station never used is never lost.
    EXPECT_FALSE(m.active(2));
}

}  // namespace
}  // namespace cfguard::core
