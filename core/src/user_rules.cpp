// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/user_rules.hpp"
#include "cfguard/core/time.hpp"

#include <algorithm>

namespace cfguard::core {

UserRuleMonitor::UserRuleMonitor(const std::vector<UserRule>& rules, double evaluate_hz)
    : rules_(rules), clock_(evaluate_hz), state_(rules.size()) {}

void UserRuleMonitor::fire_watchdog(std::size_t i, std::int64_t at_us,
                                    std::vector<UserRuleChange>& out) {
    State& s = state_[i];
    s.active = true;
    out.push_back({at_us, i, true, s.value, to_seconds(at_us - s.last_change_us)});
}

void UserRuleMonitor::advance(std::int64_t t_us, std::vector<UserRuleChange>& out) {
    const auto first = out.size();
    for (std::size_t i = 0; i < rules_.size(); ++i) {
        const State& s = state_[i];
        if (rules_[i].kind != UserRuleKind::kWatchdog || !s.seen || s.active) {
            continue;
        }
        if (const auto tick = clock_.tick_before(s.last_change_us + rules_[i].timeout_us, t_us)) {
            fire_watchdog(i, *tick, out);
        }
    }
    std::stable_sort(
        out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
        [](const UserRuleChange& a, const UserRuleChange& b) { return a.t_us < b.t_us; });
}

void UserRuleMonitor::on_value(std::int64_t t_us, std::string_view variable, double value,
                               std::vector<UserRuleChange>& out) {
    for (std::size_t i = 0; i < rules_.size(); ++i) {
        const UserRule& r = rules_[i];
        if (r.variable != variable) {
            continue;
        }
        State& s = state_[i];
        bool violated = false;
        switch (r.kind) {
            case UserRuleKind::kAbove:
                violated = value > r.threshold;
                break;
            case UserRuleKind::kBelow:
                violated = value < r.threshold;
                break;
            case UserRuleKind::kOutside:
                violated = value < r.lo || value > r.hi;
                break;
            case UserRuleKind::kWatchdog:
                if (!s.seen || value != s.value) {
                    s.last_change_us = t_us;
                    violated = false;
                } else {
                    violated = s.active;  // unchanged: only evaluate() may raise it
                }
                break;
        }
        s.seen = true;
        s.value = value;
        if (violated != s.active) {
            s.active = violated;
            const double statistic = r.kind == UserRuleKind::kWatchdog ? 0.0 : value;
            out.push_back({t_us, i, violated, value, statistic});
        }
    }
}

void UserRuleMonitor::evaluate(std::int64_t t_us, std::vector<UserRuleChange>& out) {
    for (std::size_t i = 0; i < rules_.size(); ++i) {
        const State& s = state_[i];
        if (rules_[i].kind == UserRuleKind::kWatchdog && s.seen && !s.active &&
            s.last_change_us + rules_[i].timeout_us <= t_us) {
            fire_watchdog(i, t_us, out);
        }
    }
}

void UserRuleMonitor::reset() { state_.assign(rules_.size(), State{}); }

}  // namespace cfguard::core
