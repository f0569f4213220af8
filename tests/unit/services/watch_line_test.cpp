// SPDX-License-Identifier: Apache-2.0
// cfguard watch's status line says what is known: an estimate without positions is marked as
// one, and a landed vehicle shows where it came down instead of its estimate's drift.
#include <gtest/gtest.h>

#include "dds_tools.hpp"

namespace cfguard::svc {
namespace {

WatchVehicle flying_at(float z) {
    WatchVehicle v;
    v.flew = true;
    v.flying = true;
    v.t_us = 12'000'000;
    v.z = z;
    return v;
}

TEST(WatchLine, AVehicleWithPositionsShowsItsAltitude) {
    EXPECT_EQ(watch_status_line("nominal", flying_at(0.51f), 12.0),
              "  12.0 s  nominal     flying    z  0.51 m  faults -              action none (-)");
}

TEST(WatchLine, AnEstimateWithoutPositionsIsMarkedWithHowLongItHasHadNone) {
    WatchVehicle v = flying_at(3.62f);
    v.t_us = 23'000'000;
    v.positions_lost_t_us = 8'100'000;  // the outage fault, 14.9 s before this state
    v.faults["scalar_freq"] = true;
    v.action = "descent";
    v.phase = "descent";
    EXPECT_EQ(
        watch_status_line("dark", v, 23.0),
        "  23.0 s  dark        flying    z ~3.62 m (no positions 15 s)  faults scalar_freq    "
        "action descent (descent)");
}

TEST(WatchLine, ALandedVehicleShowsWhereItCameDownNotItsDrift) {
    WatchVehicle v = flying_at(3.62f);
    v.flying = false;
    v.landed_t_us = 10'900'000;
    v.touchdown = {0.31f, -0.2f};
    v.touchdown_estimated = true;  // it landed blind: the place is its estimate's
    v.positions_lost_t_us = 8'100'000;
    EXPECT_EQ(watch_status_line("dark", v, 30.0),
              "  30.0 s  dark        landed    at ~(0.31, -0.20) m  faults -              action "
              "none (-)");
    v.touchdown_estimated = false;
    EXPECT_NE(watch_status_line("dark", v, 30.0).find("landed    at (0.31, -0.20) m"),
              std::string::npos);
}

TEST(WatchLine, ARadioLinkAndARelayClientAreShown) {
    WatchVehicle v = flying_at(0.5f);
    v.quality = 0.9f;
    v.rssi_dbm = -45.0f;
    v.up_pps = 160.0;
    v.down_pps = 702.4;
    v.client = true;
    v.client_held = 12;
    const std::string line = watch_status_line("cf1", v, 1.0);
    EXPECT_NE(line.find("  link 90 % -45 dBm 160/702 pkt/s  client (12 held)"), std::string::npos)
        << line;
}

}  // namespace
}  // namespace cfguard::svc
