// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

namespace cfguard::core {

/// The instants at which a periodic monitor evaluates, in vehicle time: every multiple of the
/// period (thesis 4.4: the safety module runs at 20 Hz and on every sample). Monitors are told
/// the samples; this class says which periodic instants fell between them, so an offline run
/// decides at the same instants as the module on board would.
class EvaluationClock {
public:
    /// rate_hz > 0 and finite; anything else degrades to "evaluate at samples only".
    explicit EvaluationClock(double rate_hz)
        : period_us_(std::isfinite(rate_hz) && rate_hz > 0.0
                         ? std::max<std::int64_t>(1, std::llround(1e6 / rate_hz))
                         : 0) {}

    /// The first periodic instant at or after `deadline_us` if it lies strictly before `t_us`.
    [[nodiscard]] std::optional<std::int64_t> tick_before(std::int64_t deadline_us,
                                                          std::int64_t t_us) const {
        if (period_us_ == 0) {
            return std::nullopt;
        }
        // Ceiling division (C++ division truncates towards zero).
        std::int64_t q = deadline_us / period_us_;
        if (q * period_us_ < deadline_us) {
            ++q;
        }
        const std::int64_t tick = q * period_us_;
        return tick < t_us ? std::optional<std::int64_t>(tick) : std::nullopt;
    }
    [[nodiscard]] std::int64_t period_us() const { return period_us_; }

private:
    std::int64_t period_us_;
};

}  // namespace cfguard::core
