// SPDX-License-Identifier: Apache-2.0
#include "cfguard/wire/wire.hpp"

#include "cfguard/core/pair_table.hpp"

#include <optional>
#include <utility>

namespace cfguard::wire {

namespace {

using core::first_of;
using core::second_of;

// One row per value, in the IDL's order: the tables are the mappings, the functions only look
// them up.
constexpr std::array<std::pair<core::Action, msg::Action>, core::kActionNames.size()> kActions{{
    {core::Action::kNone, msg::ACTION_NONE},
    {core::Action::kAlert, msg::ACTION_ALERT},
    {core::Action::kLevelout, msg::ACTION_LEVELOUT},
    {core::Action::kLeveloutThenDescent, msg::ACTION_LEVELOUT_THEN_DESCENT},
    {core::Action::kDescent, msg::ACTION_DESCENT},
    {core::Action::kFreefall, msg::ACTION_FREEFALL},
}};

constexpr std::array<std::pair<core::AxisMode, msg::AxisMode>, core::kAxisModeNames.size()> kModes{{
    {core::AxisMode::kAbs, msg::AXIS_ABS},
    {core::AxisMode::kVelocity, msg::AXIS_VELOCITY},
    {core::AxisMode::kRaw, msg::AXIS_RAW},
    {core::AxisMode::kAcceleration, msg::AXIS_ACCELERATION},
}};

template <class Table>
constexpr bool in_core_order(const Table& t) {
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (static_cast<std::size_t>(t[i].first) != i) {
            return false;
        }
    }
    return true;
}
static_assert(in_core_order(kActions), "kActions: one row per core::Action, in its order");
static_assert(in_core_order(kModes), "kModes: one row per core::AxisMode, in its order");

constexpr std::array<std::pair<msg::Channel, std::string_view>, 4> kChannels{{
    {msg::CHANNEL_SWEEP, "sweep"},
    {msg::CHANNEL_HEADING, "heading"},
    {msg::CHANNEL_POSITION, "position"},
    {msg::CHANNEL_OTHER, "other"},
}};
constexpr std::array<std::pair<msg::AckStatus, std::string_view>, 5> kAcks{{
    {msg::ACK_DELIVERED, "delivered"},
    {msg::ACK_REJECTED, "rejected"},
    {msg::ACK_UNSUPPORTED, "unsupported"},
    {msg::ACK_SHADOW, "shadow"},
    {msg::ACK_FAILED, "failed"},
}};
constexpr std::array<std::pair<msg::Coverage, std::string_view>, 3> kCoverages{{
    {msg::COVERAGE_LIVE, "live"},
    {msg::COVERAGE_PARTIAL, "partial"},
    {msg::COVERAGE_NONE, "none"},
}};
constexpr std::array<std::pair<msg::OperatorAction, std::string_view>, 3> kOperatorActions{{
    {msg::OPERATOR_LAND, "land"},
    {msg::OPERATOR_STOP, "stop"},
    {msg::OPERATOR_RELEASE, "release"},
}};

}  // namespace

msg::Action to_wire(core::Action a) { return second_of(kActions, a).value_or(msg::ACTION_NONE); }

core::Action to_core(msg::Action a) { return first_of(kActions, a).value_or(core::Action::kNone); }

WireAxes to_wire(const core::Setpoints& s) {
    WireAxes out{};
    for (std::size_t i = 0; i < out.size(); ++i) {
        const auto& axis = s.axes[i];
        out[i].mode(axis ? second_of(kModes, axis->mode).value_or(msg::AXIS_UNSET)
                         : msg::AXIS_UNSET);
        out[i].value(axis ? static_cast<float>(axis->value) : 0.0f);
    }
    return out;
}

core::Setpoints to_core(const WireAxes& axes) {
    core::Setpoints s;
    for (std::size_t i = 0; i < axes.size(); ++i) {
        if (const auto mode = first_of(kModes, axes[i].mode())) {
            s.set(static_cast<core::Axis>(i), *mode, axes[i].value());
        }
    }
    return s;
}

std::string_view name(msg::Action a) {
    return core::kActionNames[static_cast<std::size_t>(to_core(a))];
}

std::string_view name(msg::AxisMode m) {
    const auto mode = first_of(kModes, m);
    return mode ? core::kAxisModeNames[static_cast<std::size_t>(*mode)] : "unset";
}

std::string_view name(msg::Channel c) { return second_of(kChannels, c).value_or("other"); }

std::string_view name(msg::AckStatus s) { return second_of(kAcks, s).value_or("failed"); }

std::string_view name(msg::Coverage c) { return second_of(kCoverages, c).value_or("none"); }

std::string_view name(msg::OperatorAction a) {
    return second_of(kOperatorActions, a).value_or("unknown");
}

std::optional<msg::OperatorAction> operator_action(std::string_view name) {
    return first_of(kOperatorActions, name);
}

}  // namespace cfguard::wire
