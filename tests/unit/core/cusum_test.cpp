// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/cusum.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

TEST(Cusum, HandTracedSequenceAlarmsAndResets) {
    // v = 1, h = 5: g = 2, 4, 3, then 6 > 5 alarms and resets; 0.5 - 1 < 0 stays at 0.
    Cusum c(1.0);
    EXPECT_DOUBLE_EQ(c.update(3.0, 5.0).g, 2.0);
    EXPECT_DOUBLE_EQ(c.update(3.0, 5.0).g, 4.0);
    EXPECT_DOUBLE_EQ(c.update(0.0, 5.0).g, 3.0);
    const auto alarm = c.update(4.0, 5.0);
    EXPECT_TRUE(alarm.alarm);
    EXPECT_DOUBLE_EQ(alarm.g, 6.0);
    EXPECT_DOUBLE_EQ(c.g(), 0.0);
    const auto after = c.update(0.5, 5.0);
    EXPECT_FALSE(after.alarm);
    EXPECT_DOUBLE_EQ(after.g, 0.0);
}

TEST(Cusum, StatisticEqualToThresholdDoesNotAlarm) {
    Cusum c(0.0);
    EXPECT_FALSE(c.update(5.0, 5.0).alarm);
    EXPECT_TRUE(c.update(0.001, 5.0).alarm);
}

TEST(Cusum, NeverGoesNegative) {
    Cusum c(2.0);
    for (int i = 0; i < 10; ++i) {
        EXPECT_DOUBLE_EQ(c.update(0.0, 1.0).g, 0.0);
    }
}

TEST(CusumRls, HandTracedSequenceWithForgetting) {
    // lambda = 0.5, v = 1, h = 3, theta_0 = 0:
    //   y=4: theta=2,   s=2,   g=1
    //   y=8: theta=5,   s=3,   g=3 (= h: no alarm)
    //   y=8: theta=6.5, s=1.5, g=3.5 > 3: alarm, then g=0, theta=8
    //   y=8: theta=8,   s=0,   g=max(-1, 0)=0
    CusumRls c({1.0, 0.5});
    auto s = c.update(4.0, 3.0);
    EXPECT_DOUBLE_EQ(c.theta(), 2.0);
    EXPECT_DOUBLE_EQ(s.g, 1.0);
    s = c.update(8.0, 3.0);
    EXPECT_DOUBLE_EQ(c.theta(), 5.0);
    EXPECT_DOUBLE_EQ(s.g, 3.0);
    EXPECT_FALSE(s.alarm);
    s = c.update(8.0, 3.0);
    EXPECT_TRUE(s.alarm);
    EXPECT_DOUBLE_EQ(s.g, 3.5);
    EXPECT_DOUBLE_EQ(c.g(), 0.0);
    EXPECT_DOUBLE_EQ(c.theta(), 8.0);
    s = c.update(8.0, 3.0);
    EXPECT_DOUBLE_EQ(c.theta(), 8.0);
    EXPECT_DOUBLE_EQ(s.g, 0.0);
}

TEST(CusumRls, ForgettingOneMatchesAlgorithmTwoUntilFirstAlarm) {
    CusumRls rls({1.0, 1.0});
    Cusum plain(1.0);
    const double ys[] = {0.5, 3.0, 2.0, 0.0, 1.5, 2.5, 4.0};
    for (const double y : ys) {
        const auto a = rls.update(y, 8.0);
        const auto b = plain.update(y, 8.0);
        EXPECT_DOUBLE_EQ(a.g, b.g);
        EXPECT_EQ(a.alarm, b.alarm);
        EXPECT_DOUBLE_EQ(rls.theta(), 0.0);
    }
}

TEST(CusumRls, ZeroForgettingTracksInputAndNeverAccumulates) {
    // lambda = 0: theta = y, s = 0, so g stays 0 whatever y is.
    CusumRls c({0.0, 0.0});
    for (const double y : {1.0, 100.0, 1e6}) {
        EXPECT_DOUBLE_EQ(c.update(y, 1.0).g, 0.0);
    }
}

TEST(CusumRls, ResetReturnsToInitialState) {
    CusumRls c({0.0, 0.5});
    c.update(10.0, 100.0);
    c.reset();
    EXPECT_DOUBLE_EQ(c.theta(), 0.0);
    EXPECT_DOUBLE_EQ(c.g(), 0.0);
}

}  // namespace
}  // namespace cfguard::core
