// SPDX-License-Identifier: Apache-2.0
// The Table 5.1 scenarios through the detectors in process: nominal cells raise nothing, every
// noisy cell a run-test fault soon after the crossing of y = 1.7 m.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cfguard/core/detector_engine.hpp"
#include "cfguard/sim/simulator.hpp"
#include "sweep_update_line.hpp"

namespace cfguard::gateway::sim {
namespace {

Scenario load(const std::string& name) {
    std::ifstream f(std::string(CFGUARD_SOURCE_DIR) + "/config/scenarios/" + name);
    std::ostringstream s;
    s << f.rdbuf();
    const auto r = parse_scenario(s.str());
    EXPECT_TRUE(r.scenario) << name << ": " << r.error.pointer << " " << r.error.reason;
    return r.scenario.value_or(Scenario{});
}

struct Outcome {
    std::optional<double> first_fault_s;
    std::optional<double> noise_from_s;
    double speed_at_noise_mps = 0.0;
};

// Flies the scenario and feeds every update and state line to the detectors.
Outcome fly_and_detect(const std::string& name) {
    const Scenario s = load(name);
    Simulator sim(s, s.seed);
    core::DetectorEngine engine(core::default_detector_config());
    std::vector<core::DetectionEvent> events;
    Outcome o;
    std::ostringstream telemetry;
    std::ostringstream truth;
    while (sim.t_us() < static_cast<std::int64_t>(s.duration_s * 1e6)) {
        telemetry.str("");
        truth.str("");
        sim.step(&telemetry, &truth);
        if (!o.noise_from_s && truth.str().find("sweep_noise") != std::string::npos) {
            o.noise_from_s = static_cast<double>(sim.t_us()) / 1e6;
            o.speed_at_noise_mps = sim.quadrotor().state().vel_mps.head<2>().norm();
        }
        std::istringstream lines(telemetry.str());
        std::string line;
        while (std::getline(lines, line)) {
            long long t = 0;
            char channel[16] = {};
            double eps = 0.0;
            double var = 0.0;
            int bs = 0;
            events.clear();
            if (const auto u = test::sweep_update_line(line)) {
                engine.process(core::UpdateSample{u->t_us, "cf1", "sweep", u->innovation,
                                                  u->variance, std::nullopt},
                               events);
            } else if (std::sscanf(line.c_str(),
                                   R"({"t_us":%lld,"vehicle":"cf1","type":"update","channel":")"
                                   R"(%15[a-z]","basestation":%d,"innovation":%lf,)"
                                   R"("variance":%lf})",
                                   &t, channel, &bs, &eps, &var) == 5) {
                engine.process(core::UpdateSample{t, "cf1", channel, eps, var, std::nullopt},
                               events);
            }
            for (const auto& e : events) {
                if (e.type == core::EventType::kFault && e.active && !o.first_fault_s) {
                    o.first_fault_s = static_cast<double>(e.t_us) / 1e6;
                }
            }
        }
    }
    return o;
}

TEST(Thesis51, NominalCellsRaiseNoFault) {
    for (const char* n : {"thesis-5.1-nominal-default.json", "thesis-5.1-nominal-highspeed.json"}) {
        EXPECT_FALSE(fly_and_detect(n).first_fault_s) << n;
    }
}

TEST(Thesis51, NoisyCellsAreDetectedAfterTheCrossingAtTheProfileSpeed) {
    for (const char* prof : {"default", "highspeed"}) {
        for (const char* cell : {"4sigma", "6sigma", "8sigma"}) {
            const std::string n = std::string("thesis-5.1-") + cell + "-" + prof + ".json";
            const Outcome o = fly_and_detect(n);
            ASSERT_TRUE(o.noise_from_s) << n;
            // Thesis 5.1: about 0.7 m/s (default) and 2.4 m/s (high speed) at the crossing.
            EXPECT_NEAR(o.speed_at_noise_mps, std::string(prof) == "default" ? 0.7 : 2.4, 0.2) << n;
            ASSERT_TRUE(o.first_fault_s) << n;
            EXPECT_GE(*o.first_fault_s, *o.noise_from_s) << n;
            EXPECT_LT(*o.first_fault_s - *o.noise_from_s, 6.1) << n;  // thesis' slowest cell
        }
    }
}

Scenario hover_with(FaultInjection f) {
    Scenario s;
    s.duration_s = 20.0;
    s.seed = 2;
    s.faults.push_back(f);
    return s;
}

TEST(LighthouseFaults, PartialOutageLeavesTheOtherStationsUpdates) {
    FaultInjection f;
    f.type = FaultInjection::Type::kPartialOutage;
    f.basestation = 1;
    f.at_s = 10.0;
    Simulator sim(hover_with(f), 2);
    std::ostringstream telemetry;
    std::ostringstream truth;
    sim.run(telemetry, truth);
    const std::string t = telemetry.str();
    const auto tail = t.substr(t.find(R"({"t_us":10020000,)"));
    EXPECT_EQ(tail.find(R"("basestation":1)"), std::string::npos);
    EXPECT_NE(tail.find(R"("channel":"sweep","sensor":0,"basestation":0)"), std::string::npos);
}

TEST(LighthouseFaults, SweepNoiseOnOneStationLeavesTheOtherStationsSweepsAlone) {
    // 8 sigma_R on station 1's sweeps from 10 s (a reflection): its updates' mean NIS grows
    // towards 1 + 64, station 0's stays near 1, the nominal chi-square mean.
    FaultInjection f;
    f.type = FaultInjection::Type::kSweepNoise;
    f.sigma_multiple = 8.0;
    f.basestation = 1;
    f.at_s = 10.0;
    Simulator sim(hover_with(f), 2);
    std::ostringstream telemetry;
    std::ostringstream truth;
    sim.run(telemetry, truth);
    std::array<double, 2> sum{};
    std::array<int, 2> n{};
    std::istringstream lines(telemetry.str());
    std::string line;
    while (std::getline(lines, line)) {
        if (const auto u = test::sweep_update_line(line);
            u && u->t_us >= 11000000 && (u->basestation == 0 || u->basestation == 1)) {
            sum[static_cast<std::size_t>(u->basestation)] += u->nis();
            ++n[static_cast<std::size_t>(u->basestation)];
        }
    }
    ASSERT_GT(n[0], 1000);
    ASSERT_GT(n[1], 1000);
    const double station0 = sum[0] / n[0];
    const double station1 = sum[1] / n[1];
    EXPECT_LT(station0, 3.0);
    EXPECT_GT(station1, 10.0 * station0);
    // Named in a scenario: station 0 or 1, as for a partial outage.
    const auto r = parse_scenario(
        R"({"faults": [{"type": "sweep_noise", "at_s": 1, "sigma_multiple": 8, "basestation": 1}]})");
    ASSERT_TRUE(r.scenario) << r.error.pointer << ": " << r.error.reason;
    EXPECT_EQ(r.scenario->faults[0].basestation, 1);
    EXPECT_EQ(
        parse_scenario(R"({"faults": [{"type": "sweep_noise", "at_s": 1, "sigma_multiple": 8}]})")
            .scenario->faults[0]
            .basestation,
        -1)
        << "every station's, unless named";
    EXPECT_EQ(
        parse_scenario(
            R"({"faults": [{"type": "sweep_noise", "at_s": 1, "sigma_multiple": 8, "basestation": 2}]})")
            .error.pointer,
        "/faults/0/basestation");
}

TEST(LighthouseFaults, AStationHiddenFromTheVehicleNeverReachesItsDeck) {
    const Scenario s = load("hover-station0-only.json");
    ASSERT_TRUE(s.occlusion.stations[1]);
    Simulator sim(s, s.seed);
    std::ostringstream telemetry;
    std::ostringstream truth;
    bool station1_in_use = false;
    while (sim.t_us() < 12000000) {
        sim.step(&telemetry, nullptr);
        station1_in_use = station1_in_use || (sim.basestations_active() & 0b10) != 0;
    }
    EXPECT_FALSE(station1_in_use) << "stock firmware's bsActive would show station 1";
    const std::string t = telemetry.str();
    EXPECT_EQ(t.find(R"("basestation":1)"), std::string::npos);
    EXPECT_NE(t.find(R"("channel":"sweep","sensor":0,"basestation":0)"), std::string::npos);
    EXPECT_FALSE(sim.summary().crashed);  // station 0 alone flies it
}

TEST(LighthouseFaults, HidingBothStationsOrAnUnknownOneIsAnError) {
    for (const char* stations : {"[0, 1]", "[2]", "[-1]", "1", "[\"1\"]"}) {
        const auto r =
            parse_scenario(std::string(R"({"occlusion": {"stations": )") + stations + "}}");
        EXPECT_FALSE(r.scenario) << stations;
        EXPECT_EQ(r.error.pointer, "/occlusion/stations") << stations;
    }
    const auto none = parse_scenario(R"({"occlusion": {"stations": []}})");
    ASSERT_TRUE(none.scenario);
    EXPECT_FALSE(none.scenario->occlusion.stations[0] || none.scenario->occlusion.stations[1]);
}

TEST(LighthouseFaults, HeadingNoiseRaisesHeadingNis) {
    FaultInjection f;
    f.type = FaultInjection::Type::kHeadingNoise;
    f.sigma_multiple = 6.0;
    f.at_s = 10.0;
    Simulator sim(hover_with(f), 2);
    std::ostringstream telemetry;
    std::ostringstream truth;
    sim.run(telemetry, truth);
    std::istringstream in(telemetry.str());
    std::string line;
    double sum = 0.0;
    int n = 0;
    while (std::getline(in, line)) {
        long long t = 0;
        int bs = 0;
        double eps = 0.0;
        double s = 0.0;
        if (std::sscanf(line.c_str(),
                        R"({"t_us":%lld,"vehicle":"cf1","type":"update","channel":"heading",)"
                        R"("basestation":%d,"innovation":%lf,"variance":%lf})",
                        &t, &bs, &eps, &s) == 4 &&
            t > 10500000) {
            sum += eps * eps / s;
            ++n;
        }
    }
    EXPECT_GT(sum / n, 10.0);  // nominal ~1; with 6 sigma about 1 + 36 less what the EKF absorbs
}

}  // namespace
}  // namespace cfguard::gateway::sim
