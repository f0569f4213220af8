// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/biquad.hpp"

#include <cmath>
#include <numbers>

namespace cfguard::core {

std::optional<BiquadCoefficients> design_biquad(FilterKind kind, double cutoff_hz,
                                                double sample_hz) {
    if (!std::isfinite(cutoff_hz) || !std::isfinite(sample_hz) || cutoff_hz <= 0.0 ||
        sample_hz <= 0.0 || cutoff_hz >= sample_hz / 2.0) {
        return std::nullopt;
    }
    const double k = std::tan(std::numbers::pi * cutoff_hz / sample_hz);
    const double k2 = k * k;
    const double a0 = k2 + k / kButterworthQ + 1.0;
    BiquadCoefficients c{};
    c.a1 = 2.0 * (k2 - 1.0) / a0;
    c.a2 = (k2 - k / kButterworthQ + 1.0) / a0;
    if (kind == FilterKind::kLowPass) {
        c.b0 = k2 / a0;
        c.b1 = 2.0 * c.b0;
        c.b2 = c.b0;
    } else {
        c.b0 = 1.0 / a0;
        c.b1 = -2.0 * c.b0;
        c.b2 = c.b0;
    }
    return c;
}

Biquad::Biquad(FilterKind kind, double cutoff_hz, double sample_hz) : kind_(kind) {
    if (const auto c = design_biquad(kind, cutoff_hz, sample_hz)) {
        c_ = *c;
    } else {
        degraded_ = true;
    }
}

double Biquad::update(double x) {
    if (degraded_) {
        y1_ = x;
        initialised_ = true;
        return x;
    }
    if (!initialised_) {
        x1_ = x2_ = x;
        y1_ = y2_ = (kind_ == FilterKind::kLowPass) ? x : 0.0;
        initialised_ = true;
    }
    const double y = c_.b0 * x + c_.b1 * x1_ + c_.b2 * x2_ - c_.a1 * y1_ - c_.a2 * y2_;
    x2_ = x1_;
    x1_ = x;
    y2_ = y1_;
    y1_ = y;
    return y;
}

void Biquad::reset() {
    initialised_ = false;
    x1_ = x2_ = y1_ = y2_ = 0.0;
}

}  // namespace cfguard::core
