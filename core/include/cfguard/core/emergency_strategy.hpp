// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string_view>

#include "cfguard/core/plan.hpp"

namespace cfguard::core {

/// Emergency control strategies of thesis 4.3 (Table 5.3 rows).
enum class Strategy : std::uint8_t {
    kKalman,            // velocity levelout and z velocity descent on the EKF's prediction
    kAcceleration,      // acceleration levelout (4.7)-(4.9), roll/pitch hold + z acc descent
    kAccelerationZero,  // acceleration levelout, x/y acceleration 0 + z acc descent
    kPwm,               // velocity levelout, roll/pitch hold + reduced-thrust (raw) descent
};
inline constexpr std::array<std::string_view, 4> kStrategyNames{"kalman", "acceleration",
                                                                "acceleration_zero", "pwm"};

struct StrategyConfig {
    Strategy strategy = Strategy::kKalman;
    double a_max_mps2 = 3.0;  // thesis 4.3: maximum achievable acceleration, > 0
    // Speed of the Kalman strategy's z-velocity descent, m/s, > 0. The thesis descended in z
    // position mode to 0, at the position loop's 1 m/s limit; that arrives at 1.1 m/s, on the
    // crash line, so the descent is a velocity one at this speed.
    double descent_velocity_mps = 0.7;
    // Raw descent thrust as a fraction of the vehicle's own hover thrust (the mean thrust its
    // controller commanded over the last seconds of flight, HoverThrustEstimate), in [0, 0.995];
    // 0: always base_thrust. A command is a force on the firmware's battery-compensated scale,
    // so the vehicle sinks at g (1 - fraction) whatever its mass and battery.
    double base_thrust_fraction = 0.985;
    // Raw descent thrust, PWM ratio 0..65535, below hover: used when the fraction is 0 or the
    // vehicle's hover thrust is not known (no thrust in its telemetry, or too short a flight).
    double base_thrust = 34000.0;
    std::int64_t descent_timeout_us = 4000000;  // duration of an absolute raw-thrust descent, > 0
    // Added to a modelled descent time (z abs or acceleration), as a fraction of it, >= 0:
    // the model assumes the ideal speed profile, and a timeout that ends with the vehicle
    // still in the air drops it; a touchdown report ends the descent sooner.
    double descent_timeout_margin = 0.5;

    bool operator==(const StrategyConfig&) const = default;
};

/// Which branch of Algorithm 4 a fault takes.
enum class FaultClass : std::uint8_t { kRunTest, kScalarFreq, kOther };
FaultClass classify_fault(std::string_view kind);

/// The latest state when an action starts: velocity (m/s, world frame), altitude (m) and the
/// vehicle's hover thrust (PWM ratio) when it is known.
struct StateSnapshot {
    std::array<double, 3> vel_mps{};
    double altitude_m = 0.0;
    std::optional<double> hover_thrust;
};

/// The vertical share of a body-z thrust at a roll and pitch (degrees): what holds the weight.
/// A vehicle on a circle commands more than its hover thrust (3 m/s on 1.4 m: 1 / cos 33 deg =
/// 1.19 times), and 98.5 % of that, levelled, would climb.
double vertical_thrust(double thrust, double roll_deg, double pitch_deg);

/// The thrust a vehicle needs to hover, from what its controller commanded (`stabilizer.thrust`,
/// its vertical share by vertical_thrust) over the last `kWindowUs` of flight. Over a window the
/// mean thrust F is m (g + a), a the mean vertical acceleration, (vz at its end - vz at its
/// start) / its length, so the hover thrust is F g / (g + a): without that a take-off climb
/// (0 to 0.5 m/s in 1 s) would read 5 % high, and a descent on 98.5 % of it would climb. Each
/// end's vz is the mean of its kEndUs, and a is bounded to +-0.5 m/s^2 (5 %, a take-off's): an
/// estimate that jumps, as under Lighthouse noise, is not a climb. Known once the flight has lasted
/// half the window; landing (not flying) forgets it. Samples whose thrust is not finite or not
/// above 0, or whose vz is not finite, are ignored. Not thread safe.
class HoverThrustEstimate {
public:
    static constexpr std::int64_t kWindowUs = 2000000;
    static constexpr double kMaxAccelerationMps2 = 0.5;
    static constexpr std::int64_t kEndUs = 250000;

    void add(std::int64_t t_us, double thrust, double vz_mps, bool flying);
    [[nodiscard]] std::optional<double> value() const;

private:
    struct Sample {
        std::int64_t t_us;
        double thrust;
        double vz_mps;
    };
    std::deque<Sample> samples_;
    double sum_ = 0.0;
};

/// The raw thrust of a descent: base_thrust_fraction of the hover thrust when both are known
/// (at most full thrust, 65535), else base_thrust.
double descent_thrust(const StrategyConfig& c, const StateSnapshot& s);

/// What the vehicle is told for one action: both phases' setpoints and durations.
struct EmergencyPlan {
    std::int64_t levelout_timeout_ms;
    std::int64_t descent_timeout_ms;
    Setpoints levelout;
    Setpoints descent;
    // The hover thrust a raw descent's thrust was taken from; empty when it is the absolute
    // base_thrust (or the descent is not on raw thrust).
    std::optional<double> hover_thrust;

    bool operator==(const EmergencyPlan&) const = default;
};

/// Levelout timeout: Kalman and PWM strategies (4.11) min(0.5 ||v|| + 0.3, 2) s; acceleration
/// strategies (4.7)-(4.8) ceil(max_i |v_i| / a_max) s.
std::int64_t levelout_timeout_ms(const StrategyConfig& c, const StateSnapshot& s);

/// Descent timeout for a descent whose z axis is `z_mode`: an absolute raw thrust has no model,
/// so it gets the fixed descent_timeout; a relative one is modelled on half its sink
/// g (1 - fraction) from rest, sqrt(2 altitude / that); z velocity or position (Kalman) altitude /
/// descent_velocity; z acceleration (4.10): 1 m/s^2 for 1 s covers 0.5 m, the rest at 1 m/s. The
/// modelled ones are lengthened by descent_timeout_margin.
std::int64_t descent_timeout_ms(const StrategyConfig& c, const StateSnapshot& s, AxisMode z_mode);

/// Setpoints of thesis Algorithm 4 for the fault class, with the strategy deciding the
/// non-run-test branches (a run test always holds roll and pitch and descends on base thrust,
/// the thesis' choice for noise faults in 6.1 and 7), and the durations above.
EmergencyPlan plan_emergency(FaultClass fault, const StrategyConfig& c, const StateSnapshot& s);

}  // namespace cfguard::core
