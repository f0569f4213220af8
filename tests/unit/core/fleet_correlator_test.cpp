// SPDX-License-Identifier: Apache-2.0
// Common causes from per-vehicle faults (docs/fleet.md). Times are host microseconds; the
// expected changes are written out from the rule: min_vehicles onsets within the window raise
// (once held, where a test keeps the hold), later onsets join, the last clear ends it.
#include <gtest/gtest.h>

#include "cfguard/core/fleet_correlator.hpp"

namespace cfguard::core {
namespace {

constexpr std::int64_t kS = 1000000;

std::vector<std::string> vehicles(const FleetChange& c) {
    std::vector<std::string> v;
    for (const auto& e : c.covered) {
        v.push_back(e.vehicle);
    }
    return v;
}

FleetConfig without_hold() {
    FleetConfig c;  // 2 vehicles within 2 s
    c.hold_us = 0;
    return c;
}

struct Fixture {
    FleetCorrelator fleet{without_hold()};
    std::vector<FleetChange> out;

    void lost(std::int64_t t, const char* vehicle, const char* station, bool active = true) {
        fleet.on_fault(t, vehicle, FaultKind::kStationLost, station, active, out);
    }
};

TEST(FleetCorrelator, OneVehicleLosingAStationIsNoCommonCause) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(20 * kS, "cf1", "bs1", false);
    EXPECT_TRUE(f.out.empty());
    EXPECT_FALSE(f.fleet.raised(FaultKind::kStationDown, "bs1"));
}

TEST(FleetCorrelator, TwoVehiclesLosingTheSameStationWithinTheWindowRaiseItDown) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(10 * kS + 1200000, "cf2", "bs1");
    ASSERT_EQ(f.out.size(), 1u);
    const FleetChange& c = f.out[0];
    EXPECT_EQ(c.kind, FaultKind::kStationDown);
    EXPECT_EQ(c.subject, "bs1");
    EXPECT_TRUE(c.active);
    EXPECT_EQ(c.t_us, 10 * kS + 1200000);
    ASSERT_EQ(c.covered.size(), 2u);
    EXPECT_EQ(c.covered[0], (FleetEvidence{"cf1", FaultKind::kStationLost, "bs1", 10 * kS}));
    EXPECT_EQ(c.covered[1].vehicle, "cf2");
    EXPECT_EQ(c.covered[1].onset_us, 10 * kS + 1200000);
    EXPECT_TRUE(f.fleet.raised(FaultKind::kStationDown, "bs1"));
}

TEST(FleetCorrelator, OnsetsFurtherApartThanTheWindowAreTwoLocalLosses) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(12 * kS + 1, "cf2", "bs1");  // 1 us past the 2 s window
    EXPECT_TRUE(f.out.empty());
    // The window's edge belongs to it: a third onset 2 s after the second makes two in it.
    f.lost(14 * kS + 1, "cf3", "bs1");
    ASSERT_EQ(f.out.size(), 1u);
    // Every vehicle whose evidence is active is under the station, cf1 too.
    EXPECT_EQ(vehicles(f.out[0]), (std::vector<std::string>{"cf1", "cf2", "cf3"}));
}

TEST(FleetCorrelator, DifferentStationsAreDifferentCauses) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs0");
    f.lost(10 * kS + 100000, "cf2", "bs1");
    EXPECT_TRUE(f.out.empty());
    f.lost(10 * kS + 200000, "cf3", "bs1");
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_EQ(f.out[0].subject, "bs1");
    EXPECT_EQ(vehicles(f.out[0]), (std::vector<std::string>{"cf2", "cf3"}));
    EXPECT_FALSE(f.fleet.raised(FaultKind::kStationDown, "bs0"));
}

TEST(FleetCorrelator, ALaterVehicleJoinsTheRaisedCause) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(10 * kS + 500000, "cf2", "bs1");
    f.lost(30 * kS, "cf3", "bs1");  // long after: the station is still down for the room
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_TRUE(f.out[1].active);
    EXPECT_EQ(vehicles(f.out[1]), (std::vector<std::string>{"cf1", "cf2", "cf3"}));
}

TEST(FleetCorrelator, ACoveredVehicleStaysCoveredUntilTheLastEvidenceClears) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(10 * kS + 500000, "cf2", "bs1");
    f.lost(15 * kS, "cf1", "bs1", false);  // cf1 landed: its monitor clears on landing
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_TRUE(f.fleet.raised(FaultKind::kStationDown, "bs1"));
    f.lost(16 * kS, "cf1", "bs1");  // and back: already covered, nothing new
    EXPECT_EQ(f.out.size(), 1u);
    f.lost(17 * kS, "cf1", "bs1", false);
    f.lost(18 * kS, "cf2", "bs1", false);
    ASSERT_EQ(f.out.size(), 2u);
    EXPECT_FALSE(f.out[1].active);
    EXPECT_EQ(f.out[1].t_us, 18 * kS);
    EXPECT_EQ(vehicles(f.out[1]), (std::vector<std::string>{"cf1", "cf2"}));
    EXPECT_FALSE(f.fleet.raised(FaultKind::kStationDown, "bs1"));
    // Quiet again: a new pair of onsets raises it anew.
    f.lost(40 * kS, "cf3", "bs1");
    f.lost(40 * kS + 1, "cf4", "bs1");
    ASSERT_EQ(f.out.size(), 3u);
    EXPECT_EQ(vehicles(f.out[2]), (std::vector<std::string>{"cf3", "cf4"}));
}

TEST(FleetCorrelator, EvidenceFromTwoDetectorServicesCountsOnce) {
    Fixture f;
    f.lost(10 * kS, "cf1", "bs1");
    f.lost(10 * kS + 1000, "cf1", "bs1");  // the second cfguard-outage's event
    EXPECT_TRUE(f.out.empty());
    f.lost(11 * kS, "cf1", "bs1", false);
    f.lost(11 * kS + 1000, "cf1", "bs1", false);  // its clear: unknown now, ignored
    f.lost(11 * kS + 2000, "cf2", "bs1");
    EXPECT_TRUE(f.out.empty());
}

TEST(FleetCorrelator, FaultsThatBlameNoStationAreNoEvidence) {
    Fixture f;
    for (const char* v : {"cf1", "cf2", "cf3"}) {
        f.fleet.on_fault(10 * kS, v, FaultKind::kScalarFreq, "sweep", true, f.out);
        f.fleet.on_fault(10 * kS, v, FaultKind::kRunTest, "sweep", true, f.out);
        f.fleet.on_fault(10 * kS, v, FaultKind::kStationDown, "bs1", true, f.out);
    }
    EXPECT_TRUE(f.out.empty());
}

TEST(FleetCorrelator, MinVehiclesAndWindowAreTheConfigs) {
    FleetConfig c = without_hold();
    c.min_vehicles = 3;
    c.window_us = 500000;
    FleetCorrelator fleet(c);
    std::vector<FleetChange> out;
    fleet.on_fault(10 * kS, "a", FaultKind::kStationLost, "bs0", true, out);
    fleet.on_fault(10 * kS + 300000, "b", FaultKind::kStationLost, "bs0", true, out);
    EXPECT_TRUE(out.empty());  // two of three
    fleet.on_fault(10 * kS + 600000, "c", FaultKind::kStationLost, "bs0", true, out);
    EXPECT_TRUE(out.empty());  // a is 600 ms before c: out of the 500 ms window
    fleet.on_fault(10 * kS + 700000, "d", FaultKind::kStationLost, "bs0", true, out);
    ASSERT_EQ(out.size(), 1u);  // b, c, d within 400 ms
    EXPECT_EQ(vehicles(out[0]), (std::vector<std::string>{"a", "b", "c", "d"}));

    c.enabled = false;
    FleetCorrelator off(c);
    out.clear();
    for (const char* v : {"a", "b", "c", "d"}) {
        off.on_fault(10 * kS, v, FaultKind::kStationLost, "bs0", true, out);
    }
    EXPECT_TRUE(out.empty());
}

// The default hold, 3 s: the two vehicles' losses must both last until 3 s after the later
// onset (10.5 s + 3 s = 13.5 s).
TEST(FleetCorrelator, TheCauseIsRaisedWhenItHasHeldAtItsExactInstant) {
    FleetCorrelator fleet{FleetConfig{}};
    std::vector<FleetChange> out;
    fleet.on_fault(10 * kS, "cf1", FaultKind::kStationLost, "bs1", true, out);
    fleet.on_fault(10 * kS + 500000, "cf2", FaultKind::kStationLost, "bs1", true, out);
    fleet.advance_to(13 * kS + 499999, out);
    EXPECT_TRUE(out.empty());
    fleet.advance_to(13 * kS + 600000, out);  // the next call after it
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 13 * kS + 500000) << "at the instant the hold ended";
    EXPECT_EQ(vehicles(out[0]), (std::vector<std::string>{"cf1", "cf2"}));
    fleet.advance_to(20 * kS, out);
    EXPECT_EQ(out.size(), 1u) << "raised once";
}

TEST(FleetCorrelator, OneStationsNoisyUpdatesOfTwoVehiclesAreStationDegradedAfterItsOwnHold) {
    // The same onsets of station_lost and of station_noise on bs1: station_down after the 3 s
    // hold, station_degraded after its 1 s noise hold.
    FleetCorrelator fleet{FleetConfig{}};
    std::vector<FleetChange> out;
    for (const auto kind : {FaultKind::kStationLost, FaultKind::kStationNoise}) {
        fleet.on_fault(10 * kS, "cf1", kind, "bs1", true, out);
        fleet.on_fault(10 * kS + 500000, "cf2", kind, "bs1", true, out);
    }
    fleet.advance_to(11 * kS + 499999, out);
    EXPECT_TRUE(out.empty());
    fleet.advance_to(11 * kS + 500000, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].kind, FaultKind::kStationDegraded);
    EXPECT_EQ(out[0].subject, "bs1");
    EXPECT_EQ(out[0].t_us, 11 * kS + 500000);
    EXPECT_EQ(vehicles(out[0]), (std::vector<std::string>{"cf1", "cf2"}));
    EXPECT_EQ(out[0].covered[0].kind, FaultKind::kStationNoise);
    fleet.advance_to(13 * kS + 500000, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[1].kind, FaultKind::kStationDown) << "a cause of its own, with its own hold";
    // Noise that ended within its hold raises nothing.
    FleetCorrelator brief{FleetConfig{}};
    std::vector<FleetChange> none;
    brief.on_fault(10 * kS, "cf1", FaultKind::kStationNoise, "bs2", true, none);
    brief.on_fault(10 * kS + 200000, "cf2", FaultKind::kStationNoise, "bs2", true, none);
    brief.on_fault(11 * kS, "cf1", FaultKind::kStationNoise, "bs2", false, none);
    brief.advance_to(20 * kS, none);
    EXPECT_TRUE(none.empty());
}

TEST(FleetCorrelator, AStationLostForAMomentIsNoCause) {
    FleetCorrelator fleet{FleetConfig{}};
    std::vector<FleetChange> out;
    fleet.on_fault(10 * kS, "cf1", FaultKind::kStationLost, "bs1", true, out);
    fleet.on_fault(10 * kS + 500000, "cf2", FaultKind::kStationLost, "bs1", true, out);
    fleet.on_fault(13 * kS, "cf1", FaultKind::kStationLost, "bs1", false, out);  // seen again
    fleet.advance_to(20 * kS, out);
    EXPECT_TRUE(out.empty()) << "cf1 saw it again before the hold ended";
    // A third vehicle's loss within the window of cf2's: held from its onset on.
    fleet.on_fault(21 * kS, "cf3", FaultKind::kStationLost, "bs1", true, out);
    fleet.advance_to(23 * kS, out);
    EXPECT_TRUE(out.empty()) << "cf2's onset is 10.5 s before cf3's: out of the window";
    fleet.on_fault(21 * kS + 800000, "cf4", FaultKind::kStationLost, "bs1", true, out);
    fleet.advance_to(24 * kS + 800000, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 24 * kS + 800000);
    EXPECT_EQ(vehicles(out[0]), (std::vector<std::string>{"cf2", "cf3", "cf4"}));
}

TEST(FleetCorrelator, ACauseHoldsAtMostMaxVehicles) {
    Fixture f;
    for (int i = 0; i < FleetCorrelator::kMaxVehicles + 5; ++i) {
        f.lost(10 * kS + i, ("cf" + std::to_string(i)).c_str(), "bs1");
    }
    ASSERT_FALSE(f.out.empty());
    EXPECT_EQ(f.out.back().covered.size(), static_cast<std::size_t>(FleetCorrelator::kMaxVehicles));
}

}  // namespace
}  // namespace cfguard::core
