// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/simulator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "cfguard/core/unbalance_ekf.hpp"

namespace cfguard::gateway::sim {
namespace {

using ::testing::HasSubstr;

const std::string kScenarios = std::string(CFGUARD_SOURCE_DIR) + "/config/scenarios/";

Scenario load(const std::string& name) {
    std::ifstream f(kScenarios + name);
    std::ostringstream s;
    s << f.rdbuf();
    const auto r = parse_scenario(s.str());
    EXPECT_TRUE(r.scenario) << name << ": " << r.error.pointer << " " << r.error.reason;
    return r.scenario.value_or(Scenario{});
}

TEST(Simulator, HoverMotorsMatchInverseOfThrustCurveAndHoldPosition) {
    Simulator sim(load("hover.json"), 1);
    std::ostringstream telemetry;
    std::ostringstream truth;
    double pwm_sum = 0.0;
    double err2 = 0.0;
    int n = 0;
    while (sim.t_us() < 30000000) {
        sim.step(nullptr, nullptr);
        if (sim.t_us() > 10000000) {
            const auto& m = sim.quadrotor().pwm();
            pwm_sum += (m[0] + m[1] + m[2] + m[3]) / 4.0;
            err2 += (sim.quadrotor().state().pos_m - Eigen::Vector3d(0, 0, 1)).squaredNorm();
            ++n;
        }
    }
    // A quarter of 34 g on each motor through the inverse of (3.13): D = 48.66 k.
    const double expected =
        (-9.44e-5 + std::sqrt(9.44e-5 * 9.44e-5 + 4.0 * 1.65e-9 * 8.5)) / (2.0 * 1.65e-9);
    EXPECT_NEAR(pwm_sum / n, expected, 0.05 * expected);
    EXPECT_LT(std::sqrt(err2 / n), 0.05);
    EXPECT_FALSE(sim.summary().crashed);
}

TEST(Simulator, SameSeedSameBytesOtherSeedOtherNoise) {
    const Scenario s = load("hover.json");
    const auto run = [&s](std::uint64_t seed) {
        Simulator sim(s, seed);
        std::ostringstream telemetry;
        std::ostringstream truth;
        sim.run(telemetry, truth, 3.0);
        return telemetry.str() + truth.str();
    };
    EXPECT_EQ(run(5), run(5));
    EXPECT_NE(run(5), run(6));
}

TEST(Simulator, WritesTheInputFormatOfTheCommandsAtTheirRates) {
    Simulator sim(load("hover.json"), 1);
    std::ostringstream telemetry;
    std::ostringstream truth;
    Simulator::write_truth_header(truth);
    sim.run(telemetry, truth, 1.0);
    const std::string t = telemetry.str();
    const auto count = [&t](const char* what) {
        std::size_t n = 0;
        for (auto p = t.find(what); p != std::string::npos; p = t.find(what, p + 1)) {
            ++n;
        }
        return n;
    };
    EXPECT_EQ(count(R"("type":"state")"), 100u);          // 100 Hz
    EXPECT_EQ(count(R"("type":"imu")"), 500u);            // 500 Hz
    EXPECT_EQ(count(R"("type":"decks","count":2)"), 2u);  // 2 Hz
    EXPECT_THAT(truth.str(),
                HasSubstr("t_us,x,y,z,vx,vy,vz,qw,qx,qy,qz,m1,m2,m3,m4,phase,fault\n"));
    // The supervisor's boot sequence (reference §7.3 with auto-arm) is in the phase column.
    EXPECT_THAT(truth.str(), HasSubstr(",ready_to_fly,none\n"));
    EXPECT_THAT(truth.str(), HasSubstr(",flying,none\n"));
}

TEST(Simulator, DeckDetachDropsTheCount) {
    Scenario s = load("hover.json");
    FaultInjection detach;
    detach.type = FaultInjection::Type::kDeckDetach;
    detach.at_s = 0.6;
    s.faults.push_back(detach);
    Simulator sim(s, 1);
    std::ostringstream telemetry;
    std::ostringstream truth;
    sim.run(telemetry, truth, 1.0);
    EXPECT_THAT(telemetry.str(),
                HasSubstr(R"({"t_us":500000,"vehicle":"cf1","type":"decks","count":2})"));
    EXPECT_THAT(telemetry.str(),
                HasSubstr(R"({"t_us":1000000,"vehicle":"cf1","type":"decks","count":1})"));
    EXPECT_THAT(truth.str(), HasSubstr(",deck_detach\n"));
}

// The Flow deck's ranger: the height in mm, moving with its noise while the deck is on; once
// the deck is lost (the second boot deck goes first) it holds its last reading, as the
// firmware's ranger task does waiting for a device that is gone.
TEST(Simulator, TheRangerFollowsTheHeightAndFreezesWhenTheFlowDeckIsLost) {
    Scenario s = load("hover.json");
    FaultInjection detach;
    detach.type = FaultInjection::Type::kDeckDetach;
    detach.at_s = 4.0;
    s.faults.push_back(detach);
    Simulator sim(s, 1);
    std::set<double> readings;
    while (sim.t_us() < 4000000) {
        sim.step(nullptr, nullptr);
        if (sim.t_us() > 3000000) {
            readings.insert(sim.range_mm());
        }
    }
    // Hovering at 1 m from 2.5 s: a second of readings near 1015 mm, most of them different.
    EXPECT_GT(readings.size(), 10u);
    EXPECT_NEAR(*readings.begin(), 1015.0, 60.0);
    EXPECT_NEAR(*readings.rbegin(), 1015.0, 60.0);
    sim.step(nullptr, nullptr);
    const double frozen = sim.range_mm();
    while (sim.t_us() < 6000000) {
        sim.step(nullptr, nullptr);
        ASSERT_EQ(sim.range_mm(), frozen) << "at " << sim.t_us() << " us";
    }
    // Without a Flow deck at boot it reads 0, as the firmware's range array starts.
    Scenario one = load("hover.json");
    one.decks = 1;
    Simulator lighthouse_only(one, 1);
    while (lighthouse_only.t_us() < 3000000) {
        lighthouse_only.step(nullptr, nullptr);
        ASSERT_EQ(lighthouse_only.range_mm(), 0.0);
    }
}

// The Lighthouse deck lost in flight: no sweep reaches the estimator, and the station maps keep
// what they said when it went (the firmware refreshes them only while the deck's frames come).
TEST(Simulator, ALostLighthouseDeckStopsTheSweepsAndFreezesTheStationMaps) {
    Scenario s = load("hover.json");
    s.decks = 1;
    FaultInjection detach;
    detach.type = FaultInjection::Type::kDeckDetach;
    detach.at_s = 4.0;
    s.faults.push_back(detach);
    Simulator sim(s, 1);
    while (sim.t_us() < 3990000) {
        sim.step(nullptr, nullptr);
    }
    EXPECT_EQ(sim.basestations_active(), 0b11);
    EXPECT_FALSE(sim.lighthouse_deck_lost());
    while (sim.t_us() < 6000000) {
        sim.step(nullptr, nullptr);
        if (sim.t_us() > 4001000) {
            ASSERT_TRUE(sim.updates().empty()) << "at " << sim.t_us();
            ASSERT_EQ(sim.basestations_active(), 0b11) << "at " << sim.t_us();
        }
    }
    EXPECT_TRUE(sim.lighthouse_deck_lost());
}

TEST(Simulator, BatterySagLowersTheVoltageByItsVolts) {
    const auto r =
        parse_scenario(R"({"faults": [{"type": "battery_sag", "at_s": 1.0, "volts": 0.7}]})");
    ASSERT_TRUE(r.scenario) << r.error.reason;
    Simulator sim(*r.scenario, 1);
    while (sim.t_us() < 900000) {
        sim.step(nullptr, nullptr);
    }
    EXPECT_EQ(sim.battery_sag_v(), 0.0);
    while (sim.t_us() < 1100000) {
        sim.step(nullptr, nullptr);
    }
    EXPECT_DOUBLE_EQ(sim.battery_sag_v(), 0.7);
    EXPECT_EQ(parse_scenario(R"({"faults": [{"type": "battery_sag", "at_s": 1}]})").error.pointer,
              "/faults/0/volts");
    EXPECT_EQ(parse_scenario(R"({"faults": [{"type": "battery_sag", "at_s": 1, "volts": 5}]})")
                  .error.pointer,
              "/faults/0/volts");
}

TEST(Simulator, AUserCounterIsNamedAsALogTocNamesAVariable) {
    for (const char* bad : {"counter", ".counter", "user.", "a.b.c"}) {
        const auto r = parse_scenario(std::string(R"({"user_counter": ")") + bad + "\"}");
        EXPECT_FALSE(r.scenario) << bad;
        EXPECT_EQ(r.error.pointer, "/user_counter") << bad;
    }
    const auto r = parse_scenario(R"({"user_counter": "user.counter"})");
    ASSERT_TRUE(r.scenario);
    Simulator sim(*r.scenario, 1);
    EXPECT_EQ(sim.user_counter_toc_name().first, "user");
    EXPECT_EQ(sim.user_counter_toc_name().second, "counter");
}

// The simulated flights make the total unbalance power observable: the root-sum-square of the
// four estimates matches the injected m*r. (Which propeller carries it is only weakly excited
// by these flights; docs/simulator.md.)
TEST(Simulator, ImuStreamCarriesTheUnbalanceForTheEstimator) {
    const auto run = [](const std::string& scenario) {
        Simulator sim(load(scenario), 3);
        core::UnbalanceEkf ekf{core::UnbalanceConfig{}};
        std::ostringstream null_truth;
        std::ostringstream telemetry;
        sim.run(telemetry, null_truth, 36.0);
        std::istringstream in(telemetry.str());
        std::string line;
        while (std::getline(in, line)) {
            std::array<double, 3> a{};
            std::array<double, 4> m{};
            long long t = 0;
            double g0, g1, g2;
            if (std::sscanf(line.c_str(),
                            R"({"t_us":%lld,"vehicle":"cf1","type":"imu","acc":[%lf,%lf,%lf],)"
                            R"("gyro":[%lf,%lf,%lf],"pwm":[%lf,%lf,%lf,%lf]})",
                            &t, &a[0], &a[1], &a[2], &g0, &g1, &g2, &m[0], &m[1], &m[2],
                            &m[3]) == 11) {
                ekf.update(t, a, m);
            }
        }
        return ekf.estimate();
    };
    const auto damaged = run("thesis-5.4-prop2.json");
    double rss = 0.0;
    for (const double u : damaged.unbalance_mg_mm) {
        rss += u * u;
    }
    EXPECT_NEAR(std::sqrt(rss), 374.0, 0.2 * 374.0);
    const auto nominal = run("thesis-5.4-nominal.json");
    EXPECT_EQ(nominal.damaged, 0);
    for (const double u : nominal.unbalance_mg_mm) {
        EXPECT_LT(u, core::UnbalanceConfig{}.flag_mg_mm);
    }
}

TEST(Scenario, ErrorsNameTheirPointer) {
    EXPECT_EQ(parse_scenario(R"({"trajectory": {"type": "spiral"}})").error.pointer,
              "/trajectory/type");
    EXPECT_EQ(parse_scenario(R"({"trajectory": {"type": "hover", "radius_m": 1}})").error.pointer,
              "/trajectory/radius_m");
    EXPECT_EQ(parse_scenario(R"({"faults": [{"type": "unbalance", "propeller": 5, "mg_mm": 1}]})")
                  .error.pointer,
              "/faults/0/propeller");
    EXPECT_EQ(parse_scenario(R"({"vehicle": "a-very-long-name"})").error.pointer, "/vehicle");
    EXPECT_EQ(parse_scenario(R"({"trajectory": {"type": "waypoints", "points": [
        {"t_s": 1, "pos": [0, 0, 1]}, {"t_s": 1, "pos": [1, 0, 1]}]}})")
                  .error.pointer,
              "/trajectory/points/1/t_s");
    EXPECT_THAT(parse_scenario("{").error.reason, HasSubstr("syntax error at line 1"));
    EXPECT_EQ(parse_scenario(R"({"durations": 5})").error.pointer, "/durations");
}

TEST(Scenario, PhysicsAndTheAccelerometerBiasAreReadWithRanges) {
    const auto r = parse_scenario(R"({"physics": {"drag_ns_per_m": [0.0035, 0.004, 0.007],
        "quadratic_drag_ns2_per_m2": [0.002, 0.002, 0], "wind_mps": [0.5, 0, 0]},
        "imu": {"acc_bias_mps2": [0.2, -0.1, 0]}})");
    ASSERT_TRUE(r.scenario) << r.error.pointer << ": " << r.error.reason;
    EXPECT_EQ(*r.scenario->physics.drag_body_ns_per_m, Eigen::Vector3d(0.0035, 0.004, 0.007));
    EXPECT_EQ(r.scenario->physics.quadratic_drag_ns2_per_m2.x(), 0.002);
    EXPECT_EQ(r.scenario->physics.wind_mps.x(), 0.5);
    EXPECT_EQ(r.scenario->imu.acc_bias_mps2.x(), 0.2);
    EXPECT_FALSE(parse_scenario("{}").scenario->physics.drag_body_ns_per_m);
    EXPECT_EQ(parse_scenario(R"({"physics": {"drag_ns_per_m": [0.2, 0, 0]}})").error.pointer,
              "/physics/drag_ns_per_m");
    EXPECT_EQ(parse_scenario(R"({"physics": {"wind_mps": [1, 2]}})").error.pointer,
              "/physics/wind_mps");
    EXPECT_EQ(parse_scenario(R"({"physics": {"gust": 1}})").error.pointer, "/physics/gust");
    EXPECT_EQ(parse_scenario(R"({"imu": {"acc_bias_mps2": [3, 0, 0]}})").error.pointer,
              "/imu/acc_bias_mps2");
}

TEST(Scenario, EveryShippedScenarioParses) {
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(kScenarios)) {
        if (e.path().extension() == ".json") {
            load(e.path().filename().string());
            ++n;
        }
    }
    EXPECT_GE(n, 29u) << "config/scenarios/ read";
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

TEST(SimulatorSummary, SpinUpHopsAreNotLandings) {
    // With some seeds the vehicle lifts a millimetre while the motors spin up and settles
    // again before the climb (seeds 17 and 33 of the thesis 5.1 circle did): that is neither a
    // flight nor a landing.
    Scenario s;
    s.duration_s = 3.0;
    s.trajectory.type = TrajectoryConfig::Type::kCircle;
    s.trajectory.radius_m = 1.8;
    s.trajectory.speed_mps = 0.7;
    s.trajectory.ramp_s = 3.0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
        Simulator sim(s, seed);
        while (sim.t_us() < 3000000) {
            sim.step(nullptr, nullptr);
        }
        EXPECT_FALSE(sim.summary().landed_at_s) << "seed " << seed;
        EXPECT_GT(sim.quadrotor().state().pos_m.z(), 0.5) << "seed " << seed;
    }
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

SimSummary fly_outage_circle(core::Strategy strategy, std::uint64_t seed) {
    // thesis-5.3-circle-1ms: total outage at 12 s of the 1.4 m circle at 1.8 m and 1 m/s, the
    // descent override at 13.1 s as the outage detector would send it.
    Scenario s = load("thesis-5.3-circle-1ms.json");
    s.strategy.strategy = strategy;
    Simulator sim(s, seed);
    while (sim.t_us() < 25000000 && !sim.summary().landed_at_s) {
        sim.step(nullptr, nullptr);
    }
    return sim.summary();
}

TEST(Strategies, EveryStrategyLandsFromTheOutageCircleWithoutCrashing) {
    // Issue check: each strategy of 4.3 lands the vehicle from the Table 5.3 circle at 1 m/s
    // (the 1 m/s crash line on the touchdown speed), with the ground distance reported.
    for (const auto strategy : {core::Strategy::kKalman, core::Strategy::kAcceleration,
                                core::Strategy::kAccelerationZero, core::Strategy::kPwm}) {
        for (std::uint64_t seed = 1; seed <= 3; ++seed) {
            const SimSummary r = fly_outage_circle(strategy, seed);
            const auto name = core::kStrategyNames[static_cast<std::size_t>(strategy)];
            ASSERT_TRUE(r.landed_at_s) << name << " seed " << seed;
            EXPECT_GT(*r.landed_at_s, 13.1) << name;
            EXPECT_FALSE(r.crashed) << name << " seed " << seed << " at " << *r.touchdown_mps;
            ASSERT_TRUE(r.ground_distance_m) << name;
            // It moved: braking from 1 m/s takes ground, and no run lands back where it was.
            EXPECT_GT(*r.ground_distance_m, 0.2) << name;
            EXPECT_LT(*r.ground_distance_m, 5.0) << name;
        }
    }
}

TEST(Strategies, KalmanVelocityDescentTouchesDownAtItsDescentSpeed) {
    // The default descent_velocity of 0.7 m/s: the velocity loop holds it to the floor, so the
    // touchdown is that speed and a little of the loop's lag, well under the crash line.
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const SimSummary r = fly_outage_circle(core::Strategy::kKalman, seed);
        ASSERT_TRUE(r.touchdown_mps);
        EXPECT_GT(*r.touchdown_mps, 0.6);
        EXPECT_LT(*r.touchdown_mps, 0.85);
    }
}

TEST(Strategies, APositionDescentToTheFloorArrivesAtThePositionLoopsLimit) {
    // Why the Kalman strategy descends on velocity: Algorithm 4's z position descent to 0,
    // flown by the firmware's loops, winds up the z-position integral (ki 0.5: about
    // 0.5 * 1.8^2 / 2 / 1.1 = 0.74 m/s more demand by the floor), so the vehicle arrives at the
    // loop's limit of 1.0 * 1.1 m/s instead of slowing down: over the 1 m/s crash line.
    Scenario s = load("thesis-5.3-circle-1ms.json");
    s.strategy.strategy = core::Strategy::kKalman;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        Simulator sim(s, seed);
        while (sim.t_us() < 13090000) {  // the outage began at 12 s; just before its override
            sim.step(nullptr, nullptr);
        }
        core::EmergencyPlan plan{};
        plan.levelout_timeout_ms = 800;
        plan.descent_timeout_ms = 5000;
        for (const auto a : {core::Axis::kX, core::Axis::kY, core::Axis::kZ}) {
            plan.levelout.set(a, core::AxisMode::kVelocity, 0.0);
        }
        plan.descent.set(core::Axis::kRoll, core::AxisMode::kAbs, 0.0);
        plan.descent.set(core::Axis::kPitch, core::AxisMode::kAbs, 0.0);
        plan.descent.set(core::Axis::kZ, core::AxisMode::kAbs, 0.0);
        ASSERT_TRUE(sim.command_override(core::Action::kDescent, "scalar_freq", plan));
        while (sim.t_us() < 25000000 && !sim.summary().landed_at_s) {
            sim.step(nullptr, nullptr);
        }
        const SimSummary r = sim.summary();
        ASSERT_TRUE(r.touchdown_mps);
        EXPECT_GT(*r.touchdown_mps, 1.0) << "seed " << seed;
        EXPECT_LT(*r.touchdown_mps, 1.3) << "seed " << seed;
    }
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

/// Flies `s` and returns, for every tick that produced sweep updates, the true position then.
std::vector<Eigen::Vector3d> positions_with_sweeps(const Scenario& s, double until_s) {
    Simulator sim(s, s.seed);
    std::vector<Eigen::Vector3d> seen;
    while (sim.t_us() < static_cast<std::int64_t>(until_s * 1e6)) {
        std::ostringstream tick;  // this tick's lines only
        sim.step(&tick, nullptr);
        if (tick.str().find("\"channel\":\"sweep\"") != std::string::npos) {
            seen.push_back(sim.quadrotor().state().pos_m);
        }
    }
    return seen;
}

TEST(Occlusion, NoSweepsBelowTheMinimumHeight) {
    Scenario s = load("hover.json");  // 1 m, taken off from the floor
    s.occlusion.min_height_m = 0.5;
    const auto seen = positions_with_sweeps(s, 8.0);
    ASSERT_GT(seen.size(), 200u) << "sweeps in the hover above 0.5 m (about 50 a second)";
    for (const auto& p : seen) {
        ASSERT_GE(p.z(), 0.5) << "a sweep at z " << p.z();
    }
    // Without occlusion the deck sees the stations from the floor on.
    Scenario open = load("hover.json");
    const auto all = positions_with_sweeps(open, 8.0);
    EXPECT_LT(std::min_element(all.begin(), all.end(),
                               [](const auto& a, const auto& b) { return a.z() < b.z(); })
                  ->z(),
              0.1);
}

TEST(Occlusion, NoSweepsOutsideTheArea) {
    // The 1.4 m circle at 1 m/s, its area cut at x = 0.7 m: every lap leaves it for a while.
    Scenario s = load("thesis-5.3-circle-1ms.json");
    s.faults.clear();
    s.occlusion.area = std::array<double, 4>{-5.0, 0.7, -5.0, 5.0};
    const auto seen = positions_with_sweeps(s, 20.0);
    ASSERT_FALSE(seen.empty());
    for (const auto& p : seen) {
        ASSERT_LE(p.x(), 0.7) << "a sweep at x " << p.x();
    }
    const auto beyond =
        std::count_if(seen.begin(), seen.end(), [](const auto& p) { return p.x() > 0.6; });
    EXPECT_GT(beyond, 0) << "sweeps right up to the edge";
}

TEST(Occlusion, ScenarioErrorsNameTheKey) {
    const auto error = [](const char* occlusion) {
        return parse_scenario(std::string(R"({"occlusion": )") + occlusion + "}").error.pointer;
    };
    EXPECT_EQ(error(R"({"area_m": [1, 0, -1, 1]})"), "/occlusion/area_m");
    EXPECT_EQ(error(R"({"area_m": [0, 1, -1]})"), "/occlusion/area_m");
    EXPECT_EQ(error(R"({"area_m": [0, 1, -1, "x"]})"), "/occlusion/area_m");
    EXPECT_EQ(error(R"({"min_height_m": -1})"), "/occlusion/min_height_m");
    EXPECT_EQ(error(R"({"height": 1})"), "/occlusion/height");
    const auto ok =
        parse_scenario(R"({"occlusion": {"min_height_m": 0.2, "area_m": [-2, 2, -1, 1]}})");
    ASSERT_TRUE(ok.scenario) << ok.error.pointer << " " << ok.error.reason;
    EXPECT_DOUBLE_EQ(ok.scenario->occlusion.min_height_m, 0.2);
    EXPECT_EQ(ok.scenario->occlusion.area, (std::array<double, 4>{-2, 2, -1, 1}));
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

/// How many sweep updates of each base station a flight of `s` gives in its first seconds.
std::array<int, 2> sweeps_per_station(const Scenario& s, double until_s) {
    Simulator sim(s, s.seed);
    std::ostringstream telemetry;
    while (sim.t_us() < static_cast<std::int64_t>(until_s * 1e6)) {
        sim.step(&telemetry, nullptr);
    }
    std::array<int, 2> n{};
    std::istringstream lines(telemetry.str());
    for (std::string line; std::getline(lines, line);) {
        if (line.find("\"channel\":\"sweep\"") == std::string::npos) {
            continue;
        }
        n[line.find("\"basestation\":1") != std::string::npos ? 1 : 0]++;
    }
    return n;
}

TEST(LighthouseScenario, TheStationsAreWhereTheScenarioPutsThem) {
    const Scenario s = load("hover.json");
    const auto both = sweeps_per_station(s, 6.0);
    EXPECT_GT(both[0], 100);
    EXPECT_GT(both[1], 100);
    // Station 1 moved above (1, 0) and aimed away, to +x: the hover at the origin is behind its
    // rotor (the vector to it makes an obtuse angle with the rotor axis), so it sees nothing.
    Scenario moved = s;
    moved.basestations[1] = {{1.0, 0.0, 2.6}, {5.0, 0.0, 0.5}};
    const auto one = sweeps_per_station(moved, 6.0);
    EXPECT_GT(one[0], 100);
    EXPECT_EQ(one[1], 0);
}

TEST(LighthouseScenario, StationErrorsNameTheKey) {
    const auto error = [](const char* stations) {
        return parse_scenario(std::string(R"({"basestations": )") + stations + "}").error.pointer;
    };
    EXPECT_EQ(error(R"([{"pos_m": [0, 0, 2], "target_m": [1, 1, 0]}])"), "/basestations");
    EXPECT_EQ(error(R"([{"pos_m": [0, 0, 2]}, {"pos_m": [1, 1, 2], "target_m": [0, 0, 0]}])"),
              "/basestations/0/target_m");
    EXPECT_EQ(error(R"([{"pos_m": [0, 0], "target_m": [1, 1, 0]},)"
                    R"( {"pos_m": [1, 1, 2], "target_m": [0, 0, 0]}])"),
              "/basestations/0/pos_m");
    EXPECT_EQ(error(R"([{"pos_m": [0, 0, 2], "target_m": [0, 0.05, 0]},)"
                    R"( {"pos_m": [1, 1, 2], "target_m": [0, 0, 0]}])"),
              "/basestations/0/target_m");
    const auto ok =
        parse_scenario(R"({"basestations": [{"pos_m": [-3, 0, 2], "target_m": [0, 0, 1]},)"
                       R"( {"pos_m": [3, 0.5, 2.2], "target_m": [0, 0, 1]}]})");
    ASSERT_TRUE(ok.scenario) << ok.error.pointer << " " << ok.error.reason;
    EXPECT_EQ(ok.scenario->basestations[1].pos_m, Eigen::Vector3d(3, 0.5, 2.2));
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

TEST(UserCheck, TheHeartbeatCountsAtTenHertzUntilItStops) {
    Scenario s = load("user-check-stop-hover.json");  // stops at 8 s
    Simulator sim(s, s.seed);
    std::ostringstream telemetry;
    while (sim.t_us() < 10000000) {
        sim.step(&telemetry, nullptr);
    }
    std::istringstream lines(telemetry.str());
    std::vector<std::pair<long long, long long>> values;  // t_us, value
    for (std::string line; std::getline(lines, line);) {
        if (line.find("\"type\":\"var\"") != std::string::npos) {
            ASSERT_NE(line.find("\"name\":\"user.counter\""), std::string::npos) << line;
            const auto t = std::stoll(line.substr(line.find("\"t_us\":") + 7));
            const auto v = std::stoll(line.substr(line.find("\"value\":") + 8));
            values.emplace_back(t, v);
        }
    }
    ASSERT_EQ(values.size(), 100u) << "10 s at 10 Hz";
    for (std::size_t i = 1; i < values.size(); ++i) {
        EXPECT_EQ(values[i].first - values[i - 1].first, 100000);
        if (values[i].first <= 8000000) {
            EXPECT_EQ(values[i].second, values[i - 1].second + 1) << "at " << values[i].first;
        } else {
            EXPECT_EQ(values[i].second, values[i - 1].second) << "at " << values[i].first;
        }
    }
}

TEST(UserCheck, AStopNeedsTheCounterItStops) {
    const auto r = parse_scenario(R"({"faults": [{"type": "user_check_stop", "at_s": 1}]})");
    EXPECT_FALSE(r.scenario);
    EXPECT_EQ(r.error.pointer, "/faults/0/type");
    EXPECT_NE(r.error.reason.find("user_counter"), std::string::npos) << r.error.reason;
    // Without a user module there are no var lines at all.
    Simulator sim(load("hover.json"), 1);
    std::ostringstream telemetry;
    while (sim.t_us() < 2000000) {
        sim.step(&telemetry, nullptr);
    }
    EXPECT_EQ(telemetry.str().find("\"type\":\"var\""), std::string::npos);
}

}  // namespace
}  // namespace cfguard::gateway::sim
