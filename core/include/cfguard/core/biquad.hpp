// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>

namespace cfguard::core {

enum class FilterKind { kLowPass, kHighPass };

/// Coefficients of one second-order section, normalised so that a0 = 1:
/// y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] - a1 y[n-1] - a2 y[n-2]   (thesis (2.5), N = M = 2).
struct BiquadCoefficients {
    double b0;
    double b1;
    double b2;
    double a1;
    double a2;
};

/// Q = 1/sqrt(2): the Butterworth response of thesis (2.6).
inline constexpr double kButterworthQ = 0.70710678118654752440;

/// Bilinear-transform design of thesis (2.6)-(2.11) with K = tan(pi fc / fs), every coefficient
/// divided by a0 = K^2 + K/Q + 1. The high-pass is the same transform applied to
/// s^2 / (s^2 + s/Q + 1), whose numerator becomes (1, -2, 1). Returns nullopt unless
/// 0 < cutoff_hz < sample_hz / 2 and both are finite.
std::optional<BiquadCoefficients> design_biquad(FilterKind kind, double cutoff_hz,
                                                double sample_hz);

/// Second-order recursive filter (direct form I). The first input sets the filter to its steady
/// state for that input (low-pass output = input, high-pass output = 0), so a constant signal
/// never shows a start-up transient. An invalid design degrades to a pass-through, flagged by
/// degraded(). Not thread safe; one instance per signal.
class Biquad {
public:
    Biquad(FilterKind kind, double cutoff_hz, double sample_hz);

    /// One filter step; returns the new output.
    double update(double x);
    /// Forget the history: the next input re-initialises the steady state.
    void reset();

    [[nodiscard]] double value() const { return y1_; }
    [[nodiscard]] bool initialised() const { return initialised_; }
    [[nodiscard]] bool degraded() const { return degraded_; }
    [[nodiscard]] const BiquadCoefficients& coefficients() const { return c_; }

private:
    FilterKind kind_;
    BiquadCoefficients c_{1.0, 0.0, 0.0, 0.0, 0.0};
    bool degraded_ = false;
    bool initialised_ = false;
    double x1_ = 0.0;
    double x2_ = 0.0;
    double y1_ = 0.0;
    double y2_ = 0.0;
};

}  // namespace cfguard::core
