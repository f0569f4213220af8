// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "cfguard/core/biquad.hpp"

namespace cfguard::core {

struct PidGains {
    double kp;
    double ki;
    double kd;
    double output_cutoff_hz;  // second-order low-pass on the output; <= 0 disables it

    bool operator==(const PidGains&) const = default;
};

/// Table 5.2: the acceleration-based emergency strategy's controllers (thesis 4.3).
inline constexpr PidGains kAccelerationPidX{15.0, 0.04, 1.0, 15.0};
inline constexpr PidGains kAccelerationPidY{15.0, 0.04, 1.0, 15.0};
inline constexpr PidGains kAccelerationPidZ{12.0, 0.01, 1.0, 15.0};

/// Discrete PID of thesis (2.2), u = Kp e + Ki I + Kd D with D = (e(k) - e(k-1)) / h, and a
/// second-order low-pass (2.5)-(2.11) on the output as in Table 5.2. The integral is
/// I(k) = I(k-1) + e(k) h: (2.2) prints it without h, which only rescales Ki; with h, Ki is per
/// second like the firmware's pid.c, whose loop the Table 5.2 gains were tuned in. The
/// integral is clamped to +-integral_limit. The first step has no derivative kick. Not thread
/// safe.
class Pid {
public:
    /// sample_hz > 0; integral_limit >= 0 (0: no clamp).
    Pid(const PidGains& gains, double sample_hz, double integral_limit = 0.0);

    /// One step with error e = setpoint - measurement; returns the filtered output.
    double update(double error);
    void reset();

    [[nodiscard]] double integral() const { return integral_; }
    [[nodiscard]] bool output_filtered() const { return filter_enabled_; }

private:
    PidGains gains_;
    double dt_;
    double integral_limit_;
    bool filter_enabled_;
    Biquad output_lp_;
    double integral_ = 0.0;
    double previous_error_ = 0.0;
    bool first_ = true;
};

}  // namespace cfguard::core
