// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/core/evaluation_clock.hpp"

namespace cfguard::core {

struct OutageChannelConfig {
    std::string name;
    std::int64_t timeout_us = 1100000;  // [us] > 0

    bool operator==(const OutageChannelConfig&) const = default;
};

struct OutageConfig {
    bool enabled = true;
    std::int64_t timeout_us = 1100000;  // [us] > 0, thesis 4.4: 1.1 s
    double evaluate_hz = 20.0;          // [Hz] > 0, thesis 4.4: 20 Hz module
    bool all_channels = true;           // true: every channel that updates; false: only `channels`
    std::vector<OutageChannelConfig> channels;  // per-channel timeouts (and the list, see above)

    bool operator==(const OutageConfig&) const = default;
};

/// A change of one channel's outage fault.
struct OutageChange {
    std::int64_t t_us;
    std::size_t channel;  // the caller's channel id
    bool active;
    double silent_s;   // silence when it became active (0 when cleared)
    double timeout_s;  // the channel's timeout
};

/// Scalar-update tick monitor of thesis 4.4, one per vehicle. A channel that has updated becomes
/// active at the first evaluation instant (a sample, or a multiple of 1/evaluate_hz) at which it
/// has been silent for >= its timeout while flying; silence counts from its last update, from
/// take-off or from the last resume(), whichever is latest. An update clears it; so does
/// landing.
///
/// Per sample at t: advance(t) (periodic instants before t), then on_update/on_flying, then
/// evaluate(t). Channel ids are small dense integers chosen by the caller. Not thread safe.
class OutageMonitor {
public:
    explicit OutageMonitor(const OutageConfig& config);

    void advance(std::int64_t t_us, std::vector<OutageChange>& out);
    void on_update(std::int64_t t_us, std::size_t channel, std::string_view name,
                   std::vector<OutageChange>& out);
    void on_flying(std::int64_t t_us, bool flying, std::vector<OutageChange>& out);
    /// A channel that must update while flying even before its first update (a stock
    /// vehicle's Lighthouse deck, whose stations may never come into use): from now on it is
    /// watched as one that updated, its silence counted from take-off. No-op once it updated.
    void expect(std::size_t channel, std::string_view name);
    void evaluate(std::int64_t t_us, std::vector<OutageChange>& out);
    /// The vehicle's telemetry resumes at t after a gap in what reached the ground (a gateway
    /// restarted, a radio link lost and connected again): no instant before t is evaluated, and
    /// silence counts from t. Nothing says the channels fell silent in the gap, only that none
    /// of it was seen; on board (thesis 4.4) there are no such gaps.
    void resume(std::int64_t t_us);
    void reset();

    [[nodiscard]] bool active(std::size_t channel) const;
    [[nodiscard]] bool flying() const { return flying_; }

private:
    struct Slot {
        bool seen = false;
        bool watched = false;
        bool active = false;
        std::int64_t timeout_us = 0;
        std::int64_t last_update_us = 0;
    };
    [[nodiscard]] std::int64_t deadline(const Slot& s) const;
    /// Where a channel's silence counts from.
    [[nodiscard]] std::int64_t silent_since(const Slot& s) const;
    /// The channel's slot, configured on first sight (watched or not, its timeout).
    Slot& slot(std::size_t channel, std::string_view name);
    void activate(Slot& s, std::size_t channel, std::int64_t at_us,
                  std::vector<OutageChange>& out) const;

    OutageConfig config_;
    EvaluationClock clock_;
    std::vector<Slot> slots_;
    bool flying_ = false;
    std::int64_t flying_since_us_ = 0;
    std::int64_t gap_end_us_ = 0;  // the last resume()
};

}  // namespace cfguard::core
