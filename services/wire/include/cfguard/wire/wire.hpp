// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "cfguard/core/plan.hpp"
#include "override.h"
#include "telemetry.h"

namespace cfguard::wire {

/// The IDL's action for core's, and back; a code outside the IDL's enum (a newer or damaged
/// peer) reads as kNone, which asks nothing of a vehicle.
msg::Action to_wire(core::Action a);
core::Action to_core(msg::Action a);

/// A phase's setpoints as the IDL's five axes (roll, pitch, x, y, z; AXIS_UNSET where core
/// leaves an axis alone), and back. Values cross as float, as the IDL holds them.
using WireAxes = std::array<msg::AxisSetpoint, core::kAxisNames.size()>;
WireAxes to_wire(const core::Setpoints& s);
core::Setpoints to_core(const WireAxes& axes);

/// The names the JSON lines, logs and tools print: core's for actions and axis modes
/// ("unset" for AXIS_UNSET), the IDL's comments for the rest. An unknown code has a name too.
std::string_view name(msg::Action a);
std::string_view name(msg::AxisMode m);
std::string_view name(msg::Channel c);  // sweep, heading, position, other
/// The Lighthouse channels, whose updates' `basestation` is the station their light came from.
constexpr bool from_station(msg::Channel c) {
    return c == msg::CHANNEL_SWEEP || c == msg::CHANNEL_HEADING;
}
std::string_view name(msg::AckStatus s);       // delivered, rejected, unsupported, shadow, failed
std::string_view name(msg::Coverage c);        // live, partial, none
std::string_view name(msg::OperatorAction a);  // land, stop, release
/// The operator action a name stands for; none for any other name.
std::optional<msg::OperatorAction> operator_action(std::string_view name);

/// A bounded IDL string set from any text, cut to the bound the IDL declares for that field, so
/// no caller repeats a bound.
template <std::size_t N>
void put(eprosima::fastrtps::fixed_string<N>& field, std::string_view text) {
    field = std::string(text.substr(0, N));
}

}  // namespace cfguard::wire
