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

/// What varies between the thesis' PID and the firmware's (reference §11.1, pid.c).
struct PidOptions {
    double integral_limit = 0.0;             // |I| clamp, >= 0 (0: no clamp)
    double output_limit = 0.0;               // |u| clamp after the filter, >= 0 (0: none)
    bool derivative_on_measurement = false;  // D = -(y(k) - y(k-1)) / h, as pid.c does

    bool operator==(const PidOptions&) const = default;
};

/// Discrete PID of thesis (2.2), u = Kp e + Ki I + Kd D with D = (e(k) - e(k-1)) / h, and a
/// second-order low-pass (2.5)-(2.11) on the output as in Table 5.2. The integral is
/// I(k) = I(k-1) + e(k) h: (2.2) prints it without h, which only rescales Ki; with h, Ki is per
/// second like the firmware's pid.c, whose loop the Table 5.2 gains were tuned in. PidOptions
/// give the firmware's variant (derivative on the measurement, integral and output limits),
/// which the simulated vehicle's cascaded controller runs. The first step has no derivative
/// kick. Not thread safe.
class Pid {
public:
    /// sample_hz > 0; integral_limit >= 0 (0: no clamp).
    Pid(const PidGains& gains, double sample_hz, double integral_limit = 0.0);
    Pid(const PidGains& gains, double sample_hz, const PidOptions& options);

    /// One step with error e = setpoint - measurement (derivative on the error); returns the
    /// filtered output.
    double update(double error);
    /// One step from the setpoint and the measurement (the derivative follows the options).
    double update(double desired, double measured);
    void reset();
    /// Sets the accumulated integral (clamped to the integral limit), e.g. to carry it across
    /// a re-initialisation.
    void set_integral(double integral);

    [[nodiscard]] double integral() const { return integral_; }
    [[nodiscard]] bool output_filtered() const { return filter_enabled_; }

private:
    double step(double error, double derivative_input);

    PidGains gains_;
    double dt_;
    PidOptions options_;
    bool filter_enabled_;
    Biquad output_lp_;
    double integral_ = 0.0;
    double previous_input_ = 0.0;
    bool first_ = true;
};

}  // namespace cfguard::core
