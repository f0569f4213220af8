// SPDX-License-Identifier: Apache-2.0
// StallWatch: a gap between two ticks longer than the limit is a stall, reported once with its
// length; ticks at the watch's own 100 ms pace never are.
#include <gtest/gtest.h>

#include "runtime.hpp"

namespace cfguard::svc {
namespace {

using namespace std::chrono_literals;
using T = StallWatch::Clock::time_point;

TEST(StallWatch, TicksAtItsOwnPaceAreNoStall) {
    StallWatch w(3s);
    const T t0{};
    for (int i = 0; i < 100; ++i) {
        EXPECT_FALSE(w.tick(t0 + i * 100ms)) << "tick " << i;
    }
}

TEST(StallWatch, AGapLongerThanTheLeaseIsAStallOfThatLength) {
    StallWatch w(3s);
    const T t0{};
    EXPECT_FALSE(w.tick(t0));
    EXPECT_FALSE(w.tick(t0 + 100ms));
    // Stopped for 5 s between two ticks (SIGSTOP, a frozen machine).
    const auto gap = w.tick(t0 + 5100ms);
    ASSERT_TRUE(gap);
    EXPECT_EQ(*gap, 5000ms);
    EXPECT_FALSE(w.tick(t0 + 5200ms)) << "reported once, at the tick after it";
}

TEST(StallWatch, AGapOfExactlyTheLeaseIsNoStall) {
    // The others drop a participant they have not heard from for longer than its lease.
    StallWatch w(3s);
    const T t0{};
    EXPECT_FALSE(w.tick(t0));
    EXPECT_FALSE(w.tick(t0 + 3s));
    EXPECT_TRUE(w.tick(t0 + 6s + 1ms));
}

TEST(StallWatch, TheFirstTickHasNothingBeforeIt) {
    StallWatch w(1ms);
    EXPECT_FALSE(w.tick(T{} + 1h));
}

}  // namespace
}  // namespace cfguard::svc
