// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/deck_monitor.hpp"

#include <algorithm>
#include <cmath>

namespace cfguard::core {

std::vector<UserRule> deck_liveness_rules(const DeckConfig& c) {
    std::vector<UserRule> rules;
    for (const auto& d : kDeckLiveness) {
        const bool known = std::any_of(rules.begin(), rules.end(),
                                       [&](const UserRule& r) { return r.variable == d.variable; });
        if (!known) {
            UserRule r;
            r.name = std::string(d.variable);
            r.variable = std::string(d.variable);
            r.kind = UserRuleKind::kWatchdog;
            r.timeout_us = std::llround(c.stuck_timeout_s * 1e6);
            rules.push_back(std::move(r));
        }
    }
    return rules;
}

}  // namespace cfguard::core
