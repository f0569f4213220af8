// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/core/evaluation_clock.hpp"

namespace cfguard::core {

enum class UserRuleKind { kAbove, kBelow, kOutside, kWatchdog };
inline constexpr std::array<std::string_view, 4> kUserRuleKindNames{"above", "below", "outside",
                                                                    "watchdog"};

/// A user-defined check of thesis 4.4 over one named, logged variable.
struct UserRule {
    std::string name;      // unique, reported as the event's channel
    std::string variable;  // e.g. "myDeck.temp"
    UserRuleKind kind = UserRuleKind::kAbove;
    double threshold = 0.0;  // above: active while value > threshold; below: < threshold
    double lo = 0.0;         // outside: active while value < lo or value > hi, lo < hi
    double hi = 0.0;
    std::int64_t timeout_us = 0;  // watchdog [us] > 0: value must change within it

    bool operator==(const UserRule&) const = default;
};

struct UserRuleChange {
    std::int64_t t_us;
    std::size_t rule;  // index into the rule list
    bool active;
    double value;      // the latest value of the variable
    double statistic;  // the value (threshold rules) or the time without change [s] (watchdog)
};

/// Evaluates the user rules of one vehicle. Threshold rules are decided on each value; a
/// watchdog becomes active at the first evaluation instant (a sample or a multiple of
/// 1/evaluate_hz) at which its variable has not changed for >= timeout since the first value,
/// and clears when the value changes. Call advance(t), then on_value, then evaluate(t), as for
/// OutageMonitor. Not thread safe.
class UserRuleMonitor {
public:
    UserRuleMonitor(const std::vector<UserRule>& rules, double evaluate_hz);

    void advance(std::int64_t t_us, std::vector<UserRuleChange>& out);
    void on_value(std::int64_t t_us, std::string_view variable, double value,
                  std::vector<UserRuleChange>& out);
    void evaluate(std::int64_t t_us, std::vector<UserRuleChange>& out);
    void reset();

    [[nodiscard]] bool active(std::size_t rule) const { return state_[rule].active; }
    [[nodiscard]] std::size_t size() const { return rules_.size(); }

private:
    struct State {
        bool seen = false;
        bool active = false;
        double value = 0.0;
        std::int64_t last_change_us = 0;
    };
    void fire_watchdog(std::size_t i, std::int64_t at_us, std::vector<UserRuleChange>& out);

    std::vector<UserRule> rules_;
    EvaluationClock clock_;
    std::vector<State> state_;
};

}  // namespace cfguard::core
