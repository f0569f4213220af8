// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/station_monitor.hpp"

#include <algorithm>

#include "cfguard/core/time.hpp"

namespace cfguard::core {

void StationMonitor::reset() {
    last_used_us_.fill(-1);
    lost_ = 0;
    flying_ = false;
    took_off_us_ = 0;
    none_us_ = -1;
}

void StationMonitor::on_sample(std::int64_t t_us, std::uint16_t bs_active, bool flying,
                               std::vector<StationChange>& out) {
    if (flying && !flying_) {
        took_off_us_ = t_us;
    }
    flying_ = flying;
    for (int b = 0; b < 16; ++b) {
        const auto bit = static_cast<std::uint16_t>(1u << b);
        const bool used = (bs_active & bit) != 0;
        if (used) {
            last_used_us_[static_cast<std::size_t>(b)] = t_us;
        }
        if ((lost_ & bit) != 0 && (used || !flying)) {
            lost_ = static_cast<std::uint16_t>(lost_ & ~bit);
            out.push_back({t_us, b, false, 0.0});
        }
    }
    if (bs_active == 0) {
        none_us_ = t_us;
    }
    if (!flying || bs_active == 0) {
        return;  // on the ground nothing is lost; with no station at all it is an outage
    }
    for (int b = 0; b < 16; ++b) {
        const auto bit = static_cast<std::uint16_t>(1u << b);
        const std::int64_t last = last_used_us_[static_cast<std::size_t>(b)];
        if (last < 0 || (bs_active & bit) != 0 || (lost_ & bit) != 0) {
            continue;
        }
        const std::int64_t silent = t_us - std::max({last, took_off_us_, none_us_});
        if (silent >= timeout_us_) {
            lost_ = static_cast<std::uint16_t>(lost_ | bit);
            out.push_back({t_us, b, true, to_seconds(silent)});
        }
    }
}

}  // namespace cfguard::core
