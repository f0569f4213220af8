// SPDX-License-Identifier: Apache-2.0
// Expected codes from the IDL's enum declarations (idl/override.idl, idl/telemetry.idl) and the
// names from the JSON lines documented in docs/dds.md, written out here by hand.
#include <gtest/gtest.h>

#include <string>

#include "cfguard/wire/wire.hpp"
#include "fault.h"

namespace cfguard::wire {
namespace {

TEST(Wire, EveryActionHasTheIdlCodeOfItsPlaceAndComesBack) {
    using core::Action;
    const std::array<std::pair<Action, msg::Action>, 6> expected{{
        {Action::kNone, msg::ACTION_NONE},
        {Action::kAlert, msg::ACTION_ALERT},
        {Action::kLevelout, msg::ACTION_LEVELOUT},
        {Action::kLeveloutThenDescent, msg::ACTION_LEVELOUT_THEN_DESCENT},
        {Action::kDescent, msg::ACTION_DESCENT},
        {Action::kFreefall, msg::ACTION_FREEFALL},
    }};
    for (const auto& [a, w] : expected) {
        EXPECT_EQ(to_wire(a), w);
        EXPECT_EQ(to_core(w), a);
    }
    EXPECT_EQ(static_cast<int>(msg::ACTION_FREEFALL), 5);
}

TEST(Wire, AnActionCodeBeyondTheIdlReadsAsNoneAndIsNamedSo) {
    const auto unknown = static_cast<msg::Action>(17);
    EXPECT_EQ(to_core(unknown), core::Action::kNone);
    EXPECT_EQ(name(unknown), "none");
}

TEST(Wire, ActionNamesAreCoresNames) {
    EXPECT_EQ(name(msg::ACTION_LEVELOUT_THEN_DESCENT), "levelout_then_descent");
    EXPECT_EQ(name(msg::ACTION_FREEFALL), "freefall");
    EXPECT_EQ(name(msg::ACTION_ALERT), "alert");
}

TEST(Wire, SetpointsGoToTheirAxisSlotAndUnsetAxesStayUnset) {
    core::Setpoints s;
    s.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.25);
    s.set(core::Axis::kRoll, core::AxisMode::kAbs, 0.0);
    s.set(core::Axis::kY, core::AxisMode::kAcceleration, 1.5);
    const WireAxes w = to_wire(s);
    EXPECT_EQ(w[0].mode(), msg::AXIS_ABS);  // roll
    EXPECT_EQ(w[1].mode(), msg::AXIS_UNSET);
    EXPECT_EQ(w[2].mode(), msg::AXIS_UNSET);
    EXPECT_EQ(w[3].mode(), msg::AXIS_ACCELERATION);  // y
    EXPECT_FLOAT_EQ(w[3].value(), 1.5f);
    EXPECT_EQ(w[4].mode(), msg::AXIS_VELOCITY);  // z
    EXPECT_FLOAT_EQ(w[4].value(), -0.25f);
    EXPECT_EQ(to_core(w), s);  // values exact in float
}

TEST(Wire, ARawThrustCrossesAsFloat) {
    core::Setpoints s;
    s.set(core::Axis::kZ, core::AxisMode::kRaw, 0.1);
    const core::Setpoints back = to_core(to_wire(s));
    ASSERT_TRUE(back.get(core::Axis::kZ));
    EXPECT_EQ(back.get(core::Axis::kZ)->mode, core::AxisMode::kRaw);
    EXPECT_EQ(back.get(core::Axis::kZ)->value, static_cast<double>(0.1f));
}

TEST(Wire, AnAxisModeBeyondTheIdlLeavesTheAxisAlone) {
    WireAxes w{};
    w[2].mode(static_cast<msg::AxisMode>(9));
    w[2].value(3.0f);
    EXPECT_FALSE(to_core(w).get(core::Axis::kX));
    EXPECT_EQ(name(w[2].mode()), "unset");
}

TEST(Wire, StatusNamesAsTheToolsPrintThem) {
    EXPECT_EQ(name(msg::AXIS_UNSET), "unset");
    EXPECT_EQ(name(msg::AXIS_ACCELERATION), "acceleration");
    EXPECT_EQ(name(msg::CHANNEL_HEADING), "heading");
    EXPECT_EQ(name(msg::CHANNEL_OTHER), "other");
    EXPECT_EQ(name(static_cast<msg::Channel>(8)), "other");
    EXPECT_EQ(name(msg::ACK_SHADOW), "shadow");
    EXPECT_EQ(name(msg::ACK_UNSUPPORTED), "unsupported");
    EXPECT_EQ(name(static_cast<msg::AckStatus>(8)), "failed");
    EXPECT_EQ(name(msg::COVERAGE_PARTIAL), "partial");
    EXPECT_EQ(name(static_cast<msg::Coverage>(8)), "none");
}

TEST(Wire, OperatorActionsByNameAndBack) {
    EXPECT_EQ(name(msg::OPERATOR_LAND), "land");
    EXPECT_EQ(name(msg::OPERATOR_STOP), "stop");
    EXPECT_EQ(name(msg::OPERATOR_RELEASE), "release");
    EXPECT_EQ(name(static_cast<msg::OperatorAction>(8)), "unknown");
    EXPECT_EQ(operator_action("land"), msg::OPERATOR_LAND);
    EXPECT_EQ(operator_action("release"), msg::OPERATOR_RELEASE);
    EXPECT_FALSE(operator_action("Land")) << "names are exact";
    EXPECT_FALSE(operator_action(""));
}

TEST(Wire, PutCutsTextToTheFieldsIdlBound) {
    msg::FaultEvent f;  // source: string<47>, channel: string<31>
    const std::string long_text(60, 'x');
    put(f.source(), long_text);
    EXPECT_EQ(std::string(f.source().c_str()), std::string(47, 'x'));
    put(f.channel(), long_text);
    EXPECT_EQ(std::string(f.channel().c_str()).size(), 31u);
}

TEST(Wire, PutOfShorterTextLeavesNothingOfTheLongerOne) {
    msg::FaultEvent f;
    put(f.source(), std::string(47, 'x'));
    put(f.source(), "cfguard-outage@lab");
    EXPECT_EQ(std::string(f.source().c_str()), "cfguard-outage@lab");
}

}  // namespace
}  // namespace cfguard::wire
