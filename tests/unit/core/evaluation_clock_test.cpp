// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/evaluation_clock.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

TEST(EvaluationClock, TwentyHertzTicksAreFiftyMillisecondMultiples) {
    const EvaluationClock c(20.0);
    EXPECT_EQ(c.period_us(), 50000);
    EXPECT_EQ(c.tick_before(1110000, 2000000), 1150000);
    EXPECT_EQ(c.tick_before(1100000, 2000000), 1100000);  // a deadline on a tick is that tick
    EXPECT_EQ(c.tick_before(1100001, 2000000), 1150000);
}

TEST(EvaluationClock, TickAtOrAfterTheSampleIsNotBeforeIt) {
    const EvaluationClock c(20.0);
    EXPECT_FALSE(c.tick_before(1110000, 1150000));  // the tick coincides with the sample
    EXPECT_FALSE(c.tick_before(1110000, 1120000));
}

TEST(EvaluationClock, NegativeTimesRoundUpToo) {
    const EvaluationClock c(20.0);
    EXPECT_EQ(c.tick_before(-60000, 0), -50000);
    EXPECT_EQ(c.tick_before(-50000, 0), -50000);
}

TEST(EvaluationClock, InvalidRateMeansSamplesOnly) {
    const EvaluationClock c(0.0);
    EXPECT_FALSE(c.tick_before(0, 1000000000));
}

}  // namespace
}  // namespace cfguard::core
