// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/emergency_strategy.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cfguard/core/crazyflie_model.hpp"

namespace cfguard::core {

namespace {
// (4.10): the acceleration descent accelerates down at 1 m/s^2 for 1 s, then holds 1 m/s.
constexpr double kDescentAccelMps2 = 1.0;
constexpr double kDescentAccelTimeS = 1.0;

std::int64_t to_ms(double seconds) { return std::llround(std::max(seconds, 0.0) * 1000.0); }

bool acceleration_strategy(Strategy s) {
    return s == Strategy::kAcceleration || s == Strategy::kAccelerationZero;
}

bool relative_thrust(const StrategyConfig& c, const StateSnapshot& s) {
    // A fraction of 1 or more would not sink (the configuration refuses it).
    return c.base_thrust_fraction > 0.0 && c.base_thrust_fraction < 1.0 &&
           s.hover_thrust.has_value();
}
}  // namespace

double vertical_thrust(double thrust, double roll_deg, double pitch_deg) {
    constexpr double kRad = std::numbers::pi / 180.0;
    return thrust * std::cos(roll_deg * kRad) * std::cos(pitch_deg * kRad);
}

void HoverThrustEstimate::add(std::int64_t t_us, double thrust, double vz_mps, bool flying) {
    if (!flying) {
        samples_.clear();
        sum_ = 0.0;
        return;
    }
    if (!std::isfinite(thrust) || thrust <= 0.0 || !std::isfinite(vz_mps)) {
        return;
    }
    samples_.push_back({t_us, thrust, vz_mps});
    sum_ += thrust;
    while (samples_.front().t_us < t_us - kWindowUs) {
        sum_ -= samples_.front().thrust;
        samples_.pop_front();
    }
}

std::optional<double> HoverThrustEstimate::value() const {
    if (samples_.empty() || samples_.back().t_us - samples_.front().t_us < kWindowUs / 2) {
        return std::nullopt;
    }
    // vz at each end as the mean over its first / last kEndUs: one noisy sample is no climb.
    const auto end_mean = [&](auto first, auto last, std::int64_t from_us) {
        double sum = 0.0;
        int n = 0;
        for (auto it = first; it != last && std::abs(it->t_us - from_us) <= kEndUs; ++it, ++n) {
            sum += it->vz_mps;
        }
        return sum / std::max(n, 1);
    };
    const double v0 = end_mean(samples_.begin(), samples_.end(), samples_.front().t_us);
    const double v1 = end_mean(samples_.rbegin(), samples_.rend(), samples_.back().t_us);
    const double span_s =
        static_cast<double>(samples_.back().t_us - samples_.front().t_us - kEndUs) / 1e6;
    const double a = std::clamp((v1 - v0) / span_s, -kMaxAccelerationMps2, kMaxAccelerationMps2);
    return sum_ / static_cast<double>(samples_.size()) * kGravityMps2 / (kGravityMps2 + a);
}

double descent_thrust(const StrategyConfig& c, const StateSnapshot& s) {
    return relative_thrust(c, s) ? std::min(c.base_thrust_fraction * *s.hover_thrust, 65535.0)
                                 : c.base_thrust;
}

FaultClass classify_fault(std::string_view kind) {
    if (kind == "run_test") {
        return FaultClass::kRunTest;
    }
    if (kind == "scalar_freq") {
        return FaultClass::kScalarFreq;
    }
    return FaultClass::kOther;
}

std::int64_t levelout_timeout_ms(const StrategyConfig& c, const StateSnapshot& s) {
    const auto& v = s.vel_mps;
    if (acceleration_strategy(c.strategy)) {
        const double vmax = std::max({std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
        return to_ms(std::ceil(vmax / c.a_max_mps2));
    }
    // Thesis (4.11) prints max(0.5||v|| + 0.3, 2), but its text says the timeout is "capped at
    // 2 seconds": the printed max is a typo for min.
    const double speed = std::hypot(v[0], v[1], v[2]);
    return to_ms(std::min(0.5 * speed + 0.3, 2.0));
}

std::int64_t descent_timeout_ms(const StrategyConfig& c, const StateSnapshot& s, AxisMode z_mode) {
    const double z = std::max(s.altitude_m, 0.0);
    switch (z_mode) {
        case AxisMode::kRaw: {
            if (!relative_thrust(c, s)) {
                return c.descent_timeout_us / 1000;
            }
            // Modelled on half the sink g (1 - fraction): the gap is small, so a hover thrust
            // read 0.5 % high, or the drag of the descent itself, slows it by a third; the
            // touchdown ends the descent sooner.
            const double sink_mps2 = kGravityMps2 * (1.0 - c.base_thrust_fraction) / 2.0;
            return to_ms(std::sqrt(2.0 * z / sink_mps2) * (1.0 + c.descent_timeout_margin));
        }
        case AxisMode::kAcceleration: {
            const double covered =
                0.5 * kDescentAccelMps2 * kDescentAccelTimeS * kDescentAccelTimeS;
            const double t =
                z <= covered
                    ? std::sqrt(2.0 * z / kDescentAccelMps2)
                    : kDescentAccelTimeS + (z - covered) / (kDescentAccelMps2 * kDescentAccelTimeS);
            return to_ms(t * (1.0 + c.descent_timeout_margin));
        }
        case AxisMode::kAbs:
        case AxisMode::kVelocity:
            break;
    }
    return to_ms(z / c.descent_velocity_mps * (1.0 + c.descent_timeout_margin));
}

EmergencyPlan plan_emergency(FaultClass fault, const StrategyConfig& c, const StateSnapshot& s) {
    EmergencyPlan p{};
    if (fault == FaultClass::kRunTest) {
        p.levelout.set(Axis::kRoll, AxisMode::kAbs, 0.0);
        p.levelout.set(Axis::kPitch, AxisMode::kAbs, 0.0);
        p.descent = p.levelout;
        p.descent.set(Axis::kZ, AxisMode::kRaw, descent_thrust(c, s));
    } else if (acceleration_strategy(c.strategy)) {
        p.levelout_timeout_ms = levelout_timeout_ms(c, s);
        // (4.9): a = v / (-t_levelout) brings every axis to rest at the end of the levelout.
        const double t = static_cast<double>(p.levelout_timeout_ms) / 1000.0;
        const Axis axes[] = {Axis::kX, Axis::kY, Axis::kZ};
        for (std::size_t i = 0; i < 3; ++i) {
            p.levelout.set(axes[i], AxisMode::kAcceleration, t > 0.0 ? -s.vel_mps[i] / t : 0.0);
        }
        if (c.strategy == Strategy::kAcceleration) {
            p.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
            p.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
        } else {
            p.descent.set(Axis::kX, AxisMode::kAcceleration, 0.0);
            p.descent.set(Axis::kY, AxisMode::kAcceleration, 0.0);
        }
        p.descent.set(Axis::kZ, AxisMode::kAcceleration, -kDescentAccelMps2);
    } else {
        p.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
        p.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
        p.levelout.set(Axis::kZ, AxisMode::kVelocity, 0.0);
        if (c.strategy == Strategy::kPwm) {
            p.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
            p.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
            p.descent.set(Axis::kZ, AxisMode::kRaw, descent_thrust(c, s));
        } else if (fault == FaultClass::kScalarFreq) {
            // Algorithm 4 descends in z position mode to 0: at the position loop's 1.1 m/s
            // limit with its integral wound up by the floor (docs/arbiter.md), so a crash; a
            // z velocity descent keeps the touchdown at descent_velocity.
            p.descent.set(Axis::kZ, AxisMode::kVelocity, -c.descent_velocity_mps);
            p.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
            p.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
        } else {
            p.descent.set(Axis::kZ, AxisMode::kVelocity, -c.descent_velocity_mps);
            p.descent.set(Axis::kX, AxisMode::kVelocity, 0.0);
            p.descent.set(Axis::kY, AxisMode::kVelocity, 0.0);
        }
    }
    p.levelout_timeout_ms = levelout_timeout_ms(c, s);
    const AxisMode z_mode = p.descent.get(Axis::kZ)->mode;
    p.descent_timeout_ms = descent_timeout_ms(c, s, z_mode);
    if (z_mode == AxisMode::kRaw && relative_thrust(c, s)) {
        p.hover_thrust = s.hover_thrust;
    }
    return p;
}

}  // namespace cfguard::core
