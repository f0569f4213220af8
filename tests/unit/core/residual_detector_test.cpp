// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/residual_detector.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

ResidualConfig one_channel(double drift, double forgetting, double slope, double intercept) {
    ResidualConfig c;
    ResidualChannelConfig ch;
    ch.name = "sweep";
    ch.cusum = {drift, forgetting};
    ch.threshold = {slope, intercept};
    ch.violations = 2;
    ch.window_us = 150000;
    c.channels = {ch};
    c.clear_after_us = 1000000;
    return c;
}

TEST(ResidualDetector, ThresholdUsesInterceptBeforeFirstStateSample) {
    const ResidualDetector d(one_channel(2.0, 0.95, 6.0, 30.0));
    EXPECT_DOUBLE_EQ(d.filtered_speed(), 0.0);
    EXPECT_DOUBLE_EQ(d.threshold(0), 30.0);
}

TEST(ResidualDetector, ThresholdFollowsLowPassedSpeed) {
    ResidualDetector d(one_channel(2.0, 0.95, 6.0, 30.0));
    d.on_state(2.0);  // first sample: the filter starts at steady state, ||v||_lp = 2
    EXPECT_DOUBLE_EQ(d.threshold(0), 6.0 * 2.0 + 30.0);
    // A jump to 3 m/s moves the 0.3 Hz filter only a little in one 10 ms step.
    d.on_state(3.0);
    EXPECT_GT(d.filtered_speed(), 2.0);
    EXPECT_LT(d.filtered_speed(), 2.01);
}

TEST(ResidualDetector, UnknownChannelIsNotMonitored) {
    const ResidualDetector d(one_channel(2.0, 0.95, 6.0, 30.0));
    EXPECT_EQ(d.channel_index("sweep"), 0u);
    EXPECT_FALSE(d.channel_index("heading"));
}

TEST(ResidualDetector, TwoLargeNisWithinWindowRaiseRunTestFault) {
    // lambda = 0 makes s = 0 always; use lambda = 1 (theta stays 0 until the alarm) so each
    // large NIS alone crosses h: g = 100 - 2 = 98 > 30.
    ResidualDetector d(one_channel(2.0, 1.0, 0.0, 30.0));
    auto s1 = d.on_update(0, 0, 100.0);
    EXPECT_TRUE(s1.violation);
    EXPECT_DOUBLE_EQ(s1.g, 98.0);
    EXPECT_DOUBLE_EQ(s1.h, 30.0);
    EXPECT_EQ(s1.change, FaultChange::kNone);
    // After the alarm theta = 100, so the next sample must exceed 100 + 2 + 30.
    auto s2 = d.on_update(100000, 0, 140.0);
    EXPECT_TRUE(s2.violation);
    EXPECT_EQ(s2.change, FaultChange::kActivated);
    EXPECT_TRUE(d.channel(0).active());
    // Quiet updates clear it 1 s after the last violation.
    EXPECT_EQ(d.on_update(1099999, 0, 0.0).change, FaultChange::kNone);
    EXPECT_EQ(d.on_update(1100000, 0, 0.0).change, FaultChange::kCleared);
}

TEST(ResidualDetector, ResetClearsChannelsAndFilter) {
    ResidualDetector d(one_channel(2.0, 1.0, 6.0, 30.0));
    d.on_state(1.0);
    d.on_update(0, 0, 20.0);
    d.reset();
    EXPECT_DOUBLE_EQ(d.filtered_speed(), 0.0);
    EXPECT_DOUBLE_EQ(d.channel(0).cusum().g(), 0.0);
}

}  // namespace
}  // namespace cfguard::core
