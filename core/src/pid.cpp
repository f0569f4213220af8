// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/pid.hpp"

#include <algorithm>

namespace cfguard::core {

Pid::Pid(const PidGains& gains, double sample_hz, double integral_limit)
    : Pid(gains, sample_hz, PidOptions{integral_limit, 0.0, false}) {}

Pid::Pid(const PidGains& gains, double sample_hz, const PidOptions& options)
    : gains_(gains),
      dt_(sample_hz > 0.0 ? 1.0 / sample_hz : 1.0),
      options_(options),
      filter_enabled_(gains.output_cutoff_hz > 0.0),
      output_lp_(FilterKind::kLowPass, gains.output_cutoff_hz, sample_hz) {}

double Pid::update(double error) { return step(error, error); }

double Pid::update(double desired, double measured) {
    const double error = desired - measured;
    // On the measurement the derivative is of -y; on the error, of e.
    return step(error, options_.derivative_on_measurement ? -measured : error);
}

double Pid::step(double error, double derivative_input) {
    integral_ += error * dt_;
    if (options_.integral_limit > 0.0) {
        integral_ = std::clamp(integral_, -options_.integral_limit, options_.integral_limit);
    }
    const double derivative = first_ ? 0.0 : (derivative_input - previous_input_) / dt_;
    first_ = false;
    previous_input_ = derivative_input;
    double u = gains_.kp * error + gains_.ki * integral_ + gains_.kd * derivative;
    if (filter_enabled_) {
        u = output_lp_.update(u);
    }
    if (options_.output_limit > 0.0) {
        u = std::clamp(u, -options_.output_limit, options_.output_limit);
    }
    return u;
}

void Pid::reset() {
    integral_ = 0.0;
    previous_input_ = 0.0;
    first_ = true;
    output_lp_.reset();
}

void Pid::set_integral(double integral) {
    integral_ = options_.integral_limit > 0.0
                    ? std::clamp(integral, -options_.integral_limit, options_.integral_limit)
                    : integral;
}

}  // namespace cfguard::core
