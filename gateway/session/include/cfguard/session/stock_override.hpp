// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <optional>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::session {

/// One phase of an Algorithm-4 plan as the stock firmware's commander can fly it (reference
/// §6.2): x/y/z velocity -> velocityWorld; roll/pitch with z position -> zDistance; x/y
/// velocity with z position -> hover; roll/pitch with raw thrust -> the legacy RPYT commander;
/// roll/pitch alone -> zDistance at `altitude_m` (the firmware's level-out keeps z too). The
/// stock firmware has no acceleration mode: acceleration axes fly as velocity 0 on x/y and,
/// on z, as a position descent to 0 when the acceleration is downward (else z velocity 0).
/// The legacy setpoint types when protocol_version <= 8, as cflib does. Angles in the plan are
/// radians, the setpoint's degrees.
crtp::Packet stock_setpoint(const core::Setpoints& phase, float altitude_m, int protocol_version);

/// An override executed on stock firmware: the setpoints of its phases streamed from the
/// gateway, at 50 Hz (well inside the commander's 500 ms watchdog), for the plan's timeouts:
/// levelout, descent, then the stop setpoint (motors off) for 300 ms, then nothing. A levelout
/// alone is held for ever, and so is the levelout of levelout-then-descent until the arbiter
/// moves it on (descend_now(): its faults did not clear in time). Time is an argument. Pure.
class StockOverride {
public:
    using Clock = std::chrono::steady_clock;
    static constexpr std::chrono::milliseconds kPeriod{20};
    static constexpr std::chrono::milliseconds kStopFor{300};
    enum class Phase { kLevelout, kDescent, kStopping, kDone };

    StockOverride(const crtp::Override& o, float altitude_m, int protocol_version,
                  Clock::time_point start);

    [[nodiscard]] Phase phase(Clock::time_point now) const;
    /// What to send now when a period has passed since the last send (nullopt when done or
    /// not yet due); call it often, it remembers the last send.
    std::optional<crtp::Packet> due(Clock::time_point now);
    [[nodiscard]] core::Action action() const { return action_; }
    /// Levelout-then-descent: the descent starts now (no earlier than the levelout timeout).
    void descend_now(Clock::time_point now);

private:
    core::Action action_;
    crtp::Packet levelout_;
    crtp::Packet descent_;
    Clock::time_point start_;
    Clock::duration levelout_for_;
    Clock::duration descent_for_;
    std::optional<Clock::time_point> descend_from_;  // levelout-then-descent, once moved on
    std::optional<Clock::time_point> last_;
};

}  // namespace cfguard::gateway::session
