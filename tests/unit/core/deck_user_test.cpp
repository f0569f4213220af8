// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include "cfguard/core/deck_monitor.hpp"
#include "cfguard/core/user_rules.hpp"

namespace cfguard::core {
namespace {

constexpr std::int64_t kMs = 1000;

TEST(DeckMonitor, FirstCountIsTheBootReference) {
    DeckMonitor m;
    EXPECT_EQ(m.on_count(2), FaultChange::kNone);
    EXPECT_EQ(m.boot_count(), 2);
    EXPECT_EQ(m.on_count(2), FaultChange::kNone);
    EXPECT_FALSE(m.active());
}

TEST(DeckMonitor, DifferentCountIsActiveUntilItMatchesAgain) {
    DeckMonitor m;
    m.on_count(2);
    EXPECT_EQ(m.on_count(1), FaultChange::kActivated);
    EXPECT_EQ(m.on_count(0), FaultChange::kNone);  // still different: no new event
    EXPECT_EQ(m.on_count(2), FaultChange::kCleared);
    EXPECT_EQ(m.on_count(3), FaultChange::kActivated);  // a deck appearing is a fault too
}

UserRule rule(UserRuleKind kind, const char* name) {
    UserRule r;
    r.name = name;
    r.variable = "myDeck.temp";
    r.kind = kind;
    return r;
}

TEST(UserRules, AboveIsStrictAndClearsAtOrBelow) {
    UserRule r = rule(UserRuleKind::kAbove, "hot");
    r.threshold = 60.0;
    UserRuleMonitor m({r}, 20.0);
    std::vector<UserRuleChange> out;
    m.on_value(0, "myDeck.temp", 60.0, out);
    EXPECT_TRUE(out.empty());
    m.on_value(10, "myDeck.temp", 60.5, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_TRUE(out[0].active);
    EXPECT_DOUBLE_EQ(out[0].value, 60.5);
    m.on_value(20, "myDeck.temp", 60.0, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
}

TEST(UserRules, BelowAndOutside) {
    UserRule below = rule(UserRuleKind::kBelow, "cold");
    below.threshold = 5.0;
    UserRule outside = rule(UserRuleKind::kOutside, "band");
    outside.lo = 10.0;
    outside.hi = 20.0;
    UserRuleMonitor m({below, outside}, 20.0);
    std::vector<UserRuleChange> out;
    m.on_value(0, "myDeck.temp", 10.0, out);  // on the edge: inside the band
    EXPECT_TRUE(out.empty());
    m.on_value(1, "myDeck.temp", 4.0, out);  // below 5 and below 10
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].rule, 0u);
    EXPECT_EQ(out[1].rule, 1u);
    m.on_value(2, "myDeck.temp", 20.0, out);  // clears both
    ASSERT_EQ(out.size(), 4u);
    EXPECT_FALSE(out[2].active);
    EXPECT_FALSE(out[3].active);
    m.on_value(3, "myDeck.temp", 20.1, out);
    ASSERT_EQ(out.size(), 5u);
    EXPECT_EQ(out[4].rule, 1u);
}

TEST(UserRules, OtherVariablesAreIgnored) {
    UserRule r = rule(UserRuleKind::kAbove, "hot");
    UserRuleMonitor m({r}, 20.0);
    std::vector<UserRuleChange> out;
    m.on_value(0, "other.var", 1e9, out);
    EXPECT_TRUE(out.empty());
}

TEST(UserRules, WatchdogFiresAtExactlyTimeoutWithoutChange) {
    UserRule r = rule(UserRuleKind::kWatchdog, "alive");
    r.timeout_us = 500 * kMs;
    UserRuleMonitor m({r}, 20.0);
    std::vector<UserRuleChange> out;
    m.on_value(0, "myDeck.temp", 1.0, out);
    m.advance(499 * kMs, out);
    m.on_value(499 * kMs, "myDeck.temp", 1.0, out);  // same value: not a change
    m.evaluate(499 * kMs, out);
    EXPECT_TRUE(out.empty());
    m.advance(500 * kMs, out);
    m.on_value(500 * kMs, "myDeck.temp", 1.0, out);
    m.evaluate(500 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_TRUE(out[0].active);
    EXPECT_DOUBLE_EQ(out[0].statistic, 0.5);
    m.on_value(600 * kMs, "myDeck.temp", 2.0, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FALSE(out[1].active);
}

TEST(UserRules, WatchdogSeenByPeriodicEvaluationBetweenSamples) {
    UserRule r = rule(UserRuleKind::kWatchdog, "alive");
    r.timeout_us = 520 * kMs;
    UserRuleMonitor m({r}, 20.0);
    std::vector<UserRuleChange> out;
    m.on_value(0, "myDeck.temp", 1.0, out);
    m.advance(2000 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].t_us, 550 * kMs);  // first 50 ms tick at or after 520 ms
}

TEST(UserRules, WatchdogWaitsForFirstValue) {
    UserRule r = rule(UserRuleKind::kWatchdog, "alive");
    r.timeout_us = 100 * kMs;
    UserRuleMonitor m({r}, 20.0);
    std::vector<UserRuleChange> out;
    m.advance(5000 * kMs, out);
    m.evaluate(5000 * kMs, out);
    EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace cfguard::core
