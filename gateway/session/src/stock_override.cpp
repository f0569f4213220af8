// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/stock_override.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cfguard/crtp/setpoint.hpp"

namespace cfguard::gateway::session {

namespace {
using core::Axis;
using core::AxisMode;

float deg(double rad) { return static_cast<float>(rad * 180.0 / std::numbers::pi); }

bool has(const core::Setpoints& s, Axis a, AxisMode m) {
    const auto& v = s.get(a);
    return v && v->mode == m;
}
float value(const core::Setpoints& s, Axis a) {
    const auto& v = s.get(a);
    return v ? static_cast<float>(v->value) : 0.0f;
}

crtp::Packet four(crtp::SetpointType modern, crtp::SetpointType legacy, int protocol,
                  std::array<float, 4> v) {
    const crtp::Setpoint sp = crtp::FourFloatSetpoint{protocol <= 8 ? legacy : modern, v};
    return std::get<crtp::Packet>(crtp::encode_setpoint(sp));  // four floats always fit
}
}  // namespace

crtp::Packet stock_setpoint(const core::Setpoints& s, float altitude_m, int protocol_version) {
    using T = crtp::SetpointType;
    const bool roll_pitch = s.get(Axis::kRoll).has_value() || s.get(Axis::kPitch).has_value();
    const float roll = deg(value(s, Axis::kRoll));
    const float pitch = deg(value(s, Axis::kPitch));
    if (roll_pitch && has(s, Axis::kZ, AxisMode::kRaw)) {
        const double thrust = std::clamp(value(s, Axis::kZ), 0.0f, 65535.0f);
        return crtp::encode_rpyt({roll, pitch, 0.0f, static_cast<std::uint16_t>(thrust)});
    }
    // z: a position target, or a velocity (0 unless the plan says otherwise).
    std::optional<float> z_target;
    float vz = 0.0f;
    if (const auto& z = s.get(Axis::kZ)) {
        switch (z->mode) {
            case AxisMode::kAbs:
                z_target = static_cast<float>(z->value);
                break;
            case AxisMode::kVelocity:
                vz = static_cast<float>(z->value);
                break;
            case AxisMode::kAcceleration:
                if (z->value < 0.0) {
                    z_target = 0.0f;  // no acceleration mode: descend on position
                }
                break;
            case AxisMode::kRaw:
                z_target = altitude_m;  // raw thrust without roll/pitch: hold the height
                break;
        }
    } else if (roll_pitch) {
        z_target = altitude_m;
    }
    if (roll_pitch) {
        return four(T::kZDistance, T::kZDistanceLegacy, protocol_version,
                    {roll, pitch, 0.0f, z_target.value_or(altitude_m)});
    }
    const auto horizontal = [&](Axis a) {
        return has(s, a, AxisMode::kVelocity) ? value(s, a) : 0.0f;
    };
    if (z_target) {
        return four(T::kHover, T::kHoverLegacy, protocol_version,
                    {horizontal(Axis::kX), horizontal(Axis::kY), 0.0f, *z_target});
    }
    return four(T::kVelocityWorld, T::kVelocityWorldLegacy, protocol_version,
                {horizontal(Axis::kX), horizontal(Axis::kY), vz, 0.0f});
}

StockOverride::StockOverride(const crtp::Override& o, float altitude_m, int protocol_version,
                             Clock::time_point start)
    : action_(o.action),
      levelout_(stock_setpoint(o.levelout, altitude_m, protocol_version)),
      descent_(stock_setpoint(o.descent, altitude_m, protocol_version)),
      start_(start),
      levelout_for_(std::chrono::milliseconds(o.levelout_timeout_ms)),
      descent_for_(std::chrono::milliseconds(o.descent_timeout_ms)) {}

void StockOverride::descend_now(Clock::time_point now) {
    if (action_ == core::Action::kLeveloutThenDescent && !descend_from_) {
        descend_from_ = std::max(now, start_ + levelout_for_);
    }
}

StockOverride::Phase StockOverride::phase(Clock::time_point now) const {
    const bool held = action_ == core::Action::kLevelout ||
                      (action_ == core::Action::kLeveloutThenDescent && !descend_from_);
    if (held || now - start_ < levelout_for_) {
        return Phase::kLevelout;
    }
    // The descent's own clock: from the levelout's end, or from when the arbiter moved it on.
    const auto t = now - (descend_from_ ? *descend_from_ - levelout_for_ : start_);
    if (t < levelout_for_) {
        return Phase::kLevelout;  // moved on, but not yet there
    }
    if (t < levelout_for_ + descent_for_) {
        return Phase::kDescent;
    }
    if (t < levelout_for_ + descent_for_ + kStopFor) {
        return Phase::kStopping;
    }
    return Phase::kDone;
}

std::optional<crtp::Packet> StockOverride::due(Clock::time_point now) {
    if (last_ && now - *last_ < kPeriod) {
        return std::nullopt;
    }
    switch (phase(now)) {
        case Phase::kLevelout:
            last_ = now;
            return levelout_;
        case Phase::kDescent:
            last_ = now;
            return descent_;
        case Phase::kStopping:
            last_ = now;
            return std::get<crtp::Packet>(crtp::encode_setpoint(crtp::StopSetpoint{}));
        case Phase::kDone:
            break;
    }
    return std::nullopt;
}

}  // namespace cfguard::gateway::session
