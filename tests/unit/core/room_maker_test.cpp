// SPDX-License-Identifier: Apache-2.0
// Neighbours that make room (docs/fleet.md). Positions in metres, times in each vehicle's own
// microseconds; the expected holds are worked out from the rule by hand: a flying vehicle whose
// horizontal distance to the falling one's path (its position, plus 1 s of its velocity for a
// descent or its fall time sqrt(2 z / 9.81) for a freefall) is at most the radius (1 m), and
// that is at most the radius above it, holds until the falling one has been on the ground for
// the settle time (1 s).
#include <gtest/gtest.h>

#include <cmath>

#include "cfguard/core/room_maker.hpp"

namespace cfguard::core {
namespace {

constexpr std::int64_t kS = 1000000;
using V3 = std::array<double, 3>;

RoomConfig on() {
    RoomConfig c;
    c.enabled = true;
    return c;
}

struct Fixture {
    RoomMaker room{on()};
    std::vector<RoomChange> out;

    void fly(const char* v, std::int64_t t, V3 pos, V3 vel = {}) {
        room.update(v, t, pos, vel, true, Falling::kNo, out);
    }
    void fall(const char* v, std::int64_t t, V3 pos, V3 vel = {}, bool flying = true,
              Falling how = Falling::kDescent) {
        room.update(v, t, pos, vel, flying, how, out);
    }
};

TEST(RoomMaker, OffByDefaultNobodyHolds) {
    RoomMaker room{RoomConfig{}};
    std::vector<RoomChange> out;
    room.update("n", 0, {0.5, 0, 1}, {}, true, Falling::kNo, out);
    room.update("f", 0, {0, 0, 1}, {}, true, Falling::kDescent, out);
    EXPECT_TRUE(out.empty());
    EXPECT_FALSE(room.holding("n"));
}

TEST(RoomMaker, ADescentHoldsTheFlyingVehiclesWithinTheRadiusOnly) {
    Fixture f;
    f.fly("near", 0, {0.8, 0.0, 1.0});
    f.fly("far", 0, {1.5, 0.0, 1.0});
    f.fly("corner", 0, {0.0, 1.0, 1.0});  // 1.0 m exactly: within
    f.fall("f", 0, {0.0, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_EQ(f.out[0].neighbour, "near");
    EXPECT_EQ(f.out[0].falling, "f");
    EXPECT_TRUE(f.out[0].hold);
    EXPECT_DOUBLE_EQ(f.out[0].distance_m, 0.8);
    EXPECT_EQ(f.out[1].neighbour, "corner");
    EXPECT_NEAR(f.out[1].distance_m, 1.0, 1e-12);
    EXPECT_TRUE(f.room.holding("near"));
    EXPECT_FALSE(f.room.holding("far"));
    // Told once: the next states of the falling vehicle repeat nothing.
    f.fall("f", kS / 100, {0.0, 0.0, 0.99});
    EXPECT_EQ(f.out.size(), 2u);
}

TEST(RoomMaker, ADescentsPathDriftsOneSecondOfItsVelocity) {
    Fixture f;
    f.fly("ahead", 0, {1.8, 0.0, 1.0});    // 0.8 m from the path's end (1, 0)
    f.fly("behind", 0, {-1.2, 0.0, 1.0});  // 1.2 m from its start (0, 0)
    f.fall("f", 0, {0.0, 0.0, 1.0}, {1.0, 0.0, 0.0});
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_EQ(f.out[0].neighbour, "ahead");
    EXPECT_NEAR(f.out[0].distance_m, 0.8, 1e-12);
}

TEST(RoomMaker, AFreefallsPathDriftsForItsFallTime) {
    Fixture f;
    // From 1.25 m: sqrt(2 * 1.25 / 9.81) = 0.50480 s at 2 m/s, to x = 1.00963; 0.89037 m on.
    f.fly("n", 0, {1.9, 0.0, 1.0});
    f.fall("f", 0, {0.0, 0.0, 1.25}, {2.0, 0.0, 0.0}, true, Falling::kFreefall);
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_NEAR(f.out[0].distance_m, 0.89037, 1e-5);
    // A descent at the same speed drifts 2 m, beyond it: it is on the path.
    Fixture d;
    d.fly("n", 0, {1.9, 0.0, 1.0});
    d.fall("f", 0, {0.0, 0.0, 1.25}, {2.0, 0.0, 0.0});
    ASSERT_EQ(d.out.size(), 1u);
    EXPECT_DOUBLE_EQ(d.out[0].distance_m, 0.0);
}

TEST(RoomMaker, AVehicleMoreThanTheRadiusAboveIsNotInThePath) {
    Fixture f;
    f.fly("above", 0, {0.5, 0.0, 2.1});  // 1.1 m above
    f.fly("just", 0, {0.5, 0.0, 1.9});   // 0.9 m above
    f.fly("below", 0, {0.5, 0.0, 0.3});
    f.fall("f", 0, {0.0, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_EQ(f.out[0].neighbour, "just");
    EXPECT_EQ(f.out[1].neighbour, "below");
}

TEST(RoomMaker, AVehicleOnTheGroundIsNotHeld) {
    Fixture f;
    f.room.update("parked", 0, {0.3, 0.0, 0.0}, {}, false, Falling::kNo, f.out);
    f.fall("f", 0, {0.0, 0.0, 1.0});
    EXPECT_TRUE(f.out.empty());
}

TEST(RoomMaker, NeighboursAreReleasedTheSettleTimeAfterTheFallingVehicleStopsFlying) {
    Fixture f;
    f.fly("n", 0, {0.5, 0.0, 1.0});
    f.fall("f", 0, {0.0, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 1u);
    f.fall("f", 10 * kS, {0.0, 0.0, 0.0}, {}, false);  // on the ground: 1 s from now
    f.fall("f", 10 * kS + kS - 1, {0.0, 0.0, 0.0}, {}, false);
    EXPECT_EQ(f.out.size(), 1u);
    EXPECT_TRUE(f.room.holding("n"));
    f.fall("f", 11 * kS, {0.0, 0.0, 0.0}, {}, false);
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_EQ(f.out[1], (RoomChange{"n", "f", false, 0.0}));
    EXPECT_FALSE(f.room.holding("n"));
    // Landed, it holds nobody any more: not a vehicle flying over it.
    f.fly("m", 12 * kS, {0.1, 0.0, 1.0});
    f.fall("f", 12 * kS, {0.0, 0.0, 0.0}, {}, false);
    EXPECT_EQ(f.out.size(), 2u);
}

TEST(RoomMaker, NeighboursAreReleasedAtOnceWhenTheFallingVehicleGetsItsPlanBack) {
    Fixture f;
    f.fly("n", 0, {0.5, 0.0, 1.0});
    f.fall("f", 0, {0.0, 0.0, 1.0});
    f.fly("f", kS, {0.0, 0.0, 1.0});  // its levelout_then_descent's fault cleared in time
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_EQ(f.out[1], (RoomChange{"n", "f", false, 0.0}));
}

TEST(RoomMaker, AVehicleFlyingIntoTheFallingOnesPathHoldsThere) {
    Fixture f;
    f.fly("n", 0, {3.0, 0.0, 1.0});
    f.fall("f", 0, {0.0, 0.0, 1.0});
    EXPECT_TRUE(f.out.empty());
    f.fly("n", kS, {1.5, 0.0, 1.0});
    EXPECT_TRUE(f.out.empty());
    f.fly("n", 2 * kS, {0.9, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_EQ(f.out[0].neighbour, "n");
    EXPECT_NEAR(f.out[0].distance_m, 0.9, 1e-12);
}

TEST(RoomMaker, AHeldVehicleThatBeginsToFallIsReleasedAndHoldsOthers) {
    Fixture f;
    f.fly("n", 0, {0.5, 0.0, 1.0});
    f.fly("m", 0, {1.2, 0.0, 1.0});  // 1.2 m from f, 0.7 m from n
    f.fall("f", 0, {0.0, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 1u);
    f.fall("n", kS, {0.5, 0.0, 1.0});  // its own fault: it descends too
    ASSERT_EQ(f.out.size(), 3u);
    EXPECT_EQ(f.out[1], (RoomChange{"n", "f", false, 0.0}));
    EXPECT_EQ(f.out[2].neighbour, "m");
    EXPECT_EQ(f.out[2].falling, "n");
    EXPECT_TRUE(f.out[2].hold);
}

TEST(RoomMaker, AVehicleHeldForTwoIsFreeOnlyWhenBothHaveSettled) {
    Fixture f;
    f.fly("n", 0, {0.0, 0.0, 1.0});
    f.fall("a", 0, {0.7, 0.0, 1.0});
    f.fall("b", 0, {-0.7, 0.0, 1.0});
    ASSERT_EQ(f.out.size(), 2u);
    f.fly("a", kS, {0.7, 0.0, 1.0});
    EXPECT_EQ(f.out.size(), 3u);
    EXPECT_TRUE(f.room.holding("n"));
    f.fly("b", kS, {-0.7, 0.0, 1.0});
    EXPECT_EQ(f.out.size(), 4u);
    EXPECT_FALSE(f.room.holding("n"));
}

TEST(RoomMaker, DistanceToAPathIsToItsNearestPoint) {
    const FallPath p{{0.0, 0.0}, {1.0, 0.0}, 1.0};
    EXPECT_DOUBLE_EQ(distance_to_path(p, {0.5, 0.3}), 0.3);
    EXPECT_DOUBLE_EQ(distance_to_path(p, {2.0, 1.0}), std::sqrt(2.0));
    EXPECT_DOUBLE_EQ(distance_to_path(p, {-0.6, 0.8}), 1.0);
    const FallPath still{{1.0, 1.0}, {1.0, 1.0}, 1.0};
    EXPECT_DOUBLE_EQ(distance_to_path(still, {4.0, 5.0}), 5.0);
}

}  // namespace
}  // namespace cfguard::core
