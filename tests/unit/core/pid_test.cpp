// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/pid.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

TEST(Pid, ProportionalOnly) {
    Pid p({2.0, 0.0, 0.0, 0.0}, 100.0);
    EXPECT_DOUBLE_EQ(p.update(1.5), 3.0);
    EXPECT_DOUBLE_EQ(p.update(-1.0), -2.0);
}

TEST(Pid, IntegralSumsErrorTimesPeriod) {
    Pid p({0.0, 10.0, 0.0, 0.0}, 100.0);  // h = 10 ms
    EXPECT_DOUBLE_EQ(p.update(1.0), 10.0 * 0.01);
    EXPECT_DOUBLE_EQ(p.update(1.0), 10.0 * 0.02);
    EXPECT_DOUBLE_EQ(p.update(-2.0), 0.0);
}

TEST(Pid, IntegralIsClamped) {
    Pid p({0.0, 1.0, 0.0, 0.0}, 1.0, 2.5);
    for (int i = 0; i < 10; ++i) {
        p.update(1.0);
    }
    EXPECT_DOUBLE_EQ(p.integral(), 2.5);
}

TEST(Pid, DerivativeIsErrorDifferenceOverPeriodWithoutFirstStepKick) {
    Pid p({0.0, 0.0, 0.5, 0.0}, 1000.0);  // h = 1 ms
    EXPECT_DOUBLE_EQ(p.update(1.0), 0.0);
    EXPECT_DOUBLE_EQ(p.update(1.002), 0.5 * 0.002 / 0.001);
}

TEST(Pid, OutputLowPassStartsAtSteadyStateAndSmoothsSteps) {
    Pid p({12.0, 0.0, 0.0, 15.0}, 1000.0);
    EXPECT_TRUE(p.output_filtered());
    // The first output equals the raw one (steady start): 12 * 0.1.
    EXPECT_NEAR(p.update(0.1), 1.2, 1e-12);
    // A step in the error reaches the output through the 15 Hz filter, not at once...
    const double after_step = p.update(1.0);
    EXPECT_LT(after_step, 12.0);
    EXPECT_GT(after_step, 1.2);
    // ...and settles on the raw value.
    double y = after_step;
    for (int i = 0; i < 1000; ++i) {
        y = p.update(1.0);
    }
    EXPECT_NEAR(y, 12.0, 1e-9);
}

TEST(Pid, Table52Gains) {
    EXPECT_EQ(kAccelerationPidX, (PidGains{15.0, 0.04, 1.0, 15.0}));
    EXPECT_EQ(kAccelerationPidY, (PidGains{15.0, 0.04, 1.0, 15.0}));
    EXPECT_EQ(kAccelerationPidZ, (PidGains{12.0, 0.01, 1.0, 15.0}));
}

TEST(Pid, FirmwareFormDifferentiatesTheMeasurementAndLimitsTheOutput) {
    // pid.c form at 100 Hz: kd = 1, D = -(y(k) - y(k-1)) / h.
    Pid p({0.0, 0.0, 1.0, 0.0}, 100.0, PidOptions{0.0, 0.0, true});
    EXPECT_DOUBLE_EQ(p.update(5.0, 1.0), 0.0);  // no derivative kick on the first step
    // The setpoint jumps, the measurement moves 0.02: D = -0.02 / 0.01 = -2, not the error's.
    EXPECT_NEAR(p.update(9.0, 1.02), -2.0, 1e-12);
    Pid limited({10.0, 0.0, 0.0, 0.0}, 100.0, PidOptions{0.0, 3.0, true});
    EXPECT_DOUBLE_EQ(limited.update(1.0, 0.0), 3.0);  // 10 clamped to the output limit
    EXPECT_DOUBLE_EQ(limited.update(-1.0, 0.0), -3.0);
}

TEST(Pid, ErrorFormFromSetpointAndMeasurementMatchesTheErrorOverload) {
    Pid a({2.0, 1.0, 0.5, 0.0}, 100.0);
    Pid b({2.0, 1.0, 0.5, 0.0}, 100.0);
    for (const auto& [sp, y] : {std::pair{1.0, 0.0}, std::pair{1.0, 0.3}, std::pair{2.0, 0.9}}) {
        EXPECT_DOUBLE_EQ(a.update(sp - y), b.update(sp, y));
    }
}

}  // namespace
}  // namespace cfguard::core
