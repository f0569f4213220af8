// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/run_test.hpp"

#include <gtest/gtest.h>

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;

TEST(RunTest, TwoViolationsExactlyAtWindowEdgeActivate) {
    RunTest rt({2, 150 * kMs, 1000 * kMs});
    EXPECT_EQ(rt.on_violation(0), FaultChange::kNone);
    EXPECT_EQ(rt.on_violation(150 * kMs), FaultChange::kActivated);
    EXPECT_TRUE(rt.active());
}

TEST(RunTest, ViolationsOneMicrosecondBeyondWindowDoNotActivate) {
    RunTest rt({2, 150 * kMs, 1000 * kMs});
    rt.on_violation(0);
    EXPECT_EQ(rt.on_violation(150 * kMs + 1), FaultChange::kNone);
    EXPECT_FALSE(rt.active());
    // The window slides: the second and a third alarm 49.999 ms later do fall within it.
    EXPECT_EQ(rt.on_violation(200 * kMs), FaultChange::kActivated);
}

TEST(RunTest, ThreeViolationsNeedNewestMinusOldestWithinWindow) {
    RunTest rt({3, 250 * kMs, 1000 * kMs});
    rt.on_violation(0);
    rt.on_violation(100 * kMs);
    EXPECT_EQ(rt.on_violation(251 * kMs), FaultChange::kNone);       // 251 - 0 > 250
    EXPECT_EQ(rt.on_violation(300 * kMs), FaultChange::kActivated);  // 300 - 100 <= 250
}

TEST(RunTest, SingleViolationRunTestActivatesAtOnce) {
    RunTest rt({1, 0, 1000 * kMs});
    EXPECT_EQ(rt.on_violation(5), FaultChange::kActivated);
}

TEST(RunTest, WindowEmptiesAfterActivation) {
    RunTest rt({2, 150 * kMs, 100 * kMs});
    rt.on_violation(0);
    rt.on_violation(10 * kMs);
    EXPECT_EQ(rt.on_update(110 * kMs), FaultChange::kCleared);
    EXPECT_EQ(rt.pending(), 0);
    // One new alarm right after the clear is not a fault: the earlier ones were consumed.
    EXPECT_EQ(rt.on_violation(120 * kMs), FaultChange::kNone);
    EXPECT_FALSE(rt.active());
}

TEST(RunTest, ClearsAtFirstUpdateAtLeastClearAfterSinceLastViolation) {
    RunTest rt({2, 150 * kMs, 1000 * kMs});
    rt.on_violation(0);
    rt.on_violation(50 * kMs);
    EXPECT_EQ(rt.on_update(1049 * kMs), FaultChange::kNone);
    EXPECT_EQ(rt.on_update(1050 * kMs - 1), FaultChange::kNone);
    EXPECT_EQ(rt.on_update(1050 * kMs), FaultChange::kCleared);
    EXPECT_FALSE(rt.active());
}

TEST(RunTest, ViolationsWhileActivePostponeTheClear) {
    RunTest rt({2, 150 * kMs, 1000 * kMs});
    rt.on_violation(0);
    rt.on_violation(50 * kMs);
    EXPECT_EQ(rt.on_violation(800 * kMs), FaultChange::kNone);  // already active
    EXPECT_EQ(rt.on_update(1050 * kMs), FaultChange::kNone);
    EXPECT_EQ(rt.on_update(1800 * kMs), FaultChange::kCleared);
}

TEST(RunTest, UpdatesWithoutFaultNeverClear) {
    RunTest rt({2, 150 * kMs, 0});
    EXPECT_EQ(rt.on_update(0), FaultChange::kNone);
    EXPECT_EQ(rt.on_update(5000 * kMs), FaultChange::kNone);
}

TEST(RunTest, ResetForgetsPendingAlarmsAndFault) {
    RunTest rt({2, 150 * kMs, 1000 * kMs});
    rt.on_violation(0);
    rt.reset();
    EXPECT_EQ(rt.on_violation(10 * kMs), FaultChange::kNone);
    EXPECT_EQ(rt.pending(), 1);
}

}  // namespace
}  // namespace cfguard::core
