// SPDX-License-Identifier: Apache-2.0
// The shipped CUSUM drift, forgetting and threshold (not given by the thesis) were chosen so
// that a consistent filter's NIS (chi2 with 1 degree of freedom, thesis Fig. 4.7) never raises
// a run-test fault, while an injected sweep noise of 4 sigma_R does within a second
// (docs/detectors.md). These tests hold the defaults to both halves of that choice.
#include <gtest/gtest.h>

#include <random>

#include "cfguard/core/detector_config.hpp"
#include "cfguard/core/residual_detector.hpp"

namespace cfguard::core {
namespace {

struct Outcome {
    long violations = 0;
    long faults = 0;
    std::int64_t first_fault_us = -1;
};

// `hours` of updates at `rate_hz` whose NIS is `scale` * chi2(1), at a constant speed.
Outcome run(const ResidualChannelConfig& channel, double scale, double speed_mps, double seconds,
            double rate_hz, unsigned seed) {
    ResidualConfig cfg = default_detector_config().residual;
    cfg.channels = {channel};
    ResidualDetector d(cfg);
    d.on_state(speed_mps);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    Outcome o;
    const auto period_us = static_cast<std::int64_t>(1e6 / rate_hz);
    const auto steps = static_cast<std::int64_t>(seconds * rate_hz);
    for (std::int64_t k = 0; k < steps; ++k) {
        const double z = n(rng);
        const auto step = d.on_update(k * period_us, 0, scale * z * z);
        o.violations += step.violation ? 1 : 0;
        if (step.change == FaultChange::kActivated) {
            ++o.faults;
            if (o.first_fault_us < 0) {
                o.first_fault_us = k * period_us;
            }
        }
    }
    return o;
}

ResidualChannelConfig sweep() { return default_detector_config().residual.channels[0]; }
ResidualChannelConfig heading() { return default_detector_config().residual.channels[1]; }

TEST(DefaultTuning, TenHoursOfNominalSweepNisAtHoverRaiseNoFault) {
    // 400 sweep updates/s for 10 h = 14.4 million chi2(1) samples.
    const auto o = run(sweep(), 1.0, 0.0, 36000.0, 400.0, 11);
    EXPECT_EQ(o.faults, 0) << o.violations << " violations";
    EXPECT_LE(o.violations, 10);
}

TEST(DefaultTuning, TenHoursOfNominalHeadingNisRaiseNoFault) {
    const auto o = run(heading(), 1.0, 0.0, 36000.0, 50.0, 12);
    EXPECT_EQ(o.faults, 0) << o.violations << " violations";
}

TEST(DefaultTuning, FourSigmaSweepNoiseIsDetectedWithinOneSecond) {
    // Injected noise of 4 sigma_R on top of s ~ sigma_R^2: NIS ~ (1 + 16) chi2(1).
    for (const double speed : {0.7, 2.4}) {
        const auto o = run(sweep(), 17.0, speed, 10.0, 400.0, 13);
        ASSERT_GE(o.faults, 1) << "speed " << speed;
        EXPECT_LT(o.first_fault_us, 1000000) << "speed " << speed;
    }
}

}  // namespace
}  // namespace cfguard::core
