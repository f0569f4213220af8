// SPDX-License-Identifier: Apache-2.0
// The simulated high-level commander: the planner's polynomial and states (reference §6.4),
// and how the simulator flies it beside the scenario's trajectory and CRTP setpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cfguard/sim/hl_planner.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::gateway::sim {
namespace {

TEST(HlPlanner, TheStepIsAtRestAtBothEndsAndSymmetric) {
    EXPECT_DOUBLE_EQ(HlPlanner::smooth_step(0.0), 0.0);
    EXPECT_DOUBLE_EQ(HlPlanner::smooth_step(1.0), 1.0);
    EXPECT_NEAR(HlPlanner::smooth_step(0.5), 0.5, 1e-12);
    EXPECT_NEAR(HlPlanner::smooth_step(0.2) + HlPlanner::smooth_step(0.8), 1.0, 1e-12);
    // Its rate is 140 tau^3 (1 - tau)^3: zero at both ends, 140/64 in the middle.
    EXPECT_DOUBLE_EQ(HlPlanner::smooth_step_rate(0.0), 0.0);
    EXPECT_DOUBLE_EQ(HlPlanner::smooth_step_rate(1.0), 0.0);
    EXPECT_NEAR(HlPlanner::smooth_step_rate(0.5), 140.0 / 64.0, 1e-12);
    const double h = 1e-6;
    const double numeric =
        (HlPlanner::smooth_step(0.3 + h) - HlPlanner::smooth_step(0.3 - h)) / (2.0 * h);
    EXPECT_NEAR(HlPlanner::smooth_step_rate(0.3), numeric, 1e-6);
    EXPECT_NEAR(HlPlanner::smooth_step_rate(0.3), 140.0 * 0.027 * 0.343, 1e-12);
}

TEST(HlPlanner, StatesAndRefusalsFollowTheFirmwaresPlanner) {
    HlPlanner p;
    HlGoal ground;
    EXPECT_FALSE(p.land(ground, 0.0, 0.0, 2.0, 0.0)) << "nothing to land while idle";
    EXPECT_FALSE(p.takeoff(ground, 1.0, 0.0, 0.0, 0.0)) << "a zero duration";
    EXPECT_FALSE(p.takeoff(ground, 1.0, 0.0, std::numeric_limits<double>::quiet_NaN(), 0.0));
    ASSERT_TRUE(p.takeoff(ground, 1.0, 0.0, 2.0, 0.0));
    EXPECT_EQ(p.state(), HlPlanner::State::kFlying);
    EXPECT_FALSE(p.takeoff(ground, 1.0, 0.0, 2.0, 0.1)) << "takeoff only from idle";
    // Halfway up: half the height, at the polynomial's peak rate of 140/64 per duration.
    const auto mid = p.goal(1.0);
    ASSERT_TRUE(mid);
    EXPECT_NEAR(mid->pos_m.z(), 0.5, 1e-12);
    EXPECT_NEAR(mid->vel_mps.z(), 140.0 / 64.0 / 2.0, 1e-12);
    EXPECT_NEAR(p.goal(2.5)->pos_m.z(), 1.0, 1e-12) << "a finished takeoff holds its height";
    const HlGoal up = *p.goal(3.0);
    ASSERT_TRUE(p.land(up, 0.0, 0.0, 2.0, 3.0));
    EXPECT_EQ(p.state(), HlPlanner::State::kLanding);
    EXPECT_FALSE(p.land(up, 0.0, 0.0, 2.0, 3.1)) << "already landing";
    EXPECT_FALSE(p.go_to(up, {1, 0, 1}, 0.0, 2.0, 3.1)) << "a landing is not redirected";
    EXPECT_NEAR(p.goal(4.0)->pos_m.z(), 0.5, 1e-12);
    EXPECT_FALSE(p.goal(5.0)) << "landed: the null setpoint";
    EXPECT_EQ(p.state(), HlPlanner::State::kIdle);
    EXPECT_TRUE(p.go_to(ground, {1, 2, 1}, 90.0, 1.0, 6.0)) << "go-to starts from idle";
    EXPECT_NEAR(p.goal(7.0)->yaw_deg, 90.0, 1e-12);
    p.stop();
    EXPECT_FALSE(p.goal(7.5));
}

TEST(HlPlanner, YawTurnsTheShortWayRound) {
    HlPlanner p;
    HlGoal at;
    at.yaw_deg = 170.0;
    ASSERT_TRUE(p.go_to(at, {0, 0, 1}, -170.0, 2.0, 0.0));
    EXPECT_NEAR(p.goal(2.0)->yaw_deg, 190.0, 1e-9);  // +20 degrees, not -340
}

/// Steps until `until_s` of vehicle time.
void run_to(Simulator& sim, double until_s) {
    while (static_cast<double>(sim.t_us()) < until_s * 1e6) {
        sim.step(nullptr, nullptr);
    }
}

HlRequest request(HlRequest::Kind kind, double z, double duration_s) {
    HlRequest r;
    r.kind = kind;
    r.target_m = {0.0, 0.0, z};
    r.duration_s = duration_s;
    return r;
}

TEST(SimulatorHighLevel, ALandFromTheScenariosHoverTouchesDownSoftlyAndStopsTheMotors) {
    Simulator sim(Scenario{}, 3);  // the default scenario hovers at 1 m
    run_to(sim, 6.0);
    ASSERT_NEAR(sim.quadrotor().state().pos_m.z(), 1.0, 0.1);
    const Eigen::Vector3d before = sim.quadrotor().state().pos_m;
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 3.0)), 0);
    EXPECT_EQ(sim.hl_state(), HlPlanner::State::kLanding);
    run_to(sim, 11.0);
    const SimSummary& s = sim.summary();
    ASSERT_TRUE(s.landed_at_s);
    ASSERT_TRUE(s.touchdown_mps);
    // Planned at rest at the floor (peak 140/64 * 1 m / 3 s = 0.73 m/s in the middle): the
    // position loop lags a little, far from the 1 m/s crash line.
    EXPECT_LT(*s.touchdown_mps, 0.6);
    EXPECT_FALSE(s.crashed);
    EXPECT_LT((sim.quadrotor().state().pos_m - before).head<2>().norm(), 0.15) << "straight down";
    EXPECT_EQ(sim.hl_state(), HlPlanner::State::kIdle);
    for (const double pwm : sim.quadrotor().pwm()) {
        EXPECT_LT(pwm, 1.0) << "an idle planner's null setpoint: the motors spin down";
    }
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 3.0)), 1) << "idle";
    // And it takes off again under the planner, the scenario no longer flying it.
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kTakeoff, 0.8, 2.0)), 0);
    run_to(sim, 15.0);
    EXPECT_NEAR(sim.quadrotor().state().pos_m.z(), 0.8, 0.1);
}

TEST(SimulatorHighLevel, ACommandedVehicleWaitsOnTheFloorUntilItIsToldToTakeOff) {
    Scenario s;
    s.trajectory.type = TrajectoryConfig::Type::kCommanded;
    Simulator sim(s, 6);
    run_to(sim, 5.0);
    EXPECT_LT(sim.quadrotor().state().pos_m.z(), 0.01) << "nothing flew it";
    for (const double pwm : sim.quadrotor().pwm()) {
        EXPECT_LT(pwm, 1.0);
    }
    EXPECT_FALSE(sim.summary().crashed);
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kTakeoff, 0.5, 2.0)), 0);
    run_to(sim, 9.0);
    EXPECT_NEAR(sim.quadrotor().state().pos_m.z(), 0.5, 0.05);
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 2.0)), 0);
    run_to(sim, 13.0);
    EXPECT_LT(sim.quadrotor().state().pos_m.z(), 0.02);
    EXPECT_TRUE(sim.summary().landed_at_s);
    EXPECT_FALSE(sim.summary().crashed);
}

TEST(SimulatorHighLevel, ACrtpSetpointStopsThePlannerSoOnlyAGoToRestartsIt) {
    Simulator sim(Scenario{}, 4);
    run_to(sim, 6.0);
    ControlSetpoint hold;
    hold.pos_m = sim.ekf().position();
    sim.command_setpoint(hold);
    run_to(sim, 6.5);
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 2.0)), 1)
        << "the planner was stopped by the setpoint: idle";
    HlRequest stay = request(HlRequest::Kind::kGoTo, 0.0, 0.5);
    stay.relative = true;  // where it is
    EXPECT_EQ(sim.high_level(stay), 0);
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 3.0)), 0);
    sim.command_setpoint(hold);  // the CRTP setpoint still outranks the planned landing...
    EXPECT_EQ(sim.hl_state(), HlPlanner::State::kIdle) << "...and stops it again";
    EXPECT_EQ(sim.high_level(stay), 0);
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 3.0)), 0);
    run_to(sim, 6.7);
    EXPECT_GT(sim.quadrotor().state().pos_m.z(), 0.9) << "held by the CRTP setpoint";
    // NOTIFY_SETPOINT_STOP right after the landing is planned: it flies now. (Released late,
    // the vehicle would chase a landing that has run on without it and, when the trajectory
    // ends, the idle planner would stop the motors above the floor, as on board.)
    sim.release_setpoint();
    run_to(sim, 13.0);
    ASSERT_TRUE(sim.summary().landed_at_s);
    EXPECT_FALSE(sim.summary().crashed);
}

TEST(SimulatorHighLevel, TheSupervisorBlocksItAfterAnEmergencyStop) {
    Simulator sim(Scenario{}, 5);
    run_to(sim, 6.0);
    sim.emergency_stop();
    EXPECT_EQ(sim.high_level(request(HlRequest::Kind::kLand, 0.0, 2.0)), 16);
}

}  // namespace
}  // namespace cfguard::gateway::sim
