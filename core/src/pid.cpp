// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/pid.hpp"

#include <algorithm>

namespace cfguard::core {

Pid::Pid(const PidGains& gains, double sample_hz, double integral_limit)
    : gains_(gains),
      dt_(sample_hz > 0.0 ? 1.0 / sample_hz : 1.0),
      integral_limit_(integral_limit),
      filter_enabled_(gains.output_cutoff_hz > 0.0),
      output_lp_(FilterKind::kLowPass, gains.output_cutoff_hz, sample_hz) {}

double Pid::update(double error) {
    integral_ += error * dt_;
    if (integral_limit_ > 0.0) {
        integral_ = std::clamp(integral_, -integral_limit_, integral_limit_);
    }
    const double derivative = first_ ? 0.0 : (error - previous_error_) / dt_;
    first_ = false;
    previous_error_ = error;
    const double u = gains_.kp * error + gains_.ki * integral_ + gains_.kd * derivative;
    return filter_enabled_ ? output_lp_.update(u) : u;
}

void Pid::reset() {
    integral_ = 0.0;
    previous_error_ = 0.0;
    first_ = true;
    output_lp_.reset();
}

}  // namespace cfguard::core
