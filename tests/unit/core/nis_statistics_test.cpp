// SPDX-License-Identifier: Apache-2.0
// The NIS of a consistent Kalman filter is chi-squared with one degree of freedom (thesis 4.2,
// Fig. 4.7): checks the synthetic generator and nis() together.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "cfguard/core/nis.hpp"

namespace cfguard::core {
namespace {

// Random-walk position observed with white noise, filtered by the matching scalar Kalman filter.
// `assumed_r` is the measurement variance the filter believes; the truth uses r.
std::vector<double> simulate_nis(double assumed_r, int steps, unsigned seed) {
    constexpr double q = 1e-4;
    constexpr double r = 1e-2;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> process(0.0, std::sqrt(q));
    std::normal_distribution<double> noise(0.0, std::sqrt(r));
    double x = 0.0;
    double xhat = 0.0;
    double p = 1.0;
    std::vector<double> out;
    out.reserve(static_cast<std::size_t>(steps));
    for (int k = 0; k < steps; ++k) {
        x += process(rng);
        p += q;
        const double y = x + noise(rng);
        const double eps = y - xhat;
        const double s = p + assumed_r;
        out.push_back(*nis(eps, s));
        const double gain = p / s;
        xhat += gain * eps;
        p *= (1.0 - gain);
    }
    out.erase(out.begin(), out.begin() + 200);  // drop the start-up transient
    return out;
}

double chi2_1_cdf(double x) { return x <= 0.0 ? 0.0 : std::erf(std::sqrt(x / 2.0)); }

// Kolmogorov-Smirnov distance between the sample and chi2(1).
double ks_distance(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const double n = static_cast<double>(v.size());
    double d = 0.0;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const double f = chi2_1_cdf(v[i]);
        d = std::max({d, f - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - f});
    }
    return d;
}

double mean(const std::vector<double>& v) {
    double s = 0.0;
    for (const double x : v) {
        s += x;
    }
    return s / static_cast<double>(v.size());
}

TEST(NisStatistics, ConsistentFilterHasUnitMeanAndChiSquaredOneDistribution) {
    const auto eta = simulate_nis(1e-2, 20200, 42);
    const double n = static_cast<double>(eta.size());
    // chi2(1) has variance 2: the mean of n samples is within 5 sqrt(2/n) of 1.
    EXPECT_NEAR(mean(eta), 1.0, 5.0 * std::sqrt(2.0 / n));
    // KS critical value at alpha = 0.01 is 1.63 / sqrt(n).
    EXPECT_LT(ks_distance(eta), 1.63 / std::sqrt(n));
}

TEST(NisStatistics, OverconfidentFilterIsDetectedAsInconsistent) {
    // The same data through a filter that believes r is 4x smaller: NIS mean well above 1.
    const auto eta = simulate_nis(2.5e-3, 20200, 42);
    EXPECT_GT(mean(eta), 2.0);
    EXPECT_GT(ks_distance(eta), 0.1);
}

}  // namespace
}  // namespace cfguard::core
