// SPDX-License-Identifier: Apache-2.0
// The silence of a keyed topic's vehicles on the arrival clock (docs/dds.md, "Silence").
#include "cfguard/dds/freshness.hpp"

#include <gtest/gtest.h>

namespace cfguard::dds {
namespace {

using namespace std::chrono_literals;
using Clock = Freshness::Clock;
const Clock::time_point t0{std::chrono::seconds(1000)};

TEST(Freshness, VehiclesHeardWithinTheDeadlineAreNeverSilent) {
    Freshness f(2000ms);
    // Three vehicles at 2 Hz, their samples interleaved, for 60 s: the demo lab's link topic.
    for (int k = 0; k < 120; ++k) {
        for (const char* v : {"nominal", "noisy", "dark"}) {
            EXPECT_FALSE(f.seen(v, t0 + k * 500ms + 1ms));
        }
        EXPECT_TRUE(f.expired(t0 + k * 500ms + 400ms).empty()) << k;
    }
}

TEST(Freshness, AVehicleIsSilentOnceAfterTheDeadlineAndBackWithItsNextSample) {
    Freshness f(2000ms);
    f.seen("a", t0);
    f.seen("b", t0);
    f.seen("b", t0 + 1500ms);
    EXPECT_TRUE(f.expired(t0 + 2000ms).empty()) << "exactly the deadline is not beyond it";
    EXPECT_EQ(f.expired(t0 + 2001ms), std::vector<std::string>{"a"});
    EXPECT_TRUE(f.expired(t0 + 3000ms).empty()) << "reported once per silence";
    EXPECT_EQ(f.expired(t0 + 3501ms), std::vector<std::string>{"b"});
    // a returns 5 s after its last sample: reported back, with how long it was gone.
    EXPECT_EQ(f.seen("a", t0 + 5000ms), std::optional<std::chrono::milliseconds>(5000ms));
    EXPECT_FALSE(f.seen("a", t0 + 5500ms));
    EXPECT_TRUE(f.expired(t0 + 7500ms).empty()) << "2 s after its last sample at 5.5 s";
    EXPECT_EQ(f.expired(t0 + 7501ms), std::vector<std::string>{"a"}) << "and silent again";
}

TEST(Freshness, AVehicleNeverHeardIsNotSilent) {
    Freshness f(2000ms);
    EXPECT_TRUE(f.expired(t0 + 3600s).empty());
}

}  // namespace
}  // namespace cfguard::dds
