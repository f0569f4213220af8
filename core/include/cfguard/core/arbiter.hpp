// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "cfguard/core/arbiter_phases.hpp"
#include "cfguard/core/emergency_strategy.hpp"
#include "cfguard/core/vehicle_clock.hpp"
#include "cfguard/core/vehicle_table.hpp"

namespace cfguard::core {

struct ArbiterConfig {
    struct Rule {
        std::string kind;
        Action action;
        bool operator==(const Rule&) const = default;
    };
    std::vector<Rule> actions;               // fault kind -> action
    Action default_action = Action::kAlert;  // for kinds not in `actions`
    StrategyConfig strategy;
    std::int64_t release_hold_us = 500000;         // [us] >= 0, thesis 4.4: 500 ms
    std::int64_t transition_timeout_us = 3000000;  // [us] > 0, from the start of the action

    [[nodiscard]] Action action_for(std::string_view kind) const;
    bool operator==(const ArbiterConfig&) const = default;
};

/// Defaults: run_test, scalar_freq and ow descend (thesis 6.3: "this is where the Descent
/// action shines"), user and detector_lost level out then descend unless they clear,
/// unbalance, station_lost (a warning: positions still flow) and unknown kinds alert; an
/// operator's land descends, an operator's stop is a freefall (the stop switch), a base
/// station that several vehicles lost at once (station_down) lands those it covers, and a
/// radio that lost several vehicles' links (radio_down) or a gateway that fell silent for
/// several (gateway_down) alerts (no override reaches them through it); a
/// neighbour making room for a falling vehicle (make_room) levels out: it holds where it is, as
/// does a vehicle a common cause does not cover while it is active (fleet_hold).
ArbiterConfig default_arbiter_config();

/// The state the arbiter needs from a vehicle.
struct ArbiterStateSample {
    std::array<double, 3> vel_mps{};
    std::array<double, 3> pos_m{};
    std::optional<bool> flying;  // absent: unchanged (initially not flying)
    bool tumbled = false;
    std::optional<double> thrust;  // the controller's commanded thrust (PWM ratio), if logged
    std::array<double, 2> roll_pitch_deg{};  // attitude estimate: thrust * cos cos is vertical
};

/// What a vehicle is told to do. `plan` is all zero unless the action is a levelout or descent
/// (levelout, levelout_then_descent, descent).
struct Decision {
    Action action = Action::kNone;
    std::string reason;  // the fault kind that set the action, "tumble", or "" for none
    Phase phase = Phase::kFlying;
    EmergencyPlan plan{};

    bool operator==(const Decision&) const = default;
};

struct TimedDecision {
    std::int64_t t_us;
    Decision decision;
};

/// The arbiter of one vehicle (thesis 4.4 and Algorithm 4). Time is vehicle time and must not
/// decrease; timeouts that expire between inputs take effect at their exact instant.
///
///   flying/released --fault >= levelout, flying--> levelout --timeout--> descent --timeout or
///        |   \--ow on the ground--> locked            |   \                touchdown--> landed
///        |                                             |    \--(levelout, or levelout_then_
///        \--tumble or freefall fault (any phase)--> freefall  descent within transition
///                                                              timeout) faults clear + hold-->
///                                                              released / flying
///
/// Faults whose action is none are ignored; alert faults are reported but never hold a
/// levelout. Not thread safe.
class VehicleArbiter {
public:
    explicit VehicleArbiter(const ArbiterConfig& config) : config_(&config) {}

    /// A fault of `kind` started or cleared at t_us.
    void on_fault(std::int64_t t_us, std::string_view kind, bool active,
                  std::vector<TimedDecision>& out);
    void on_state(std::int64_t t_us, const ArbiterStateSample& s, std::vector<TimedDecision>& out);
    /// Expire the timeouts up to and including t_us without new input.
    void advance_to(std::int64_t t_us, std::vector<TimedDecision>& out);

    [[nodiscard]] const Decision& decision() const { return decision_; }
    /// Whether the latest state said it flies.
    [[nodiscard]] bool flying() const { return flying_; }

private:
    struct Fault {
        std::string kind;
        Action action;
        bool active;
        std::int64_t since_us;
    };
    void advance(std::int64_t t_us, std::vector<TimedDecision>& out);
    void evaluate(std::int64_t now_us, std::vector<TimedDecision>& out);
    [[nodiscard]] std::uint32_t conditions(std::int64_t now_us) const;
    bool step(std::int64_t now_us, const Fault* cause);
    void start(std::int64_t now_us, const Fault& cause);
    void escalate(const Fault& cause);
    [[nodiscard]] std::optional<std::int64_t> next_deadline() const;
    [[nodiscard]] bool release_due(std::int64_t now_us) const;

    const ArbiterConfig* config_;
    std::vector<Fault> faults_;
    Action desired_ = Action::kNone;
    bool controlling_active_ = false;  // an active fault with action >= levelout
    bool ow_active_ = false;
    std::int64_t last_clear_us_ = 0;

    bool flying_ = false;
    bool tumbled_ = false;
    bool touchdown_ = false;
    StateSnapshot latest_{};
    HoverThrustEstimate hover_;

    Action action_ = Action::kNone;
    std::string reason_;
    Phase phase_ = Phase::kFlying;
    StateSnapshot snapshot_{};
    EmergencyPlan plan_{};
    std::int64_t start_us_ = 0;
    std::int64_t levelout_end_us_ = 0;
    std::int64_t descent_end_us_ = 0;
    std::int64_t last_eval_us_ = 0;

    Decision decision_;
};

/// Arbiters for any number of vehicles, with the same time rules as the detector engine:
/// a vehicle's time going back up to 1 s is a rejected input, further back a reboot that
/// restarts its arbiter. Non-finite state values are rejected. Not thread safe.
class ArbiterBank : public CountsSamples {
public:
    struct Output {
        std::int64_t t_us;
        std::string_view vehicle;
        Decision decision;
    };

    explicit ArbiterBank(ArbiterConfig config);
    ~ArbiterBank();
    ArbiterBank(const ArbiterBank&) = delete;
    ArbiterBank& operator=(const ArbiterBank&) = delete;

    bool process_fault(std::int64_t t_us, std::string_view vehicle, std::string_view kind,
                       bool active, std::vector<Output>& out);
    bool process_state(std::int64_t t_us, std::string_view vehicle, const ArbiterStateSample& s,
                       std::vector<Output>& out);

    [[nodiscard]] std::size_t vehicle_count() const { return vehicles_.size(); }
    /// Whether the vehicle's latest state said it flies (false for one never heard of).
    [[nodiscard]] bool flying(std::string_view vehicle) const;
    /// The vehicle's current decision (none for one never heard of).
    [[nodiscard]] const Decision* decision(std::string_view vehicle) const;

private:
    struct Vehicle;
    Vehicle* admit(std::int64_t t_us, std::string_view vehicle);
    void flush(const Vehicle& v, std::vector<Output>& out);

    ArbiterConfig config_;
    VehicleTable<Vehicle> vehicles_;
    std::vector<TimedDecision> scratch_;
};

}  // namespace cfguard::core
