// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/biquad.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace cfguard::core {
namespace {

// Independent reference: the audio-EQ-cookbook form of the same prewarped bilinear Butterworth
// (w0 = 2 pi fc / fs, alpha = sin(w0) / (2Q)), derived from trigonometry rather than tan(K).
BiquadCoefficients cookbook(FilterKind kind, double fc, double fs) {
    const double w0 = 2.0 * std::numbers::pi * fc / fs;
    const double alpha = std::sin(w0) / (2.0 * kButterworthQ);
    const double c = std::cos(w0);
    const double a0 = 1.0 + alpha;
    const double b0 = kind == FilterKind::kLowPass ? (1.0 - c) / 2.0 : (1.0 + c) / 2.0;
    const double b1 = kind == FilterKind::kLowPass ? 1.0 - c : -(1.0 + c);
    return {b0 / a0, b1 / a0, b0 / a0, -2.0 * c / a0, (1.0 - alpha) / a0};
}

void expect_coefficients(const BiquadCoefficients& got, const BiquadCoefficients& want) {
    EXPECT_NEAR(got.b0, want.b0, 1e-12);
    EXPECT_NEAR(got.b1, want.b1, 1e-12);
    EXPECT_NEAR(got.b2, want.b2, 1e-12);
    EXPECT_NEAR(got.a1, want.a1, 1e-12);
    EXPECT_NEAR(got.a2, want.a2, 1e-12);
}

// Peak amplitude of the filter's answer to a unit sine at f, after the transient has died out.
double gain_at(FilterKind kind, double f, double fc, double fs) {
    Biquad filter(kind, fc, fs);
    const int settle = static_cast<int>(20.0 * fs / fc);
    const int measure = static_cast<int>(4.0 * fs / f);
    double peak = 0.0;
    for (int n = 0; n < settle + measure; ++n) {
        const double y = filter.update(std::sin(2.0 * std::numbers::pi * f * n / fs));
        if (n >= settle) {
            peak = std::max(peak, std::abs(y));
        }
    }
    return peak;
}

TEST(Biquad, QuarterSampleRateLowPassHasClosedFormCoefficients) {
    // Given fc = fs/4, K = tan(pi/4) = 1 and K/Q = sqrt(2): a0 = 2 + sqrt(2).
    const auto c = design_biquad(FilterKind::kLowPass, 25.0, 100.0);
    ASSERT_TRUE(c.has_value());
    const double s2 = std::sqrt(2.0);
    EXPECT_NEAR(c->b0, 1.0 - 1.0 / s2, 1e-15);  // 1 / (2 + sqrt 2)
    EXPECT_NEAR(c->b1, 2.0 - s2, 1e-15);
    EXPECT_NEAR(c->b2, 1.0 - 1.0 / s2, 1e-15);
    EXPECT_NEAR(c->a1, 0.0, 1e-15);
    EXPECT_NEAR(c->a2, 3.0 - 2.0 * s2, 1e-15);  // (2 - sqrt 2) / (2 + sqrt 2)
}

TEST(Biquad, ThesisVelocityFilterMatchesCookbookDesign) {
    // 0.3 Hz at 100 Hz: the ||v|| filter of thesis 4.2.
    const auto c = design_biquad(FilterKind::kLowPass, 0.3, 100.0);
    ASSERT_TRUE(c.has_value());
    expect_coefficients(*c, cookbook(FilterKind::kLowPass, 0.3, 100.0));
}

TEST(Biquad, HighPassMatchesCookbookDesign) {
    // 1 Hz at 500 Hz: the accelerometer high-pass of thesis 4.5.
    const auto c = design_biquad(FilterKind::kHighPass, 1.0, 500.0);
    ASSERT_TRUE(c.has_value());
    expect_coefficients(*c, cookbook(FilterKind::kHighPass, 1.0, 500.0));
}

TEST(Biquad, RejectsCutoffAtOrAboveNyquistAndNonPositive) {
    EXPECT_FALSE(design_biquad(FilterKind::kLowPass, 50.0, 100.0));
    EXPECT_FALSE(design_biquad(FilterKind::kLowPass, 0.0, 100.0));
    EXPECT_FALSE(design_biquad(FilterKind::kLowPass, 1.0, 0.0));
    EXPECT_FALSE(design_biquad(FilterKind::kLowPass, NAN, 100.0));
}

TEST(Biquad, DegradedFilterPassesInputThrough) {
    Biquad f(FilterKind::kLowPass, 60.0, 100.0);
    EXPECT_TRUE(f.degraded());
    EXPECT_EQ(f.update(3.5), 3.5);
    EXPECT_EQ(f.update(-1.0), -1.0);
}

TEST(Biquad, LowPassOutputIsZeroBeforeFirstInput) {
    const Biquad f(FilterKind::kLowPass, 0.3, 100.0);
    EXPECT_EQ(f.value(), 0.0);
    EXPECT_FALSE(f.initialised());
}

TEST(Biquad, LowPassStartsAtSteadyStateOfFirstInput) {
    Biquad f(FilterKind::kLowPass, 0.3, 100.0);
    for (int i = 0; i < 100; ++i) {
        EXPECT_NEAR(f.update(1.7), 1.7, 1e-12) << "step " << i;
    }
}

TEST(Biquad, HighPassStartsAtZeroForConstantInput) {
    Biquad f(FilterKind::kHighPass, 1.0, 500.0);
    for (int i = 0; i < 100; ++i) {
        EXPECT_NEAR(f.update(9.81), 0.0, 1e-12) << "step " << i;
    }
}

TEST(Biquad, LowPassStepResponseSettlesAtOneWithButterworthOvershoot) {
    // A second-order step response overshoots by exp(-pi zeta / sqrt(1 - zeta^2)); with
    // zeta = 1/sqrt 2 that is exp(-pi) = 4.32 %. At fc/fs = 0.003 the discrete filter is close
    // to the continuous one.
    Biquad f(FilterKind::kLowPass, 0.3, 100.0);
    f.update(0.0);
    double peak = 0.0;
    double y = 0.0;
    for (int i = 0; i < 3000; ++i) {
        y = f.update(1.0);
        peak = std::max(peak, y);
    }
    EXPECT_NEAR(y, 1.0, 1e-6);
    EXPECT_NEAR(peak, 1.0432, 0.001);
}

TEST(Biquad, GainAtCutoffIsMinusThreeDecibels) {
    // The bilinear transform with K = tan(pi fc / fs) maps the analog cut-off exactly.
    EXPECT_NEAR(gain_at(FilterKind::kLowPass, 5.0, 5.0, 100.0), 1.0 / std::sqrt(2.0), 2e-3);
    EXPECT_NEAR(gain_at(FilterKind::kHighPass, 5.0, 5.0, 100.0), 1.0 / std::sqrt(2.0), 2e-3);
}

TEST(Biquad, LowPassRemovesNyquistAndHighPassKeepsIt) {
    Biquad lp(FilterKind::kLowPass, 5.0, 100.0);
    Biquad hp(FilterKind::kHighPass, 5.0, 100.0);
    double ylp = 0.0;
    double yhp = 0.0;
    for (int n = 0; n < 2000; ++n) {
        const double x = (n % 2 == 0) ? 1.0 : -1.0;
        ylp = lp.update(x);
        yhp = hp.update(x);
    }
    EXPECT_NEAR(ylp, 0.0, 1e-9);  // numerator (1 + z^-1)^2 vanishes at z = -1
    EXPECT_NEAR(std::abs(yhp), 1.0, 1e-9);
}

TEST(Biquad, ResetReinitialisesSteadyState) {
    Biquad f(FilterKind::kLowPass, 0.3, 100.0);
    f.update(0.0);
    f.update(10.0);
    f.reset();
    EXPECT_NEAR(f.update(4.0), 4.0, 1e-12);
}

}  // namespace
}  // namespace cfguard::core
