// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/arbiter.hpp"

#include "cfguard/core/fault_kind.hpp"

#include <algorithm>
#include <cmath>

namespace cfguard::core {

namespace {
// Transitions that happen at one instant (a levelout of zero length, then a descent) settle
// within a few steps; the bound only guards against a rule loop.
constexpr int kMaxStepsPerInstant = 8;

bool finite3(const std::array<double, 3>& a) {
    return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}
}  // namespace

Action ArbiterConfig::action_for(std::string_view kind) const {
    for (const auto& r : actions) {
        if (r.kind == kind) {
            return r.action;
        }
    }
    return default_action;
}

ArbiterConfig default_arbiter_config() {
    ArbiterConfig c;
    c.actions = {{"run_test", Action::kDescent},
                 {"scalar_freq", Action::kDescent},
                 {"ow", Action::kDescent},
                 {"user", Action::kLeveloutThenDescent},
                 {"unbalance", Action::kAlert},
                 {"detector_lost", Action::kLeveloutThenDescent},
                 {"station_lost", Action::kAlert},
                 {"station_down", Action::kDescent},
                 {"station_noise", Action::kAlert},
                 {"station_degraded", Action::kAlert},
                 {"radio_down", Action::kAlert},
                 {"gateway_down", Action::kAlert},
                 {"make_room", Action::kLevelout},
                 {"fleet_hold", Action::kLevelout},
                 {"operator_land", Action::kDescent},
                 {"operator_stop", Action::kFreefall}};
    return c;
}

void VehicleArbiter::on_fault(std::int64_t t_us, std::string_view kind, bool active,
                              std::vector<TimedDecision>& out) {
    advance(t_us, out);
    auto it = std::find_if(faults_.begin(), faults_.end(),
                           [kind](const Fault& f) { return f.kind == kind; });
    if (it == faults_.end()) {
        if (active) {
            faults_.push_back({std::string(kind), config_->action_for(kind), true, t_us});
        }
    } else if (active && !it->active) {
        it->active = true;
        it->since_us = t_us;
    } else if (!active) {
        it->active = false;
    }
    evaluate(t_us, out);
}

void VehicleArbiter::on_state(std::int64_t t_us, const ArbiterStateSample& s,
                              std::vector<TimedDecision>& out) {
    advance(t_us, out);
    latest_.vel_mps = s.vel_mps;
    latest_.altitude_m = s.pos_m[2];
    if (s.flying) {
        flying_ = *s.flying;
    }
    if (s.thrust) {
        hover_.add(t_us, vertical_thrust(*s.thrust, s.roll_pitch_deg[0], s.roll_pitch_deg[1]),
                   s.vel_mps[2], flying_);
    } else if (!flying_) {
        hover_.add(t_us, 0.0, 0.0, false);
    }
    tumbled_ = tumbled_ || s.tumbled;
    evaluate(t_us, out);
}

void VehicleArbiter::advance_to(std::int64_t t_us, std::vector<TimedDecision>& out) {
    advance(t_us, out);
    if (const auto d = next_deadline(); d && *d == t_us) {
        evaluate(t_us, out);
    }
}

void VehicleArbiter::advance(std::int64_t t_us, std::vector<TimedDecision>& out) {
    for (auto d = next_deadline(); d && *d < t_us; d = next_deadline()) {
        evaluate(*d, out);
    }
}

std::optional<std::int64_t> VehicleArbiter::next_deadline() const {
    std::optional<std::int64_t> best;
    const auto consider = [&](std::int64_t d) {
        if (d > last_eval_us_ && (!best || d < *best)) {
            best = d;
        }
    };
    if (phase_ == Phase::kLevelout) {
        consider(levelout_end_us_);
        if (action_ == Action::kLeveloutThenDescent) {
            consider(start_us_ +
                     std::max(plan_.levelout_timeout_ms * 1000, config_->transition_timeout_us));
        }
        if (!controlling_active_) {
            consider(last_clear_us_ + config_->release_hold_us);
        }
    } else if (phase_ == Phase::kDescent) {
        consider(descent_end_us_);
    }
    return best;
}

bool VehicleArbiter::release_due(std::int64_t now_us) const {
    return !controlling_active_ && now_us >= last_clear_us_ + config_->release_hold_us &&
           now_us >= levelout_end_us_;
}

void VehicleArbiter::start(std::int64_t now_us, const Fault& cause) {
    action_ = cause.action;
    reason_ = cause.kind;
    phase_ = Phase::kLevelout;
    start_us_ = now_us;
    snapshot_ = latest_;
    snapshot_.hover_thrust = hover_.value();
    plan_ = plan_emergency(classify_fault(cause.kind), config_->strategy, snapshot_);
    levelout_end_us_ = now_us + plan_.levelout_timeout_ms * 1000;
}

void VehicleArbiter::escalate(const Fault& cause) {
    action_ = cause.action;
    reason_ = cause.kind;
    // Same snapshot, so the levelout timeout stays; the setpoints follow the new cause.
    plan_ = plan_emergency(classify_fault(cause.kind), config_->strategy, snapshot_);
    levelout_end_us_ = start_us_ + plan_.levelout_timeout_ms * 1000;
}

std::uint32_t VehicleArbiter::conditions(std::int64_t now_us) const {
    namespace c = phase_condition;
    std::uint32_t b = 0;
    b |= tumbled_ ? c::kTumbled : 0u;
    b |= desired_ == Action::kFreefall ? c::kFreefallWanted : 0u;
    b |= flying_ ? c::kAirborne : 0u;
    b |= ow_active_ ? c::kOwActive : 0u;
    b |= controlling_active_ ? c::kControlWanted : 0u;
    b |= now_us >= levelout_end_us_ ? c::kLeveloutOver : 0u;
    b |= release_due(now_us) ? c::kReleaseDue : 0u;
    b |= action_ == Action::kLevelout ? c::kRunsLevelout : 0u;
    b |= action_ == Action::kLeveloutThenDescent ? c::kRunsLeveloutThenDescent : 0u;
    const std::int64_t transition_end =
        start_us_ + std::max(plan_.levelout_timeout_ms * 1000, config_->transition_timeout_us);
    b |= now_us >= transition_end ? c::kTransitionOver : 0u;
    b |= now_us >= descent_end_us_ ? c::kDescentOver : 0u;
    return b;
}

bool VehicleArbiter::step(std::int64_t now_us, const Fault* cause) {
    const bool running = phase_ == Phase::kLevelout || phase_ == Phase::kDescent;
    if (running && !tumbled_ && desired_ != Action::kFreefall && desired_ > action_) {
        // A more severe fault takes over the running plan: its setpoints, the same timeouts.
        const std::int64_t descent_start = descent_end_us_ - plan_.descent_timeout_ms * 1000;
        escalate(*cause);
        if (phase_ == Phase::kDescent) {
            descent_end_us_ = descent_start + plan_.descent_timeout_ms * 1000;
        }
    }
    const auto s = next(phase_, conditions(now_us));
    if (!s) {
        if (phase_ == Phase::kFlying || phase_ == Phase::kReleased) {
            action_ = desired_ == Action::kAlert ? Action::kAlert : Action::kNone;
            reason_ = action_ == Action::kAlert ? cause->kind : "";
        }
        return false;
    }
    switch (s->effect) {
        case PhaseEffect::kFreefall:
            action_ = Action::kFreefall;
            reason_ = tumbled_ ? to_string(FaultKind::kTumble) : cause->kind;
            break;
        case PhaseEffect::kLock:
            action_ = Action::kNone;
            reason_ = to_string(FaultKind::kOw);
            break;
        case PhaseEffect::kUnlock:
            reason_.clear();
            break;
        case PhaseEffect::kStart:
            start(now_us, *cause);
            break;
        case PhaseEffect::kRelease:
            action_ = Action::kNone;
            reason_.clear();
            break;
        case PhaseEffect::kDescend:
            descent_end_us_ = now_us + plan_.descent_timeout_ms * 1000;
            break;
        case PhaseEffect::kLand:
            break;
    }
    phase_ = s->to;
    return true;
}

void VehicleArbiter::evaluate(std::int64_t now_us, std::vector<TimedDecision>& out) {
    last_eval_us_ = now_us;
    desired_ = Action::kNone;
    bool controlling = false;
    ow_active_ = false;
    // The cause: the earliest of the active faults whose action is the most severe.
    const Fault* cause = nullptr;
    for (const auto& f : faults_) {
        if (!f.active || f.action == Action::kNone) {
            continue;
        }
        if (f.action > desired_ || (f.action == desired_ && f.since_us < cause->since_us)) {
            cause = &f;
        }
        desired_ = std::max(desired_, f.action);
        controlling = controlling || f.action >= Action::kLevelout;
        ow_active_ = ow_active_ || f.kind == to_string(FaultKind::kOw);
    }
    if (controlling_active_ && !controlling) {
        last_clear_us_ = now_us;
    }
    controlling_active_ = controlling;
    for (int i = 0; i < kMaxStepsPerInstant && step(now_us, cause); ++i) {
    }
    // Setpoints and timeouts exist only while a levelout or descent is commanded.
    const bool planned = action_ >= Action::kLevelout && action_ != Action::kFreefall;
    Decision d{action_, reason_, phase_, planned ? plan_ : EmergencyPlan{}};
    if (d != decision_) {
        decision_ = d;
        out.push_back({now_us, std::move(d)});
    }
}

struct ArbiterBank::Vehicle {
    Vehicle(std::string vehicle_id, const ArbiterConfig& c) : id(std::move(vehicle_id)), arb(c) {}
    std::string id;
    VehicleClock clock;
    VehicleArbiter arb;
};

ArbiterBank::ArbiterBank(ArbiterConfig config) : config_(std::move(config)) {}
ArbiterBank::~ArbiterBank() = default;

bool ArbiterBank::flying(std::string_view vehicle) const {
    const Vehicle* v = vehicles_.find(vehicle);
    return v != nullptr && v->arb.flying();
}

const Decision* ArbiterBank::decision(std::string_view vehicle) const {
    const Vehicle* v = vehicles_.find(vehicle);
    return v != nullptr ? &v->arb.decision() : nullptr;
}

ArbiterBank::Vehicle* ArbiterBank::admit(std::int64_t t_us, std::string_view vehicle) {
    Vehicle& v = vehicles_.get(vehicle, config_);
    const auto check = admit_time(v.clock, t_us, counters_);
    if (check == VehicleClock::Check::kBackwards) {
        return nullptr;
    }
    if (check == VehicleClock::Check::kReboot) {
        const bool was_default = v.arb.decision() == Decision{};
        v.arb = VehicleArbiter(config_);
        if (!was_default) {
            Decision reset;
            reset.reason = to_string(FaultKind::kReboot);
            scratch_.push_back({t_us, reset});
        }
    }
    v.clock.accept(t_us);
    ++counters_.accepted;
    return &v;
}

void ArbiterBank::flush(const Vehicle& v, std::vector<Output>& out) {
    for (auto& d : scratch_) {
        out.push_back({d.t_us, v.id, std::move(d.decision)});
    }
    scratch_.clear();
}

bool ArbiterBank::process_fault(std::int64_t t_us, std::string_view vehicle, std::string_view kind,
                                bool active, std::vector<Output>& out) {
    Vehicle* v = admit(t_us, vehicle);
    if (v == nullptr) {
        return false;
    }
    v->arb.on_fault(t_us, kind, active, scratch_);
    flush(*v, out);
    return true;
}

bool ArbiterBank::process_state(std::int64_t t_us, std::string_view vehicle,
                                const ArbiterStateSample& s, std::vector<Output>& out) {
    if (!finite3(s.vel_mps) || !finite3(s.pos_m)) {
        return counters_.reject(RejectReason::kNonFinite);
    }
    Vehicle* v = admit(t_us, vehicle);
    if (v == nullptr) {
        return false;
    }
    v->arb.on_state(t_us, s, scratch_);
    flush(*v, out);
    return true;
}

}  // namespace cfguard::core
