// SPDX-License-Identifier: Apache-2.0
// When the session sends a request again: RFC 6298's estimate, worked by hand below.
#include "cfguard/session/request_timer.hpp"

#include <gtest/gtest.h>

namespace cfguard::gateway::session {
namespace {

using namespace std::chrono_literals;

TEST(RequestTimer, WaitsTheConfiguredTimeoutUntilARoundTripIsMeasured) {
    RequestTimer t(200ms);
    EXPECT_EQ(t.wait(), 200ms);
    t.on_timeout();
    EXPECT_EQ(t.wait(), 200ms) << "never beyond the configured timeout";
}

TEST(RequestTimer, AFastLinkWaitsAFewRoundTripsButNoLessThanTheFloor) {
    RequestTimer t(200ms);
    t.on_round_trip(4ms);  // SRTT 4, RTTVAR 2: 4 + 4 x 2 = 12 ms, below the 40 ms floor
    EXPECT_EQ(t.wait(), 40ms);
}

TEST(RequestTimer, EachTimeoutDoublesTheWaitUpToTheConfiguredTimeout) {
    RequestTimer t(200ms);
    t.on_round_trip(4ms);
    t.on_timeout();
    EXPECT_EQ(t.wait(), 80ms);
    t.on_timeout();
    EXPECT_EQ(t.wait(), 160ms);
    t.on_timeout();
    EXPECT_EQ(t.wait(), 200ms);
}

TEST(RequestTimer, ASlowReplyRaisesTheWaitByItsDeviation) {
    RequestTimer t(200ms);
    t.on_round_trip(4ms);
    // RTTVAR = (3 x 2 + |4 - 100|) / 4 = 25.5 ms, SRTT = (7 x 4 + 100) / 8 = 16 ms:
    // 16 + 4 x 25.5 = 118 ms.
    t.on_round_trip(100ms);
    EXPECT_EQ(t.wait(), 118ms);
}

TEST(RequestTimer, AConfiguredTimeoutBelowTheFloorIsTheWait) {
    RequestTimer t(20ms);
    t.on_round_trip(1ms);
    EXPECT_EQ(t.wait(), 20ms);
}

}  // namespace
}  // namespace cfguard::gateway::session
