// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/outage_monitor.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;
constexpr std::size_t kSweep = 0;
constexpr std::size_t kHeading = 1;

/// Drives a monitor the way the engine does: advance, apply, evaluate.
struct Driver {
    OutageMonitor m;
    std::vector<OutageChange> out;

    explicit Driver(const OutageConfig& c) : m(c) {}
    void flying(std::int64_t t, bool f) {
        m.advance(t, out);
        m.on_flying(t, f, out);
        m.evaluate(t, out);
    }
    void update(std::int64_t t, std::size_t ch, const char* name) {
        m.advance(t, out);
        m.on_update(t, ch, name, out);
        m.evaluate(t, out);
    }
    void other_sample(std::int64_t t) {
        m.advance(t, out);
        m.evaluate(t, out);
    }
};

TEST(OutageMonitor, ActiveAtExactlyTheTimeoutOfSilence) {
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.other_sample(1100 * kMs - 1);
    EXPECT_TRUE(d.out.empty());
    d.other_sample(1100 * kMs);
    ASSERT_EQ(d.out.size(), 1u);
    EXPECT_EQ(d.out[0].t_us, 1100 * kMs);
    EXPECT_TRUE(d.out[0].active);
    EXPECT_DOUBLE_EQ(d.out[0].silent_s, 1.1);
    EXPECT_DOUBLE_EQ(d.out[0].timeout_s, 1.1);
}

TEST(OutageMonitor, AnExpectedChannelIsAnOutageWithoutEverUpdating) {
    // A Lighthouse deck that never saw light: 1.1 s after take-off, not after an update.
    Driver d(OutageConfig{});
    d.m.expect(kSweep, "lighthouse");
    d.other_sample(5000 * kMs);
    EXPECT_TRUE(d.out.empty()) << "not flying";
    d.flying(6000 * kMs, true);
    d.other_sample(7099 * kMs);
    EXPECT_TRUE(d.out.empty());
    d.other_sample(7100 * kMs);
    ASSERT_EQ(d.out.size(), 1u);
    EXPECT_TRUE(d.out[0].active);
    EXPECT_DOUBLE_EQ(d.out[0].silent_s, 1.1);
    // Its first update clears it; expecting it again changes nothing.
    d.update(7200 * kMs, kSweep, "lighthouse");
    d.m.expect(kSweep, "lighthouse");
    ASSERT_EQ(d.out.size(), 2u);
    EXPECT_FALSE(d.out[1].active);
    d.other_sample(8299 * kMs);
    EXPECT_EQ(d.out.size(), 2u) << "silence counts from the update at 7.2 s";
    d.other_sample(8300 * kMs);
    EXPECT_EQ(d.out.size(), 3u);
}

TEST(OutageMonitor, ExpectingAChannelNotOnTheListWatchesNothing) {
    OutageConfig c;
    c.all_channels = false;
    c.channels = {{"sweep", 1100 * kMs}};
    Driver d(c);
    d.m.expect(kHeading, "lighthouse");
    d.flying(0, true);
    d.other_sample(5000 * kMs);
    EXPECT_TRUE(d.out.empty());
}

TEST(OutageMonitor, PeriodicEvaluationDetectsBetweenSamples) {
    // Last update at 10 ms: deadline 1.11 s; the 20 Hz module sees it at 1.15 s, long before
    // the next sample at 3 s.
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.update(10 * kMs, kSweep, "sweep");
    d.other_sample(3000 * kMs);
    ASSERT_EQ(d.out.size(), 1u);
    EXPECT_EQ(d.out[0].t_us, 1150 * kMs);
    EXPECT_DOUBLE_EQ(d.out[0].silent_s, 1.14);
}

TEST(OutageMonitor, UpdateArrivingExactlyAtDeadlineIsNotAnOutage) {
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.update(1100 * kMs, kSweep, "sweep");
    EXPECT_TRUE(d.out.empty());
}

TEST(OutageMonitor, ClearsWhenUpdatesReturn) {
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.other_sample(1200 * kMs);
    d.update(1500 * kMs, kSweep, "sweep");
    ASSERT_EQ(d.out.size(), 2u);
    EXPECT_TRUE(d.out[0].active);
    EXPECT_EQ(d.out[1].t_us, 1500 * kMs);
    EXPECT_FALSE(d.out[1].active);
}

TEST(OutageMonitor, SilenceOnTheGroundIsNotAnOutage) {
    Driver d(OutageConfig{});
    d.update(0, kSweep, "sweep");
    d.other_sample(5000 * kMs);
    EXPECT_TRUE(d.out.empty());
    // Take-off at 5 s starts the silence clock: due at 6.1 s, not at once.
    d.flying(5000 * kMs, true);
    EXPECT_TRUE(d.out.empty());
    d.other_sample(6099 * kMs);
    EXPECT_TRUE(d.out.empty());
    d.other_sample(6100 * kMs);
    EXPECT_EQ(d.out.size(), 1u);
}

TEST(OutageMonitor, LandingClearsActiveOutage) {
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.other_sample(2000 * kMs);
    d.flying(2500 * kMs, false);
    ASSERT_EQ(d.out.size(), 2u);
    EXPECT_FALSE(d.out[1].active);
    EXPECT_EQ(d.out[1].t_us, 2500 * kMs);
}

TEST(OutageMonitor, ChannelThatNeverUpdatedIsNeverActive) {
    Driver d(OutageConfig{});
    d.flying(0, true);
    d.other_sample(10000 * kMs);
    EXPECT_TRUE(d.out.empty());
}

TEST(OutageMonitor, ChannelsFireInTimeOrderWithOwnTimeouts) {
    OutageConfig c;
    c.channels = {{"heading", 300 * kMs}};
    Driver d(c);
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.update(0, kHeading, "heading");
    d.other_sample(2000 * kMs);
    ASSERT_EQ(d.out.size(), 2u);
    EXPECT_EQ(d.out[0].channel, kHeading);
    EXPECT_EQ(d.out[0].t_us, 300 * kMs);
    EXPECT_EQ(d.out[1].channel, kSweep);
    EXPECT_EQ(d.out[1].t_us, 1100 * kMs);
}

TEST(OutageMonitor, OnlyListedChannelsWhenAllChannelsIsOff) {
    OutageConfig c;
    c.all_channels = false;
    c.channels = {{"sweep", 1100 * kMs}};
    Driver d(c);
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.update(0, kHeading, "heading");
    d.other_sample(2000 * kMs);
    ASSERT_EQ(d.out.size(), 1u);
    EXPECT_EQ(d.out[0].channel, kSweep);
}

TEST(OutageMonitor, DisabledMonitorNeverFires) {
    OutageConfig c;
    c.enabled = false;
    Driver d(c);
    d.flying(0, true);
    d.update(0, kSweep, "sweep");
    d.other_sample(5000 * kMs);
    EXPECT_TRUE(d.out.empty());
}

}  // namespace
}  // namespace cfguard::core
