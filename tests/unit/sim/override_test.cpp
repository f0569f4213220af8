// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <sstream>

#include "cfguard/sim/simulator.hpp"

namespace cfguard::gateway::sim {
namespace {

using Mode = ControlSetpoint::Mode;

core::EmergencyPlan plan(const char* reason, core::Strategy strategy) {
    core::StrategyConfig c;
    c.strategy = strategy;
    return core::plan_emergency(core::classify_fault(reason), c,
                                core::StateSnapshot{{1.0, 0.0, 0.0}, 1.5, std::nullopt});
}

TEST(ApplyOverride, RunTestDescentHoldsRollPitchOnRawThrust) {
    ControlSetpoint commander;
    commander.pos_m = {1.0, 2.0, 1.5};
    const auto sp = apply_override(plan("run_test", core::Strategy::kKalman).descent, commander);
    EXPECT_EQ(sp.x, Mode::kDisable);
    EXPECT_EQ(sp.y, Mode::kDisable);
    EXPECT_DOUBLE_EQ(sp.roll_deg, 0.0);
    EXPECT_DOUBLE_EQ(sp.pitch_deg, 0.0);
    EXPECT_TRUE(sp.z_raw);
    EXPECT_DOUBLE_EQ(sp.raw_thrust, 34000.0);
}

TEST(ApplyOverride, LeveloutOnVelocityAndDescentOnZVelocity) {
    ControlSetpoint commander;
    commander.pos_m = {1.0, 2.0, 1.5};
    commander.vel_mps = {0.5, 0.5, 0.0};
    const auto p = plan("ow", core::Strategy::kKalman);
    const auto level = apply_override(p.levelout, commander);
    EXPECT_EQ(level.x, Mode::kVelocity);
    EXPECT_EQ(level.z, Mode::kVelocity);
    EXPECT_EQ(level.vel_mps, Eigen::Vector3d::Zero());
    const auto down = apply_override(p.descent, commander);
    EXPECT_EQ(down.z, Mode::kVelocity);
    EXPECT_DOUBLE_EQ(down.vel_mps.z(), -0.7);  // the default descent_velocity
    EXPECT_EQ(down.x, Mode::kVelocity);
    EXPECT_DOUBLE_EQ(down.vel_mps.x(), 0.0);
    EXPECT_FALSE(down.z_raw);
}

TEST(ApplyOverride, UnsetAxesKeepTheCommandersSetpoint) {
    ControlSetpoint commander;
    commander.pos_m = {1.0, 2.0, 1.5};
    const auto sp = apply_override(plan("run_test", core::Strategy::kKalman).levelout, commander);
    EXPECT_EQ(sp.z, Mode::kAbs);  // run-test levelout only holds roll and pitch
    EXPECT_DOUBLE_EQ(sp.pos_m.z(), 1.5);
}

Scenario hover_with_override(core::Action action, const char* reason) {
    Scenario s;
    s.duration_s = 15.0;
    s.seed = 2;
    s.trajectory.altitude_m = 1.5;
    FaultInjection f;
    f.type = FaultInjection::Type::kOverride;
    f.at_s = 6.0;
    f.action = action;
    f.reason = reason;
    s.faults.push_back(f);
    return s;
}

SimSummary fly(const Scenario& s) {
    Simulator sim(s, s.seed);
    std::ostringstream telemetry;
    std::ostringstream truth;
    return sim.run(telemetry, truth);
}

TEST(Override, DescentWithPositioningLandsGentlyWhereItWas) {
    // Hover at 1.5 m, at rest: levelout 0.3 s (4.11), then down at 0.7 m/s: 2.14 s, and the
    // velocity loop's fraction of a second to get there.
    const auto s = fly(hover_with_override(core::Action::kDescent, "ow"));
    ASSERT_TRUE(s.landed_at_s);
    EXPECT_GT(*s.landed_at_s, 6.0 + 0.3 + 1.5 / 0.7 - 0.1);
    EXPECT_LE(*s.landed_at_s, 6.0 + 0.3 + 1.5 / 0.7 + 0.4);
    EXPECT_FALSE(s.crashed);
    ASSERT_TRUE(s.touchdown_mps);
    EXPECT_LT(*s.touchdown_mps, 0.85);
    ASSERT_TRUE(s.ground_distance_m);
    EXPECT_LT(*s.ground_distance_m, 0.2);
}

TEST(Override, AfterAnEmergencyLandingTheSupervisorStaysDown) {
    Scenario sc = hover_with_override(core::Action::kDescent, "ow");
    sc.duration_s = 20.0;
    Simulator sim(sc, 2);
    bool flew_again = false;
    bool landed = false;
    while (sim.t_us() < 20000000) {
        sim.step(nullptr, nullptr);
        landed = landed || sim.supervisor_state() == SupervisorState::kLanded;
        flew_again =
            flew_again || (landed && (sim.supervisor_state() == SupervisorState::kFlying ||
                                      sim.supervisor_state() == SupervisorState::kDescent));
    }
    EXPECT_TRUE(landed);
    EXPECT_FALSE(flew_again);
    EXPECT_TRUE(sim.quadrotor().on_ground());
}

TEST(Override, LeveloutAloneKeepsHovering) {
    const auto s = fly(hover_with_override(core::Action::kLevelout, "user"));
    EXPECT_FALSE(s.landed_at_s);
    EXPECT_FALSE(s.crashed);
}

TEST(Override, AReleasedLeveloutFliesItsPlanAgainAndALaterOverrideTakesControl) {
    Scenario sc;
    sc.duration_s = 20.0;
    sc.trajectory.altitude_m = 1.5;
    Simulator sim(sc, 2);
    const auto run_to = [&](std::int64_t t_us) {
        while (sim.t_us() < t_us) {
            sim.step(nullptr, nullptr);
        }
    };
    run_to(6000000);
    EXPECT_FALSE(sim.release_override()) << "nothing to give back";
    ASSERT_TRUE(sim.command_override(core::Action::kLevelout, "make_room"));
    run_to(8000000);
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kLevelout);
    ASSERT_TRUE(sim.release_override());
    run_to(8100000);
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kFlying);
    EXPECT_TRUE(sim.command_override(core::Action::kDescent, "ow"));
    run_to(8200000);
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kLevelout);
    run_to(9000000);
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kDescent);
    EXPECT_FALSE(sim.release_override()) << "a descent is never given back";
    run_to(9200000);
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kDescent);
}

TEST(Override, FreefallCutsTheMotorsAtOnce) {
    // From 1.5 m with the motors off: the floor after sqrt(2 h / g) = 0.55 s, at 5.4 m/s.
    const auto s = fly(hover_with_override(core::Action::kFreefall, "tumble"));
    ASSERT_TRUE(s.landed_at_s);
    EXPECT_NEAR(*s.landed_at_s, 6.0 + std::sqrt(2.0 * 1.5 / core::kGravityMps2), 0.05);
    EXPECT_TRUE(s.crashed);
}

TEST(Override, RawThrustDescentBelowHoverComesDown) {
    Scenario sc = hover_with_override(core::Action::kDescent, "run_test");
    sc.strategy.base_thrust_fraction = 0.0;  // the absolute base thrust
    sc.strategy.base_thrust = 44600.0;       // 98 % of the 45 540 it hovers on, so of its weight
    sc.strategy.descent_timeout_us = 6000000;
    const auto s = fly(sc);
    ASSERT_TRUE(s.landed_at_s);
    EXPECT_FALSE(s.crashed);
    EXPECT_LT(*s.landed_at_s, 6.0 + 0.3 + 6.0);
}

TEST(Override, AHeavierVehicleLandsSoftlyOnARelativeBaseThrustAndFallsOnTheAbsoluteOne) {
    // With 6 g more, 10 g per motor: on the compensated scale (0.12 N = 12.237 g per 65 535)
    // it hovers at 10 / 12.237 * 65535 = 53 556. The 44 600 that suits the empty vehicle (98 %
    // of its 45 540) is then 83 % of its weight: a sink of 1.6 m/s^2, 2.2 m/s at the floor
    // from 1.5 m.
    Scenario sc = hover_with_override(core::Action::kDescent, "run_test");
    sc.payload_g = 6.0;
    sc.strategy.base_thrust = 44600.0;
    sc.strategy.base_thrust_fraction = 0.0;
    const auto absolute = fly(sc);
    ASSERT_TRUE(absolute.touchdown_mps);
    EXPECT_GT(*absolute.touchdown_mps, 1.5);
    EXPECT_TRUE(absolute.crashed);

    // 98.5 % of what it hovered on: 0.15 m/s^2 (less drag), at most 0.66 m/s from 1.5 m.
    sc.strategy.base_thrust_fraction = 0.985;
    Simulator sim(sc, sc.seed);
    std::ostringstream telemetry;
    std::ostringstream truth;
    while (sim.t_us() < 5900000) {
        sim.step(nullptr, nullptr);
    }
    EXPECT_NEAR(sim.thrust_command(), 53556.0, 0.03 * 53556.0);  // what it hovers on
    const auto relative = sim.run(telemetry, truth);
    ASSERT_TRUE(relative.landed_at_s);
    ASSERT_TRUE(relative.touchdown_mps);
    EXPECT_LT(*relative.touchdown_mps, 0.7);
    EXPECT_GT(*relative.touchdown_mps, 0.3);
    EXPECT_FALSE(relative.crashed);
}

TEST(ApplyOverride, AccelerationStrategyTakesEveryAxisInAccelerationMode) {
    // Snapshot 1 m/s along x: (4.8) t = ceil(1 / 3) = 1 s, (4.9) a = -1 m/s^2 on x, 0 on y, z.
    const auto p = plan("scalar_freq", core::Strategy::kAcceleration);
    const auto level = apply_override(p.levelout, ControlSetpoint{});
    EXPECT_EQ(level.x, Mode::kAcceleration);
    EXPECT_EQ(level.y, Mode::kAcceleration);
    EXPECT_EQ(level.z, Mode::kAcceleration);
    EXPECT_DOUBLE_EQ(level.acc_mps2.x(), -1.0);
    EXPECT_DOUBLE_EQ(level.acc_mps2.y(), 0.0);
    const auto down = apply_override(p.descent, ControlSetpoint{});
    EXPECT_EQ(down.x, Mode::kDisable);  // roll and pitch held at zero
    EXPECT_EQ(down.z, Mode::kAcceleration);
    EXPECT_DOUBLE_EQ(down.acc_mps2.z(), -1.0);
    const auto zero = plan("scalar_freq", core::Strategy::kAccelerationZero);
    const auto zero_down = apply_override(zero.descent, ControlSetpoint{});
    EXPECT_EQ(zero_down.x, Mode::kAcceleration);
    EXPECT_DOUBLE_EQ(zero_down.acc_mps2.x(), 0.0);
}

TEST(Override, AccelerationDescentFromHoverSinksAtAboutOneMetrePerSecondAndLandsOnTheBump) {
    // Hover at 1.5 m, all but at rest: levelout (4.8) ceil(v / 3) = 1 s for any speed above 0;
    // (4.10) descent 1 s at -1 m/s^2 (0.5 m) then the remaining 1.0 m at 1 m/s: 2 s, and the
    // timeout 50 % longer: 3 s. The 1.3 Hz-filtered acceleration loop lags the ideal profile, so
    // the floor comes after the bare 2 s but before the timeout: the touchdown jolt ends the
    // descent, at the speed the descent had.
    Scenario sc = hover_with_override(core::Action::kDescent, "scalar_freq");
    sc.strategy.strategy = core::Strategy::kAcceleration;
    Simulator sim(sc, sc.seed);
    double fastest_descent = 0.0;
    double descent_left_at_s = -1.0;
    while (sim.t_us() < 12000000) {
        sim.step(nullptr, nullptr);
        const double t = static_cast<double>(sim.t_us()) / 1e6;
        if (sim.supervisor_state() == SupervisorState::kDescent) {
            fastest_descent = std::max(fastest_descent, -sim.quadrotor().state().vel_mps.z());
        } else if (fastest_descent > 0.0 && descent_left_at_s < 0.0) {
            descent_left_at_s = t;
        }
    }
    const SimSummary& s = sim.summary();
    EXPECT_GT(fastest_descent, 0.6);
    EXPECT_LT(fastest_descent, 1.2);
    ASSERT_TRUE(s.landed_at_s);
    // 1.5 m at no more than 1.2 m/s after a 1 s ramp takes at least 1.75 s; the timeout is 3 s.
    EXPECT_GT(*s.landed_at_s, 6.0 + 1.0 + 1.75);
    EXPECT_LT(*s.landed_at_s, 6.0 + 1.0 + 3.0);
    // The supervisor left the descent at the touchdown (its 25 Hz tick), not at the timeout.
    EXPECT_GE(descent_left_at_s, *s.landed_at_s - 0.01);
    EXPECT_LT(descent_left_at_s, *s.landed_at_s + 0.05);
    EXPECT_FALSE(s.crashed);
    ASSERT_TRUE(s.touchdown_mps);
    EXPECT_LT(*s.touchdown_mps, 1.0);
    ASSERT_TRUE(s.ground_distance_m);
    EXPECT_LT(*s.ground_distance_m, 0.3);
}

TEST(Override, AccelerationModeTracksAHorizontalAcceleration) {
    // From a hover, +1 m/s^2 along x for 1 s (levelout of a plan made by hand): about 1 m/s
    // gained. The feed-forward tilt atan(a / g) does most of it at once; the PID on the
    // 1.3 Hz-filtered accelerometer corrects slowly.
    Scenario sc;
    sc.duration_s = 10.0;
    sc.trajectory.altitude_m = 1.5;
    Simulator sim(sc, 4);
    while (sim.t_us() < 6000000) {
        sim.step(nullptr, nullptr);
    }
    core::EmergencyPlan p{};
    p.levelout_timeout_ms = 1000;
    p.descent_timeout_ms = 3000;
    p.levelout.set(core::Axis::kX, core::AxisMode::kAcceleration, 1.0);
    p.levelout.set(core::Axis::kY, core::AxisMode::kAcceleration, 0.0);
    p.levelout.set(core::Axis::kZ, core::AxisMode::kAcceleration, 0.0);
    p.descent.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.5);
    const double vx0 = sim.quadrotor().state().vel_mps.x();
    ASSERT_TRUE(sim.command_override(core::Action::kDescent, "scalar_freq", p));
    while (sim.t_us() < 7000000) {
        sim.step(nullptr, nullptr);
    }
    const Eigen::Vector3d v = sim.quadrotor().state().vel_mps;
    EXPECT_NEAR(v.x() - vx0, 1.0, 0.3);
    EXPECT_NEAR(v.y(), 0.0, 0.15);
    EXPECT_NEAR(v.z(), 0.0, 0.2);
}

}  // namespace
}  // namespace cfguard::gateway::sim

namespace cfguard::gateway::sim {
namespace {

TEST(SupervisorInTheLoop, BootsThroughTheFirmwareSequenceToFlying) {
    Scenario s;
    s.duration_s = 2.0;
    Simulator sim(s, 1);
    std::vector<SupervisorState> seen;
    while (sim.t_us() < 2000000) {
        sim.step(nullptr, nullptr);
        if (seen.empty() || seen.back() != sim.supervisor_state()) {
            seen.push_back(sim.supervisor_state());
        }
    }
    // NotInitialized is left at the first supervisor tick, before the first step returns.
    const std::vector<SupervisorState> expected{
        SupervisorState::kPreFlChecksNotPassed, SupervisorState::kPreFlChecksPassed,
        SupervisorState::kArming, SupervisorState::kReadyToFly, SupervisorState::kFlying};
    EXPECT_EQ(seen, expected);
}

TEST(SupervisorInTheLoop, TumbleInFlightIsACrashThatCutsTheMotors) {
    Scenario s;
    s.duration_s = 8.0;
    s.trajectory.altitude_m = 1.5;
    FaultInjection f;
    f.type = FaultInjection::Type::kTumble;
    f.at_s = 5.0;
    s.faults.push_back(f);
    Simulator sim(s, 1);
    while (sim.t_us() < 8000000) {
        sim.step(nullptr, nullptr);
    }
    EXPECT_EQ(sim.supervisor_state(), SupervisorState::kCrashed);
    EXPECT_LT(sim.quadrotor().pwm()[0], 1.0);  // spun down (first-order lag)
    EXPECT_TRUE(sim.quadrotor().on_ground());
}

}  // namespace
}  // namespace cfguard::gateway::sim
