// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::core {

/// Table 3.1 of the thesis.
inline constexpr double kCrazyflieMassKg = 0.034;      // m_b
inline constexpr double kPropellerRadiusM = 0.022;     // r_p
inline constexpr double kThrustCoefficient = 3.38e-7;  // k_f [N s^2 / rad^2]
inline constexpr double kGravityMps2 = 9.81;

/// Thesis (3.13): thrust of one motor in grams from its PWM ratio D (0..65535).
constexpr double pwm_to_thrust_g(double pwm) { return 1.65e-9 * pwm * pwm + 9.44e-5 * pwm; }
/// (3.13) in newtons.
constexpr double pwm_to_thrust_n(double pwm) {
    return pwm_to_thrust_g(pwm) * kGravityMps2 / 1000.0;
}

}  // namespace cfguard::core
