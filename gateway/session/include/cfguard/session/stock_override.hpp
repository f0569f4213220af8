// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <optional>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::session {

/// One phase of an Algorithm-4 plan as the stock firmware's commander can fly it (reference
/// §6.2): x/y/z velocity -> velocityWorld; roll/pitch with z position -> zDistance; roll/pitch
/// with a z velocity -> altHold; x/y velocity with z position -> hover; roll/pitch with raw
/// thrust -> the legacy RPYT commander;
/// roll/pitch alone -> zDistance at `altitude_m` (the firmware's level-out keeps z too). The
/// stock firmware has no acceleration mode: acceleration axes fly as velocity 0 on x/y and,
/// on z, as a position descent to 0 when the acceleration is downward (else z velocity 0).
/// The legacy setpoint types when protocol_version <= 8, as cflib does. Angles in the plan are
/// radians, the setpoint's degrees.
crtp::Packet stock_setpoint(const core::Setpoints& phase, float altitude_m, int protocol_version);

/// Whether a descent phase is a landing straight down where the vehicle is (z to the floor on
/// position, a downward velocity or a downward acceleration, x/y held at velocity 0 or unset, no
/// attitude hold, no raw thrust): what the high-level commander's LAND_2 flies.
bool fits_high_level_land(const core::Setpoints& descent);

/// Freefall on stock firmware: the supervisor port's EMERGENCY_STOP from protocol 12, the
/// localization port's below (it moved in 12). Latches until the vehicle reboots.
crtp::Packet stock_emergency_stop(int protocol_version);

/// An override executed on stock firmware: the setpoints of its phases streamed from the
/// gateway, at 50 Hz (well inside the commander's 500 ms watchdog), for the plan's timeouts:
/// levelout, descent, then the stop setpoint (motors off) for 300 ms, then nothing. A levelout
/// alone is held for ever, and so is the levelout of levelout-then-descent until the arbiter
/// moves it on (descend_now(): its faults did not clear in time). Time is an argument. Pure.
///
/// Where it fits (fits_high_level_land) the descent is handed to the vehicle's
/// high-level commander instead, which plans a landing at rest on the floor: the stream
/// stops (a CRTP setpoint would stop the planner again), GO_TO_2 (GO_TO below protocol 8,
/// which has no GO_TO_2) to where the vehicle is wakes
/// the planner the stream stopped, LAND_2 over altitude / kLandSpeed (at least 1 s), and
/// NOTIFY_SETPOINT_STOP hands control over, each sent once the reply to the one before says
/// 0. A refusal, or no reply within kReplyWait, and the descent is streamed as without it.
/// A handed-over landing is done when its duration has passed; the planner stops the motors.
class StockOverride {
public:
    using Clock = std::chrono::steady_clock;
    static constexpr std::chrono::milliseconds kPeriod{20};
    static constexpr std::chrono::milliseconds kStopFor{300};
    static constexpr std::chrono::milliseconds kReplyWait{150};
    static constexpr double kLandSpeed = 0.4;  // m/s on average over the planned landing
    enum class Phase { kLevelout, kDescent, kStopping, kDone };
    /// The high-level hand-over: not for this plan, not begun, waiting for the GO_TO_2 or
    /// LAND_2 reply, landing under the planner, or refused/timed out (streamed instead).
    enum class Handover { kNone, kPending, kGoTo, kLand, kLanding, kFailed };

    StockOverride(const crtp::Override& o, float altitude_m, int protocol_version,
                  Clock::time_point start);

    [[nodiscard]] Phase phase(Clock::time_point now) const;
    /// What to send now when a period has passed since the last send (nullopt when done or
    /// not yet due); call it often, it remembers the last send.
    std::optional<crtp::Packet> due(Clock::time_point now);
    [[nodiscard]] core::Action action() const { return action_; }
    /// Levelout-then-descent: the descent starts now (no earlier than the levelout timeout).
    void descend_now(Clock::time_point now);
    /// A high-level commander reply from the vehicle: the next packet of the hand-over, if any.
    std::optional<crtp::Packet> on_hl_reply(std::uint8_t command, std::uint8_t result,
                                            Clock::time_point now);
    [[nodiscard]] Handover handover() const { return handover_; }
    [[nodiscard]] float land_duration_s() const { return land_duration_s_; }

private:
    core::Action action_;
    crtp::Packet levelout_;
    crtp::Packet descent_;
    Clock::time_point start_;
    Clock::duration levelout_for_;
    Clock::duration descent_for_;
    std::optional<Clock::time_point> descend_from_;  // levelout-then-descent, once moved on
    std::optional<Clock::time_point> last_;
    Handover handover_ = Handover::kNone;
    Clock::time_point handover_sent_{};
    Clock::time_point landed_by_{};  // a handed-over landing's end
    std::uint8_t go_to_command_;     // GO_TO_2 (12) from protocol 8, GO_TO (4) below
    float land_duration_s_ = 1.0f;
};

}  // namespace cfguard::gateway::session
