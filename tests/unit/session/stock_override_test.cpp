// SPDX-License-Identifier: Apache-2.0
// Overrides on stock firmware: each Algorithm-4 phase as the commander setpoint that flies it
// (reference §6.2), and the stream's phases in time.
#include "cfguard/session/stock_override.hpp"

#include <gtest/gtest.h>

#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/setpoint.hpp"

namespace cfguard::gateway::session {
namespace {

using core::Axis;
using core::AxisMode;
using crtp::SetpointType;
using namespace std::chrono_literals;

crtp::FourFloatSetpoint four_of(const crtp::Packet& p) {
    const auto d = crtp::decode_setpoint(p);
    EXPECT_TRUE(std::holds_alternative<crtp::Setpoint>(d));
    const auto& s = std::get<crtp::Setpoint>(d);
    EXPECT_TRUE(std::holds_alternative<crtp::FourFloatSetpoint>(s));
    return std::get<crtp::FourFloatSetpoint>(s);
}

TEST(StockSetpoint, KalmanLeveloutIsZeroWorldVelocity) {
    core::Setpoints s;
    s.set(Axis::kX, AxisMode::kVelocity, 0.0);
    s.set(Axis::kY, AxisMode::kVelocity, 0.0);
    s.set(Axis::kZ, AxisMode::kVelocity, 0.0);
    const auto f = four_of(stock_setpoint(s, 1.2f, 12));
    EXPECT_EQ(f.type, SetpointType::kVelocityWorld);
    EXPECT_EQ(f.v, (std::array<float, 4>{0, 0, 0, 0}));
    // Protocol 8 and older get the legacy type, as cflib sends it.
    EXPECT_EQ(four_of(stock_setpoint(s, 1.2f, 8)).type, SetpointType::kVelocityWorldLegacy);
}

TEST(StockSetpoint, RollPitchHoldWithAZTargetIsZDistance) {
    core::Setpoints s;  // roll, pitch 0, z abs 0
    s.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    s.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    s.set(Axis::kZ, AxisMode::kAbs, 0.0);
    const auto f = four_of(stock_setpoint(s, 1.2f, 12));
    EXPECT_EQ(f.type, SetpointType::kZDistance);
    EXPECT_EQ(f.v, (std::array<float, 4>{0, 0, 0, 0}));
    // Roll and pitch alone (the run test's levelout) hold the height the vehicle had.
    core::Setpoints rp;
    rp.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    rp.set(Axis::kPitch, AxisMode::kAbs, 0.1);  // rad
    const auto g = four_of(stock_setpoint(rp, 1.2f, 12));
    EXPECT_EQ(g.type, SetpointType::kZDistance);
    EXPECT_NEAR(g.v[1], 5.7296f, 1e-3);  // degrees on the wire
    EXPECT_FLOAT_EQ(g.v[3], 1.2f);
}

TEST(StockSetpoint, RollPitchHoldWithAZVelocityIsAltHold) {
    core::Setpoints s;  // the scalar_freq descent: roll, pitch 0, z velocity down
    s.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    s.set(Axis::kPitch, AxisMode::kAbs, 0.1);  // rad
    s.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    const auto f = four_of(stock_setpoint(s, 1.2f, 12));
    EXPECT_EQ(f.type, SetpointType::kAltHold);
    EXPECT_NEAR(f.v[1], 5.7296f, 1e-3);
    EXPECT_FLOAT_EQ(f.v[3], -0.7f);
    // altHold has no legacy twin: protocol 8 gets the same type.
    EXPECT_EQ(four_of(stock_setpoint(s, 1.2f, 8)).type, SetpointType::kAltHold);
}

TEST(StockSetpoint, VelocityHoldWithAZVelocityIsVelocityWorld) {
    core::Setpoints s;  // other faults' descent: x, y velocity 0, z velocity down
    s.set(Axis::kX, AxisMode::kVelocity, 0.0);
    s.set(Axis::kY, AxisMode::kVelocity, 0.0);
    s.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    const auto f = four_of(stock_setpoint(s, 1.0f, 12));
    EXPECT_EQ(f.type, SetpointType::kVelocityWorld);
    EXPECT_EQ(f.v, (std::array<float, 4>{0, 0, -0.7f, 0}));
}

TEST(StockSetpoint, VelocityHoldWithAZTargetIsHover) {
    core::Setpoints s;  // x, y velocity 0, z abs 0
    s.set(Axis::kX, AxisMode::kVelocity, 0.0);
    s.set(Axis::kY, AxisMode::kVelocity, 0.0);
    s.set(Axis::kZ, AxisMode::kAbs, 0.0);
    const auto f = four_of(stock_setpoint(s, 1.0f, 12));
    EXPECT_EQ(f.type, SetpointType::kHover);
    EXPECT_EQ(f.v, (std::array<float, 4>{0, 0, 0, 0}));
}

TEST(StockSetpoint, RawThrustIsTheLegacyCommander) {
    core::Setpoints s;  // the run test's and pwm's descent
    s.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    s.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    s.set(Axis::kZ, AxisMode::kRaw, 34000.0);
    const crtp::Packet p = stock_setpoint(s, 1.0f, 12);
    EXPECT_EQ(p.port(), static_cast<std::uint8_t>(crtp::Port::kCommander));
    const auto r = std::get<crtp::RpytSetpoint>(crtp::decode_rpyt(p));
    EXPECT_EQ(r.thrust, 34000);
    EXPECT_EQ(r.roll, 0.0f);
}

TEST(StockSetpoint, AccelerationAxesFallBackToWhatStockCanFly) {
    core::Setpoints level;  // acceleration levelout: stock has no such mode
    level.set(Axis::kX, AxisMode::kAcceleration, -1.0);
    level.set(Axis::kY, AxisMode::kAcceleration, 0.5);
    level.set(Axis::kZ, AxisMode::kAcceleration, 0.0);
    const auto l = four_of(stock_setpoint(level, 1.0f, 12));
    EXPECT_EQ(l.type, SetpointType::kVelocityWorld);  // brake to zero velocity
    EXPECT_EQ(l.v, (std::array<float, 4>{0, 0, 0, 0}));
    core::Setpoints down;
    down.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    down.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    down.set(Axis::kZ, AxisMode::kAcceleration, -1.0);
    const auto d = four_of(stock_setpoint(down, 1.0f, 12));
    EXPECT_EQ(d.type, SetpointType::kZDistance);
    EXPECT_FLOAT_EQ(d.v[3], 0.0f);  // a position descent instead
}

crtp::Override descent_override(core::Action action) {
    crtp::Override o{};
    o.action = action;
    o.levelout_timeout_ms = 500;
    o.descent_timeout_ms = 1000;
    o.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    o.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
    o.levelout.set(Axis::kZ, AxisMode::kVelocity, 0.0);
    o.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    o.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    o.descent.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    return o;
}

TEST(StockOverride, StreamsEachPhaseAtFiftyHertzThenStopsTheMotors) {
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride s(descent_override(core::Action::kDescent), 1.0f, 12, t0);
    const auto type_at = [&](std::chrono::milliseconds t) -> std::optional<std::uint8_t> {
        const auto p = s.due(t0 + t);
        if (!p) {
            return std::nullopt;
        }
        return p->payload().empty() ? 0xFF : p->payload()[0];
    };
    EXPECT_EQ(type_at(0ms), 8);              // velocityWorld
    EXPECT_EQ(type_at(10ms), std::nullopt);  // not due: one per 20 ms
    EXPECT_EQ(type_at(20ms), 8);
    EXPECT_EQ(type_at(499ms), 8);
    EXPECT_EQ(type_at(520ms), 4);  // altHold: the descent, roll/pitch held, z velocity down
    EXPECT_EQ(s.phase(t0 + 1499ms), StockOverride::Phase::kDescent);
    EXPECT_EQ(type_at(1500ms), 0);  // stop: motors off
    EXPECT_EQ(type_at(1780ms), 0);
    EXPECT_EQ(s.phase(t0 + 1800ms), StockOverride::Phase::kDone);
    EXPECT_EQ(type_at(1800ms), std::nullopt);
}

TEST(StockOverride, ALeveloutAloneIsHeldUntilReleased) {
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride s(descent_override(core::Action::kLevelout), 1.0f, 12, t0);
    EXPECT_EQ(s.phase(t0 + 60s), StockOverride::Phase::kLevelout);
    const auto p = s.due(t0 + 60s);
    ASSERT_TRUE(p);
    EXPECT_EQ(four_of(*p).type, SetpointType::kVelocityWorld);
}

TEST(StockOverride, LeveloutThenDescentWaitsForTheArbiterToMoveItOn) {
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride s(descent_override(core::Action::kLeveloutThenDescent), 1.0f, 12, t0);
    EXPECT_EQ(s.phase(t0 + 10s), StockOverride::Phase::kLevelout);  // held past its 0.5 s
    s.descend_now(t0 + 3s);
    EXPECT_EQ(s.phase(t0 + 2999ms), StockOverride::Phase::kLevelout);
    EXPECT_EQ(s.phase(t0 + 3s), StockOverride::Phase::kDescent);
    EXPECT_EQ(s.phase(t0 + 3999ms), StockOverride::Phase::kDescent);  // its 1 s from 3 s
    EXPECT_EQ(s.phase(t0 + 4100ms), StockOverride::Phase::kStopping);
    EXPECT_EQ(s.phase(t0 + 4300ms), StockOverride::Phase::kDone);
    // Moved on before its levelout was over, the descent still waits for the levelout's end.
    StockOverride early(descent_override(core::Action::kLeveloutThenDescent), 1.0f, 12, t0);
    early.descend_now(t0 + 100ms);
    EXPECT_EQ(early.phase(t0 + 400ms), StockOverride::Phase::kLevelout);
    EXPECT_EQ(early.phase(t0 + 500ms), StockOverride::Phase::kDescent);
}

crtp::Override straight_down(core::Action action) {
    crtp::Override o{};  // the Kalman plan for a fault that is no outage: hover, then land
    o.action = action;
    o.levelout_timeout_ms = 500;
    o.descent_timeout_ms = 1000;
    for (const Axis a : {Axis::kX, Axis::kY, Axis::kZ}) {
        o.levelout.set(a, AxisMode::kVelocity, 0.0);
    }
    o.descent.set(Axis::kX, AxisMode::kVelocity, 0.0);
    o.descent.set(Axis::kY, AxisMode::kVelocity, 0.0);
    o.descent.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    return o;
}

TEST(StockOverride, OnlyAStraightDescentFitsTheHighLevelLand) {
    EXPECT_TRUE(fits_high_level_land(straight_down(core::Action::kDescent).descent));
    EXPECT_FALSE(fits_high_level_land(descent_override(core::Action::kDescent).descent))
        << "roll/pitch hold: the planner would hold position instead";
    core::Setpoints drifting = straight_down(core::Action::kDescent).descent;
    drifting.set(Axis::kX, AxisMode::kVelocity, 0.3);
    EXPECT_FALSE(fits_high_level_land(drifting));
    core::Setpoints to_floor = straight_down(core::Action::kDescent).descent;
    to_floor.set(Axis::kZ, AxisMode::kAbs, 0.0);
    EXPECT_TRUE(fits_high_level_land(to_floor));
    core::Setpoints hovering = to_floor;
    hovering.set(Axis::kZ, AxisMode::kAbs, 0.5);
    EXPECT_FALSE(fits_high_level_land(hovering)) << "not to the floor";
    core::Setpoints climbing = to_floor;
    climbing.set(Axis::kZ, AxisMode::kVelocity, 0.2);
    EXPECT_FALSE(fits_high_level_land(climbing)) << "not down";
    core::Setpoints accelerating;
    accelerating.set(Axis::kX, AxisMode::kAcceleration, 0.0);
    accelerating.set(Axis::kY, AxisMode::kAcceleration, 0.0);
    accelerating.set(Axis::kZ, AxisMode::kAcceleration, -1.0);
    EXPECT_TRUE(fits_high_level_land(accelerating));
    core::Setpoints raw;
    raw.set(Axis::kZ, AxisMode::kRaw, 30000.0);
    EXPECT_FALSE(fits_high_level_land(raw));
}

TEST(StockOverride, AStraightDescentIsHandedToTheHighLevelCommanderReplyByReply) {
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride s(straight_down(core::Action::kDescent), 1.2f, 12, t0);
    EXPECT_EQ(s.handover(), StockOverride::Handover::kPending);
    EXPECT_FLOAT_EQ(s.land_duration_s(), 3.0f);  // 1.2 m at 0.4 m/s
    ASSERT_TRUE(s.due(t0));                      // the levelout streams as before
    const auto go = s.due(t0 + 520ms);           // the descent begins with GO_TO_2 to here
    ASSERT_TRUE(go);
    const auto g = std::get<crtp::HlCommand>(crtp::decode_hl_command(*go));
    EXPECT_EQ(g.kind, crtp::HlCommand::Kind::kGoTo);
    EXPECT_TRUE(g.relative);
    EXPECT_EQ(g.x, 0.0f);
    EXPECT_EQ(g.y, 0.0f);
    EXPECT_EQ(g.z, 0.0f);
    EXPECT_FALSE(s.due(t0 + 560ms)) << "no setpoint while waiting: it would stop the planner";
    EXPECT_FALSE(s.on_hl_reply(8, 0, t0 + 570ms)) << "a reply to another command";
    const auto land = s.on_hl_reply(12, 0, t0 + 570ms);
    ASSERT_TRUE(land);
    const auto l = std::get<crtp::HlCommand>(crtp::decode_hl_command(*land));
    EXPECT_EQ(l.kind, crtp::HlCommand::Kind::kLand);
    EXPECT_EQ(l.z, 0.0f);
    EXPECT_TRUE(l.use_current_yaw);
    EXPECT_FLOAT_EQ(l.duration_s, 3.0f);
    const auto notify = s.on_hl_reply(8, 0, t0 + 580ms);
    ASSERT_TRUE(notify);
    EXPECT_EQ(*notify, crtp::notify_setpoint_stop());
    EXPECT_EQ(s.handover(), StockOverride::Handover::kLanding);
    // The planner lands it: nothing more is sent, no stop setpoint either, for its 3 s.
    for (auto t = 600ms; t < 3580ms; t += 20ms) {
        EXPECT_FALSE(s.due(t0 + t)) << t.count();
    }
    EXPECT_EQ(s.phase(t0 + 3570ms), StockOverride::Phase::kDescent);
    EXPECT_EQ(s.phase(t0 + 3580ms), StockOverride::Phase::kDone);
}

TEST(StockOverride, ARefusedOrUnansweredHandOverStreamsTheDescentInstead) {
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride refused(straight_down(core::Action::kDescent), 1.0f, 12, t0);
    ASSERT_TRUE(refused.due(t0 + 520ms));  // GO_TO_2
    ASSERT_TRUE(refused.on_hl_reply(12, 0, t0 + 530ms));
    EXPECT_FALSE(refused.on_hl_reply(8, 1, t0 + 540ms)) << "LAND_2 refused";
    EXPECT_EQ(refused.handover(), StockOverride::Handover::kFailed);
    const auto hover = refused.due(t0 + 560ms);
    ASSERT_TRUE(hover);
    EXPECT_EQ(four_of(*hover).type, SetpointType::kVelocityWorld);
    EXPECT_EQ(refused.phase(t0 + 1600ms), StockOverride::Phase::kStopping);

    StockOverride silent(straight_down(core::Action::kDescent), 1.0f, 12, t0);
    ASSERT_TRUE(silent.due(t0 + 520ms));
    EXPECT_FALSE(silent.due(t0 + 660ms)) << "still within the reply wait";
    const auto late = silent.due(t0 + 680ms);
    ASSERT_TRUE(late) << "no reply in 150 ms: streamed";
    EXPECT_EQ(four_of(*late).type, SetpointType::kVelocityWorld);
    EXPECT_EQ(silent.handover(), StockOverride::Handover::kFailed);
    EXPECT_FALSE(silent.on_hl_reply(12, 0, t0 + 700ms)) << "a late reply changes nothing";
}

TEST(StockOverride, BelowProtocol8TheHandOverWakesThePlannerWithGoToVersion1) {
    // Firmware 2024.04 (protocol 7) has no GO_TO_2; its GO_TO (4) plans from where the
    // vehicle is the same way (crtp_commander_high_level.c, go_to).
    const auto t0 = StockOverride::Clock::time_point{} + 100s;
    StockOverride old(straight_down(core::Action::kDescent), 1.0f, 7, t0);
    EXPECT_EQ(old.handover(), StockOverride::Handover::kPending);
    ASSERT_TRUE(old.due(t0));
    const auto go = old.due(t0 + 520ms);
    ASSERT_TRUE(go);
    EXPECT_EQ(go->payload()[0], 4);
    EXPECT_EQ(go->payload().size(), 23u);
    EXPECT_FALSE(old.on_hl_reply(12, 0, t0 + 530ms)) << "GO_TO_2 was not sent";
    const auto land = old.on_hl_reply(4, 0, t0 + 530ms);
    ASSERT_TRUE(land);
    EXPECT_EQ(std::get<crtp::HlCommand>(crtp::decode_hl_command(*land)).kind,
              crtp::HlCommand::Kind::kLand);
}

}  // namespace
}  // namespace cfguard::gateway::session
