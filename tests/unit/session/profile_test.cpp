// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/profile.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <initializer_list>
#include <string>

namespace cfguard::gateway::session {
namespace {

using T = crtp::LogType;

// A log TOC as a vehicle would describe it: (full name, log type) in TOC order.
Toc toc_of(std::initializer_list<std::pair<const char*, T>> vars) {
    Toc toc;
    for (const auto& [full, type] : vars) {
        const std::string s(full);
        const auto dot = s.find('.');
        toc.entries.push_back({static_cast<std::uint16_t>(toc.entries.size()),
                               static_cast<std::uint8_t>(type), s.substr(0, dot),
                               s.substr(dot + 1)});
    }
    return toc;
}

// What the stock firmware of 2024-2025 logs of the profile (src/modules/src/estimator,
// supervisor.c, pm_stm32f4.c, stabilizer.c, sensors, power_distribution, lighthouse_core.c), in a
// scrambled order.
Toc stock_toc() {
    return toc_of({{"motor.m4", T::kUint16},
                   {"pm.vbat", T::kFloat},
                   {"stateEstimate.x", T::kFloat},
                   {"stateEstimate.y", T::kFloat},
                   {"stateEstimate.z", T::kFloat},
                   {"stateEstimate.vx", T::kFloat},
                   {"stateEstimate.vy", T::kFloat},
                   {"stateEstimate.vz", T::kFloat},
                   {"stateEstimate.roll", T::kFloat},
                   {"stateEstimate.pitch", T::kFloat},
                   {"stateEstimate.yaw", T::kFloat},
                   {"supervisor.info", T::kUint16},
                   {"sys.isFlying", T::kUint8},
                   {"sys.isTumbled", T::kUint8},
                   {"stabilizer.thrust", T::kFloat},
                   {"acc.x", T::kFloat},
                   {"acc.y", T::kFloat},
                   {"acc.z", T::kFloat},
                   {"gyro.x", T::kFloat},
                   {"gyro.y", T::kFloat},
                   {"gyro.z", T::kFloat},
                   {"motor.m1", T::kUint16},
                   {"motor.m2", T::kUint16},
                   {"motor.m3", T::kUint16},
                   {"lighthouse.bsReceive", T::kUint16},
                   {"lighthouse.rawAngle1ylh2", T::kFloat},
                   {"lighthouse.rawAngle0xlh2", T::kFloat},
                   {"lighthouse.rawAngle0ylh2", T::kFloat},
                   {"lighthouse.rawAngle1xlh2", T::kFloat},
                   {"kalman.varPX", T::kFloat},
                   {"kalman.varPY", T::kFloat},
                   {"kalman.varPZ", T::kFloat},
                   {"lighthouse.bsActive", T::kUint16}});
}

Toc without(Toc toc, std::initializer_list<std::string_view> names) {
    std::erase_if(toc.entries, [&](const TocEntry& e) {
        return std::find(names.begin(), names.end(), e.full_name()) != names.end();
    });
    for (std::size_t i = 0; i < toc.entries.size(); ++i) {
        toc.entries[i].id = static_cast<std::uint16_t>(i);
    }
    return toc;
}

const ProfileBlock* block(const TelemetryProfile& p, std::string_view name) {
    for (const auto& b : p.blocks) {
        if (b.spec.name == name) {
            return &b;
        }
    }
    return nullptr;
}

Coverage coverage_of(const std::vector<ConsumerCoverage>& all, std::string_view name) {
    for (const auto& c : all) {
        if (c.name == name) {
            return c.coverage;
        }
    }
    ADD_FAILURE() << "no coverage for " << name;
    return Coverage::kNone;
}

std::size_t bytes(const ProfileBlock& b) {
    std::size_t n = 0;
    for (const auto t : b.spec.fetch_as) {
        n += crtp::log_type_size(static_cast<std::uint8_t>(t));
    }
    return n;
}

TEST(TelemetryProfile, StockFirmwareGetsFourBlocksOfItsOwnVariables) {
    const auto p = telemetry_profile(stock_toc(), false);
    ASSERT_EQ(p.blocks.size(), 4u);
    const auto* state = block(p, "state");
    const auto* attitude = block(p, "attitude");
    const auto* imu = block(p, "imu");
    ASSERT_TRUE(state && attitude && imu);
    EXPECT_EQ(
        state->spec.variables,
        (std::vector<std::string>{"stateEstimate.x", "stateEstimate.y", "stateEstimate.z",
                                  "stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz"}));
    EXPECT_EQ(state->spec.period_ms, 10u);
    // supervisor.info is there, so the sys.* flags are not asked for.
    EXPECT_EQ(
        attitude->spec.variables,
        (std::vector<std::string>{"stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw",
                                  "supervisor.info", "pm.vbat", "stabilizer.thrust",
                                  "lighthouse.bsActive", "lighthouse.bsReceive"}));
    EXPECT_EQ(bytes(*attitude), 3u * 4 + 2 + 4 + 4 + 2 + 2) << "exactly one log packet";
    EXPECT_EQ(imu->spec.variables,
              (std::vector<std::string>{"acc.x", "acc.y", "acc.z", "gyro.x", "gyro.y", "gyro.z",
                                        "motor.m1", "motor.m2", "motor.m3", "motor.m4"}));
    EXPECT_EQ(imu->spec.period_ms, 2u);
    // Gyro fetched as half floats so that the block is one packet: 3x4 + 3x2 + 4x2.
    EXPECT_EQ(imu->spec.fetch_as[3], T::kFp16);
    EXPECT_EQ(bytes(*imu), 26u);
    EXPECT_TRUE(p.missing.empty());
    EXPECT_FALSE(p.raw_acc);
    // The stock residual's angles beside the position variance, as half floats: 4x4 + 3x2.
    const auto* lighthouse = block(p, "lighthouse");
    ASSERT_NE(lighthouse, nullptr);
    EXPECT_EQ(lighthouse->spec.variables,
              (std::vector<std::string>{"lighthouse.rawAngle0xlh2", "lighthouse.rawAngle0ylh2",
                                        "lighthouse.rawAngle1xlh2", "lighthouse.rawAngle1ylh2",
                                        "kalman.varPX", "kalman.varPY", "kalman.varPZ"}));
    EXPECT_EQ(lighthouse->spec.fetch_as[4], T::kFp16);
    EXPECT_EQ(bytes(*lighthouse), 22u);
    EXPECT_EQ(lighthouse->spec.period_ms, 10u);
    EXPECT_DOUBLE_EQ(p.packets_per_s(), 100.0 + 100.0 + 500.0 + 100.0);
    // The role of each value follows its variable.
    EXPECT_EQ(attitude->fields[3], Field::kSupervisor);
    EXPECT_EQ(imu->fields[6], Field::kM1);
    ASSERT_EQ(imu->consumers.size(), imu->fields.size());
    EXPECT_EQ(imu->consumers[6], kUnbalance) << "a refused block says who goes without it";
}

TEST(TelemetryProfile, StockCoverageSaysWhatRunsWithoutTheExtension) {
    const auto c = coverage(telemetry_profile(stock_toc(), false), 0);
    EXPECT_EQ(coverage_of(c, "residual"), Coverage::kPartial) << "the sweep channel, on the host";
    EXPECT_EQ(coverage_of(c, "outage"), Coverage::kPartial) << "total outages from bsActive";
    EXPECT_EQ(coverage_of(c, "deck"), Coverage::kPartial);
    EXPECT_EQ(coverage_of(c, "unbalance"), Coverage::kPartial);
    EXPECT_EQ(coverage_of(c, "arbiter"), Coverage::kLive);
    EXPECT_EQ(coverage_of(c, "velocity_observer"), Coverage::kNone);
}

TEST(TelemetryProfile, EveryStockCoverageDetailFitsTheCapabilityTopic) {
    // DetectorCoverage.detail is a string<127> (idl/telemetry.idl).
    for (const auto& c : coverage(telemetry_profile(stock_toc(), false), 0)) {
        EXPECT_LE(c.detail.size(), 127u) << c.name << ": " << c.detail;
    }
}

TEST(TelemetryProfile, TheLighthouseBitFieldsMakeTheStockOutagePartlyLive) {
    const auto p = telemetry_profile(stock_toc(), false);
    EXPECT_EQ(coverage_of(coverage(p, 0), "outage"), Coverage::kPartial);
    EXPECT_EQ(coverage_of(coverage(p, 2), "outage"), Coverage::kLive);
    // Without them a stock vehicle's outages go unseen; the extension does not need them.
    const auto without_lighthouse = telemetry_profile(
        without(stock_toc(), {"lighthouse.bsActive", "lighthouse.bsReceive"}), false);
    EXPECT_EQ(without_lighthouse.missing.size(), 2u);
    EXPECT_EQ(coverage_of(coverage(without_lighthouse, 0), "outage"), Coverage::kNone);
    EXPECT_EQ(coverage_of(coverage(without_lighthouse, 2), "outage"), Coverage::kLive);
}

TEST(TelemetryProfile, TheExtensionsVariablesAreTakenOverTheStockOnes) {
    Toc t = stock_toc();
    for (const char* v : {"accRawX", "accRawY", "accRawZ"}) {
        t.entries.push_back({static_cast<std::uint16_t>(t.entries.size()),
                             static_cast<std::uint8_t>(T::kFloat), "cfguard", v});
    }
    t.entries.push_back({static_cast<std::uint16_t>(t.entries.size()),
                         static_cast<std::uint8_t>(T::kUint8), "cfguard", "decks"});
    const auto p = telemetry_profile(t, true);
    ASSERT_EQ(p.blocks.size(), 4u);
    EXPECT_EQ(block(p, "lighthouse"), nullptr) << "the innovation stream says more";
    EXPECT_EQ(block(p, "imu")->spec.variables[0], "cfguard.accRawX");
    EXPECT_TRUE(p.raw_acc);
    ASSERT_NE(block(p, "decks"), nullptr);
    EXPECT_EQ(block(p, "decks")->spec.period_ms, 500u);
    EXPECT_DOUBLE_EQ(p.packets_per_s(), 702.0);
    for (const auto& c : coverage(p, 2)) {
        EXPECT_EQ(c.coverage, Coverage::kLive) << c.name << ": " << c.detail;
    }
}

TEST(TelemetryProfile, AMissingBatteryVoltageBlindsNoDetector) {
    // The 2024.04 SITL firmware has no pm group.
    const auto p = telemetry_profile(without(stock_toc(), {"pm.vbat"}), false);
    ASSERT_EQ(p.missing.size(), 1u);
    EXPECT_EQ(p.missing[0].variable, "pm.vbat");
    EXPECT_EQ(p.missing[0].why, "not in the log TOC");
    EXPECT_EQ(p.missing[0].consumers, kTelemetry);
    EXPECT_FALSE(p.has(Field::kVbat));
    EXPECT_EQ(block(p, "attitude")->spec.variables.size(), 7u);
    const auto c = coverage(p, 0);
    EXPECT_EQ(coverage_of(c, "arbiter"), Coverage::kLive);
    EXPECT_EQ(coverage_of(c, "unbalance"), Coverage::kPartial);
}

TEST(TelemetryProfile, WithoutSupervisorInfoTheSysFlagsStandIn) {
    const auto p = telemetry_profile(without(stock_toc(), {"supervisor.info"}), false);
    ASSERT_EQ(p.missing.size(), 1u);
    EXPECT_EQ(p.missing[0].consumers, kTelemetry) << "only the bit field's other bits are lost";
    const auto with_extension = coverage(p, 2);
    EXPECT_EQ(coverage_of(with_extension, "outage"), Coverage::kLive);
    EXPECT_EQ(coverage_of(with_extension, "arbiter"), Coverage::kLive);
    EXPECT_TRUE(p.has(Field::kIsFlying));
    EXPECT_TRUE(p.has(Field::kIsTumbled));
    const auto& vars = block(p, "attitude")->spec.variables;
    EXPECT_NE(std::find(vars.begin(), vars.end(), "sys.isFlying"), vars.end());
    // And without either, the outage detector (with the extension) loses its flying gate.
    const auto none = telemetry_profile(
        without(stock_toc(), {"supervisor.info", "sys.isFlying", "sys.isTumbled"}), false);
    ASSERT_EQ(none.missing.size(), 1u);
    EXPECT_EQ(none.missing[0].variable, "supervisor.info");
    const auto c = coverage(none, 2);
    EXPECT_EQ(coverage_of(c, "outage"), Coverage::kNone);
    EXPECT_EQ(coverage_of(c, "arbiter"), Coverage::kPartial);
    EXPECT_EQ(coverage_of(c, "residual"), Coverage::kLive);
}

TEST(TelemetryProfile, NoMotorsMeansNoUnbalanceAndTheImuBlockStillRuns) {
    const auto p = telemetry_profile(
        without(stock_toc(), {"motor.m1", "motor.m2", "motor.m3", "motor.m4"}), false);
    EXPECT_EQ(p.missing.size(), 4u);
    EXPECT_EQ(block(p, "imu")->spec.variables.size(), 6u);
    EXPECT_EQ(coverage_of(coverage(p, 0), "unbalance"), Coverage::kNone);
}

TEST(TelemetryProfile, AVariableOfAnUnknownTypeIsMissingNotFatal) {
    Toc t = stock_toc();
    for (auto& e : t.entries) {
        if (e.full_name() == "stabilizer.thrust") {
            e.type = 0x0B;  // no log type has this code
        }
    }
    const auto p = telemetry_profile(t, false);
    ASSERT_EQ(p.missing.size(), 1u);
    EXPECT_EQ(p.missing[0].variable, "stabilizer.thrust");
    EXPECT_EQ(p.missing[0].why, "of an unknown log type");
    EXPECT_EQ(coverage_of(coverage(p, 0), "arbiter"), Coverage::kPartial);
}

TEST(TelemetryProfile, AnEmptyTocGivesNoBlockAndNamesEverything) {
    const auto p = telemetry_profile(Toc{}, true);
    EXPECT_TRUE(p.blocks.empty());
    // 6 state, roll/pitch/yaw, supervisor.info, pm.vbat, thrust, bsActive and bsReceive, 3 acc,
    // 3 gyro, 4 motors; without the innovation stream also 4 angles and 3 variances.
    EXPECT_EQ(p.missing.size(), 6u + 3 + 1 + 1 + 1 + 2 + 3 + 3 + 4);
    EXPECT_EQ(p.packets_per_s(), 0.0);
    EXPECT_EQ(telemetry_profile(Toc{}, false).missing.size(), p.missing.size() + 4 + 3);
}

TEST(TelemetryProfile, WithoutTheLoggedAnglesAStockVehicleHasNoResidual) {
    const auto p = telemetry_profile(
        without(stock_toc(), {"lighthouse.rawAngle0xlh2", "lighthouse.rawAngle0ylh2",
                              "lighthouse.rawAngle1xlh2", "lighthouse.rawAngle1ylh2"}),
        false);
    ASSERT_EQ(p.missing.size(), 4u);
    EXPECT_EQ(p.missing[0].variable, "lighthouse.rawAngle0xlh2");
    EXPECT_EQ(p.missing[0].consumers, kResidual);
    EXPECT_EQ(coverage_of(coverage(p, 0), "residual"), Coverage::kNone);
}

TEST(TelemetryProfile, ConsumerNamesReadAsASentence) {
    EXPECT_EQ(consumer_names(kOutage | kArbiter), "outage, arbiter");
    EXPECT_EQ(consumer_names(kTelemetry), "the telemetry samples");
    EXPECT_EQ(consumer_names(kArbiter | kTelemetry), "arbiter and the telemetry samples");
}

TEST(TelemetryProfile, DroppingTheStockResidualTakesItsBlockAndSaysWhy) {
    auto p = telemetry_profile(stock_toc(), false);
    drop_stock_residual(p, "no Lighthouse deck");
    EXPECT_EQ(block(p, "lighthouse"), nullptr);
    EXPECT_EQ(p.blocks.size(), 3u);
    ASSERT_EQ(p.missing.size(), 7u);
    EXPECT_EQ(p.missing[0].why, "no Lighthouse deck");
    EXPECT_FALSE(p.has(Field::kVarPZ));
    EXPECT_DOUBLE_EQ(p.packets_per_s(), 700.0);
    EXPECT_EQ(coverage_of(coverage(p, 0), "residual"), Coverage::kNone);
    EXPECT_EQ(coverage_of(coverage(p, 0), "outage"), Coverage::kPartial) << "bsActive stays";
}

// The watched variables ride in their own 10 Hz blocks, by name: as many as their TOC types
// need (26 bytes a packet), what the TOC lacks is missing with who goes without it.
TEST(TelemetryProfile, WatchedVariablesGetBlocksOfTheirOwn) {
    Toc toc = stock_toc();
    for (const auto& [name, type] :
         std::initializer_list<std::pair<const char*, T>>{{"range.zrange", T::kUint16},
                                                          {"user.a", T::kFloat},
                                                          {"user.b", T::kFloat},
                                                          {"user.c", T::kFloat},
                                                          {"user.d", T::kFloat},
                                                          {"user.e", T::kFloat},
                                                          {"user.f", T::kFloat}}) {
        const std::string full(name);
        toc.entries.push_back({static_cast<std::uint16_t>(toc.entries.size()),
                               static_cast<std::uint8_t>(type), full.substr(0, full.find('.')),
                               full.substr(full.find('.') + 1)});
    }
    auto p = telemetry_profile(toc, false);
    const double before = p.packets_per_s();
    add_watched(p, toc,
                {{"range.zrange", kDeck},
                 {"pm.vbat", kUserRules},
                 {"user.a", kUserRules},
                 {"user.b", kUserRules},
                 {"user.c", kUserRules},
                 {"user.d", kUserRules},
                 {"user.e", kUserRules},
                 {"user.f", kUserRules},
                 {"nope.x", kUserRules}},
                1000.0, 0.0);
    // 2 + 4 + 4 x 5 = 26 bytes in the first block; user.f in a second.
    const auto* values = block(p, "values");
    const auto* values2 = block(p, "values2");
    ASSERT_TRUE(values && values2);
    EXPECT_EQ(values->spec.variables,
              (std::vector<std::string>{"range.zrange", "pm.vbat", "user.a", "user.b", "user.c",
                                        "user.d", "user.e"}));
    EXPECT_EQ(bytes(*values), 26u);
    EXPECT_EQ(values2->spec.variables, (std::vector<std::string>{"user.f"}));
    EXPECT_EQ(values->spec.period_ms, 100u);
    EXPECT_TRUE(values->watched());
    EXPECT_FALSE(block(p, "state")->watched());
    EXPECT_EQ(values->consumers[0], kDeck);
    EXPECT_DOUBLE_EQ(p.packets_per_s(), before + 20.0);
    ASSERT_EQ(p.missing.size(), 1u);
    EXPECT_EQ(p.missing[0].variable, "nope.x");
    EXPECT_EQ(p.missing[0].why, "not in the log TOC");
    EXPECT_EQ(consumer_names(p.missing[0].consumers), "the user rules");
}

// The stock profile costs 800 packets/s; with 190 reserved, one 10 Hz block fits in 1000 and a
// second does not: its variable is refused, never a detector's.
TEST(TelemetryProfile, AWatchedBlockBeyondTheBudgetIsRefused) {
    Toc toc = stock_toc();
    auto p = telemetry_profile(toc, false);
    ASSERT_DOUBLE_EQ(p.packets_per_s(), 800.0);
    std::vector<WatchedVariable> w;
    for (const char* v :
         {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.vx",
          "stateEstimate.vy", "stateEstimate.vz", "stateEstimate.roll"}) {
        w.push_back({v, kUserRules});
    }
    add_watched(p, toc, w, 1000.0, 190.0);
    const auto* values = block(p, "values");
    ASSERT_NE(values, nullptr);
    EXPECT_EQ(values->spec.variables.size(), 6u) << "six floats fill a packet";
    EXPECT_EQ(block(p, "values2"), nullptr);
    ASSERT_EQ(p.missing.size(), 1u);
    EXPECT_EQ(p.missing[0].variable, "stateEstimate.roll");
    EXPECT_NE(p.missing[0].why.find("over the link's budget"), std::string::npos)
        << p.missing[0].why;
    EXPECT_DOUBLE_EQ(p.packets_per_s(), 810.0);
}

// A stock vehicle's deck coverage names the deck variables it watches.
TEST(TelemetryProfile, AWatchedRangerMakesTheStockDeckCheckSeeALostFlowDeck) {
    Toc toc = stock_toc();
    toc.entries.push_back(
        {static_cast<std::uint16_t>(toc.entries.size()), 0x02, "range", "zrange"});
    auto p = telemetry_profile(toc, false);
    add_watched(p, toc, {{"range.zrange", kDeck}}, 1000.0, 0.0);
    for (const auto& c : coverage(p, 0)) {
        if (c.name == "deck") {
            EXPECT_EQ(c.coverage, Coverage::kPartial);
            EXPECT_NE(c.detail.find("range.zrange"), std::string::npos) << c.detail;
            EXPECT_LE(c.detail.size(), 127u);
        }
    }
}

}  // namespace
}  // namespace cfguard::gateway::session
