// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/stock_override.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cfguard/crtp/commands.hpp"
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
    if (roll_pitch && has(s, Axis::kZ, AxisMode::kVelocity)) {
        return four(T::kAltHold, T::kAltHold, protocol_version, {roll, pitch, 0.0f, vz});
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

bool fits_high_level_land(const core::Setpoints& d) {
    if (d.get(Axis::kRoll) || d.get(Axis::kPitch)) {
        return false;
    }
    const auto& z = d.get(Axis::kZ);
    const bool down = z && ((z->mode == AxisMode::kAbs && z->value <= 0.05) ||
                            (z->mode == AxisMode::kVelocity && z->value < 0.0) ||
                            (z->mode == AxisMode::kAcceleration && z->value < 0.0));
    const auto held = [&](Axis a) {
        const auto& v = d.get(a);
        return !v || ((v->mode == AxisMode::kVelocity || v->mode == AxisMode::kAcceleration) &&
                      v->value == 0.0);
    };
    return down && held(Axis::kX) && held(Axis::kY);
}

crtp::Packet stock_emergency_stop(int protocol_version) {
    return protocol_version >= 12 ? crtp::sup_emergency_stop() : crtp::loc_emergency_stop();
}

StockOverride::StockOverride(const crtp::Override& o, float altitude_m, int protocol_version,
                             Clock::time_point start)
    : action_(o.action),
      levelout_(stock_setpoint(o.levelout, altitude_m, protocol_version)),
      descent_(stock_setpoint(o.descent, altitude_m, protocol_version)),
      start_(start),
      levelout_for_(std::chrono::milliseconds(o.levelout_timeout_ms)),
      descent_for_(std::chrono::milliseconds(o.descent_timeout_ms)),
      go_to_command_(protocol_version >= 8 ? 12 : 4) {
    if (fits_high_level_land(o.descent)) {
        handover_ = Handover::kPending;
        land_duration_s_ =
            static_cast<float>(std::max(1.0, std::max(0.0, double{altitude_m}) / kLandSpeed));
    }
}

std::optional<crtp::Packet> StockOverride::on_hl_reply(std::uint8_t command, std::uint8_t result,
                                                       Clock::time_point now) {
    if (handover_ == Handover::kGoTo && command == go_to_command_) {
        if (result != 0) {
            handover_ = Handover::kFailed;
            return std::nullopt;
        }
        handover_ = Handover::kLand;
        handover_sent_ = now;
        return crtp::hl_land(0.0f, 0.0f, true, land_duration_s_);
    }
    if (handover_ == Handover::kLand && command == 8) {
        if (result != 0) {
            handover_ = Handover::kFailed;
            return std::nullopt;
        }
        handover_ = Handover::kLanding;
        landed_by_ = now + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(land_duration_s_));
        return crtp::notify_setpoint_stop();
    }
    return std::nullopt;  // a reply to something else, or late
}

void StockOverride::descend_now(Clock::time_point now) {
    if (action_ == core::Action::kLeveloutThenDescent && !descend_from_) {
        descend_from_ = std::max(now, start_ + levelout_for_);
    }
}

StockOverride::Phase StockOverride::phase(Clock::time_point now) const {
    if (handover_ == Handover::kLanding) {
        return now < landed_by_ ? Phase::kDescent : Phase::kDone;
    }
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
            switch (handover_) {
                case Handover::kPending:
                    // Relative 0: where the vehicle is; yaw kept. The planner is flying after it.
                    handover_ = Handover::kGoTo;
                    handover_sent_ = now;
                    last_ = now;
                    return go_to_command_ == 12
                               ? crtp::hl_go_to(0.0f, 0.0f, 0.0f, 0.0f, 0.5f, true)
                               : crtp::hl_go_to_v1(0.0f, 0.0f, 0.0f, 0.0f, 0.5f, true);
                case Handover::kGoTo:
                case Handover::kLand:
                    if (now - handover_sent_ < kReplyWait) {
                        return std::nullopt;  // no setpoint now: it would stop the planner
                    }
                    handover_ = Handover::kFailed;  // no reply: fly the descent from here
                    break;
                case Handover::kLanding:
                    return std::nullopt;  // the planner lands it
                case Handover::kNone:
                case Handover::kFailed:
                    break;
            }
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
