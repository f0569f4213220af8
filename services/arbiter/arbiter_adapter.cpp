// SPDX-License-Identifier: Apache-2.0
#include "arbiter_adapter.hpp"

#include <algorithm>
#include <variant>

#include "cfguard/core/fault_kind.hpp"
#include "cfguard/link/link.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {

namespace {

/// The correlator's host time [us] from the DDS clock's [ns].
std::int64_t host_us(std::uint64_t now_ns) { return static_cast<std::int64_t>(now_ns / 1000u); }

std::uint32_t clamp_ms(std::int64_t ms) {
    return static_cast<std::uint32_t>(std::clamp<std::int64_t>(ms, 0, 0xFFFFFFFF));
}

}  // namespace

std::uint32_t next_sequence(std::uint32_t last, std::uint64_t now_ns) {
    const auto tick = static_cast<std::uint32_t>(now_ns / 10000000u);
    return tick > last ? tick : last + 1;
}

msg::OverrideCommand to_command(const std::string& vehicle, std::int64_t t_us,
                                const core::Decision& d) {
    msg::OverrideCommand c;
    c.vehicle(vehicle);
    c.action(wire::to_wire(d.action));
    wire::put(c.reason(), d.reason);
    c.phase(std::string(core::kPhaseNames[static_cast<std::size_t>(d.phase)]));
    c.levelout(wire::to_wire(d.plan.levelout));
    c.descent(wire::to_wire(d.plan.descent));
    c.levelout_timeout_ms(clamp_ms(d.plan.levelout_timeout_ms));
    c.descent_timeout_ms(clamp_ms(d.plan.descent_timeout_ms));
    c.hover_thrust(static_cast<float>(d.plan.hover_thrust.value_or(0.0)));
    c.t_us(t_us);
    wire::put(c.rule(), d.reason.empty() ? "" : ("actions." + d.reason));
    return c;
}

ArbiterAdapter::ArbiterAdapter(const core::ArbiterConfig& config, std::string source, bool shadow,
                               const core::FleetConfig& fleet, const core::RoomConfig& room)
    : bank_(config),
      source_(std::move(source)),
      shadow_(shadow),
      fleet_(fleet),
      fleet_min_vehicles_(fleet.min_vehicles),
      fleet_links_(fleet.enabled && fleet.links),
      others_hold_(fleet.enabled && fleet.others_hold),
      fleet_hold_us_(fleet.window_us + fleet.hold_us),
      room_(room) {}

void ArbiterAdapter::emit(const std::vector<core::ArbiterBank::Output>& outputs,
                          std::vector<msg::OverrideCommand>& out) {
    for (const auto& o : outputs) {
        const std::string vehicle(o.vehicle);
        msg::OverrideCommand c = to_command(vehicle, o.t_us, o.decision);
        const std::uint64_t now = dds::now_ns();
        std::uint32_t& last = last_seq_[vehicle];
        last = next_sequence(last, now);
        c.seq(last);
        c.shadow(shadow_);
        const auto& causes = causes_[vehicle];
        if (const auto found = causes.find(o.decision.reason); found != causes.end()) {
            c.detector(found->second.detector());
            c.statistic(found->second.statistic());
            c.threshold(found->second.threshold());
            c.hops(found->second.hops());
        }
        c.hops().arbitrated_ns(now);
        out.push_back(std::move(c));
    }
}

void ArbiterAdapter::on_fault(const msg::FaultEvent& f, std::vector<msg::OverrideCommand>& out,
                              std::uint64_t now_ns) {
    const std::string vehicle = f.vehicle().c_str();
    const std::string kind = f.kind().c_str();
    std::int64_t& last = last_t_us_[vehicle];
    last = std::max(last, f.t_us());
    if (f.active()) {
        causes_[vehicle][kind] = f;
    }
    if (const auto k = core::fault_kind(kind);
        k == core::FaultKind::kOperatorLand || k == core::FaultKind::kOperatorStop) {
        operator_active_[vehicle][*k == core::FaultKind::kOperatorStop] = f.active();
    }
    scratch_.clear();
    bank_.process_fault(last, vehicle, kind, f.active(), scratch_);
    emit(scratch_, out);
    if (const auto k = core::fault_kind(kind)) {
        step_fleet(
            [&](auto& changes) {
                fleet_.on_fault(host_us(now_ns), vehicle, *k, f.channel().c_str(), f.active(),
                                changes);
            },
            out);
    }
}

template <class Step>
void ArbiterAdapter::step_fleet(Step&& step, std::vector<msg::OverrideCommand>& out) {
    // Its own vector: deciding a covered vehicle's fault comes back through on_fault.
    std::vector<core::FleetChange> changes;
    step(changes);
    for (const auto& c : changes) {
        on_fleet(c, out);
    }
}

msg::FaultEvent ArbiterAdapter::own_fault(const std::string& vehicle, std::string_view kind,
                                          const char* detector, std::string_view channel,
                                          bool active, std::uint64_t detected_ns) {
    msg::FaultEvent f;
    f.vehicle(vehicle);
    wire::put(f.kind(), kind);
    f.detector(detector);
    wire::put(f.channel(), channel);
    wire::put(f.source(), source_);
    f.active(active);
    f.t_us(last_t_us_[vehicle]);   // decided at the vehicle's latest known time
    f.seq(++fault_seq_[vehicle]);  // numbered per vehicle from 1, as a detector's are
    f.hops().detected_ns(detected_ns);
    return f;
}

void ArbiterAdapter::on_fleet(const core::FleetChange& c, std::vector<msg::OverrideCommand>& out) {
    const std::string kind(core::to_string(c.kind));
    msg::FleetFault ff;
    wire::put(ff.kind(), kind);
    wire::put(ff.subject(), c.subject);
    wire::put(ff.source(), source_);
    ff.active(c.active);
    for (const auto& e : c.covered) {
        msg::FleetEvidence m;
        m.vehicle(e.vehicle);
        wire::put(m.kind(), core::to_string(e.kind));
        wire::put(m.channel(), e.channel);
        m.onset_ns(static_cast<std::uint64_t>(e.onset_us) * 1000u);
        ff.covered().push_back(std::move(m));
    }
    ff.t_ns(static_cast<std::uint64_t>(c.t_us) * 1000u);
    ff.seq(++fleet_seq_[{kind, c.subject}]);
    fleet_out_.push_back(ff);
    const auto size = static_cast<double>(c.covered.size());
    std::set<std::string> covered;
    for (const auto& e : c.covered) {
        covered.insert(e.vehicle);
        fleet_event(e.vehicle, kind, c.subject, c.active, size, ff.t_ns(), out);
    }
    if (!others_hold_) {
        return;
    }
    // The others hold while it is active: every vehicle heard of that flies, or already holds
    // for it; one the cause grows to cover is its own fault's now.
    const std::string hold(core::to_string(core::FaultKind::kFleetHold));
    std::vector<std::string> vehicles;
    for (const auto& [vehicle, t] : last_t_us_) {
        vehicles.push_back(vehicle);
    }
    for (const auto& vehicle : vehicles) {
        const auto held = fleet_raised_.find({vehicle, hold});
        const bool holds = held != fleet_raised_.end() && held->second.count(c.subject) > 0;
        fleet_event(vehicle, hold, c.subject,
                    c.active && covered.count(vehicle) == 0 && (holds || bank_.flying(vehicle)),
                    size, ff.t_ns(), out);
    }
}

void ArbiterAdapter::fleet_event(const std::string& vehicle, const std::string& kind,
                                 const std::string& subject, bool active, double covered,
                                 std::uint64_t t_ns, std::vector<msg::OverrideCommand>& out) {
    // Raised once per cause (a grown cause repeats the vehicles it already covered), with the
    // cause's size against its threshold. Its arbiter holds the kind while any cause of it
    // covers the vehicle (two stations down).
    auto& subjects = fleet_raised_[{vehicle, kind}];
    if (active ? !subjects.insert(subject).second : subjects.erase(subject) == 0) {
        return;
    }
    msg::FaultEvent f = own_fault(vehicle, kind, "fleet", subject, active, t_ns);
    f.statistic(covered);
    f.threshold(static_cast<double>(fleet_min_vehicles_));
    fleet_faults_.push_back(f);
    if (active ? subjects.size() == 1 : subjects.empty()) {
        on_fault(f, out, t_ns);
    }
}

void ArbiterAdapter::on_room(const core::RoomChange& c, std::vector<msg::OverrideCommand>& out) {
    // Raised at its first falling vehicle, cleared after its last.
    const bool hold = room_.holding(c.neighbour);
    if (hold == (room_held_.count(c.neighbour) > 0)) {
        return;
    }
    if (hold) {
        room_held_.insert(c.neighbour);
    } else {
        room_held_.erase(c.neighbour);
    }
    room_recovered_.erase(c.neighbour);  // the room decides it now
    room_event(c.neighbour, c.falling, hold, c.distance_m, out);
}

void ArbiterAdapter::room_event(const std::string& neighbour, const std::string& falling, bool hold,
                                double distance_m, std::vector<msg::OverrideCommand>& out) {
    msg::FaultEvent f = own_fault(neighbour, core::to_string(core::FaultKind::kMakeRoom), "fleet",
                                  falling, hold, dds::now_ns());
    f.statistic(distance_m);
    f.threshold(room_.config().radius_m);
    fleet_faults_.push_back(f);
    on_fault(f, out);
}

std::string link_radio(std::string_view uri) {
    const auto parsed = gateway::link::parse_uri(uri);
    const auto* u = std::get_if<gateway::link::LinkUri>(&parsed);
    if (u == nullptr) {
        return std::string(uri);  // not a link the gateway parses: its own radio
    }
    if (u->scheme == gateway::link::LinkUri::Scheme::kUdp) {
        return "udp://" + u->host;
    }
    return "radio://" + (u->serial.empty() ? std::to_string(u->dongle) : u->serial);
}

void ArbiterAdapter::link_evidence(const std::string& vehicle, core::FaultKind kind,
                                   const std::string& subject, std::string& raised, bool lost,
                                   std::vector<msg::OverrideCommand>& out, std::uint64_t now_ns) {
    if (!fleet_links_ || lost == !raised.empty() ||
        (lost && (subject.empty() || !bank_.flying(vehicle)))) {
        return;  // off, no change, no radio or gateway known, or a landed vehicle
    }
    // Cleared on the subject it was raised on, even if the vehicle's URI changed since.
    const std::string on = lost ? subject : raised;
    raised = lost ? on : std::string();
    step_fleet(
        [&](auto& changes) { fleet_.on_fault(host_us(now_ns), vehicle, kind, on, lost, changes); },
        out);
}

void ArbiterAdapter::on_link(const msg::LinkStatus& l, const std::string& gateway,
                             std::vector<msg::OverrideCommand>& out, std::uint64_t now_ns) {
    const std::string vehicle = l.vehicle().c_str();
    Link& link = links_[vehicle];
    if (l.uri().size() > 0) {
        link.radio = link_radio(l.uri().c_str());
    }
    if (!gateway.empty()) {
        link.gateway = gateway;
    }
    // Heard: whatever it says of the link, its gateway is there.
    link_evidence(vehicle, core::FaultKind::kLinkSilent, link.gateway, link.silent_gateway, false,
                  out, now_ns);
    // A link not yet up is a vehicle connecting, not one lost.
    link.was_up = link.was_up || l.connected();
    if (link.was_up) {
        link_evidence(vehicle, core::FaultKind::kLinkLost, link.radio, link.lost_radio,
                      !l.connected(), out, now_ns);
    }
}

void ArbiterAdapter::on_link_silence(const std::string& vehicle, bool silent,
                                     std::vector<msg::OverrideCommand>& out, std::uint64_t now_ns) {
    const auto found = links_.find(vehicle);
    if (silent && found != links_.end() && found->second.was_up) {
        Link& link = found->second;
        link_evidence(vehicle, core::FaultKind::kLinkSilent, link.gateway, link.silent_gateway,
                      true, out, now_ns);
    }
    // Heard again: its next status clears it.
}

void ArbiterAdapter::advance_fleet(std::vector<msg::OverrideCommand>& out, std::uint64_t now_ns) {
    step_fleet([&](auto& changes) { fleet_.advance_to(host_us(now_ns), changes); }, out);
    // A predecessor's fleet_hold that no cause of ours took over in time: released.
    const std::string hold(core::to_string(core::FaultKind::kFleetHold));
    for (auto it = fleet_recovered_.begin(); it != fleet_recovered_.end();) {
        if (host_us(now_ns) < it->second.until_us) {
            ++it;
            continue;
        }
        const std::string vehicle = it->first;
        const std::string subject = it->second.held_for;
        it = fleet_recovered_.erase(it);
        if (const auto held = fleet_raised_.find({vehicle, hold});
            held == fleet_raised_.end() || held->second.empty()) {
            msg::FaultEvent f = own_fault(vehicle, hold, "fleet", subject, false, now_ns);
            f.threshold(static_cast<double>(fleet_min_vehicles_));
            fleet_faults_.push_back(f);
            on_fault(f, out, now_ns);
        }
    }
}

void ArbiterAdapter::take_fleet(std::vector<msg::FaultEvent>& faults,
                                std::vector<msg::FleetFault>& fleet) {
    faults.insert(faults.end(), fleet_faults_.begin(), fleet_faults_.end());
    fleet.insert(fleet.end(), fleet_out_.begin(), fleet_out_.end());
    fleet_faults_.clear();
    fleet_out_.clear();
}

void ArbiterAdapter::on_state(const msg::State& s, std::vector<msg::OverrideCommand>& out) {
    const std::string vehicle = s.vehicle().c_str();
    std::int64_t& last = last_t_us_[vehicle];
    if (s.t_us() < last) {
        return;  // best-effort telemetry overtaken by a fault decided later
    }
    last = s.t_us();
    core::ArbiterStateSample a;
    a.vel_mps = {s.vel_mps()[0], s.vel_mps()[1], s.vel_mps()[2]};
    a.pos_m = {s.pos_m()[0], s.pos_m()[1], s.pos_m()[2]};
    a.flying = s.flying();
    a.tumbled = s.tumbled();
    a.thrust = s.thrust();
    a.roll_pitch_deg = {s.rpy_deg()[0], s.rpy_deg()[1]};
    scratch_.clear();
    bank_.process_state(last, vehicle, a, scratch_);
    emit(scratch_, out);
    if (room_.config().enabled) {
        const core::Decision* d = bank_.decision(vehicle);
        std::vector<core::RoomChange> changes;
        room_.update(vehicle, last, a.pos_m, a.vel_mps, bank_.flying(vehicle),
                     d == nullptr ? core::Falling::kNo : core::falling_of(d->action, d->phase),
                     changes);
        for (const auto& c : changes) {
            on_room(c, out);
        }
    }
    if (const auto found = recovered_.find(vehicle); found != recovered_.end()) {
        const auto faults = std::move(found->second);
        recovered_.erase(found);
        for (auto [kind, f] : faults) {
            if (f.active()) {
                f.t_us(last);
                on_fault(f, out);
                if (kind == core::to_string(core::FaultKind::kMakeRoom) &&
                    !room_.holding(vehicle)) {
                    room_recovered_[vehicle] = {last + room_.config().settle_us,
                                                f.channel().c_str()};
                }
                if (kind == core::to_string(core::FaultKind::kFleetHold)) {
                    // Our causes come back from the detectors' own history: a window and a
                    // hold of host time after the vehicles' first states at the latest.
                    fleet_recovered_[vehicle] = {host_us(dds::now_ns()) + fleet_hold_us_,
                                                 f.channel().c_str()};
                }
            }
        }
    }
    if (const auto held = room_recovered_.find(vehicle);
        held != room_recovered_.end() && last >= held->second.until_us) {
        const std::string falling = held->second.held_for;
        room_recovered_.erase(held);
        room_event(vehicle, falling, false, 0.0, out);  // no falling vehicle holds it now
    }
}

void ArbiterAdapter::recover(const msg::FaultEvent& f) {
    recovered_[f.vehicle().c_str()][f.kind().c_str()] = f;
}

void ArbiterAdapter::on_detector(const std::string& service,
                                 const std::vector<std::string>& vehicles, bool lost,
                                 std::vector<msg::FaultEvent>& faults,
                                 std::vector<msg::OverrideCommand>& out) {
    for (const auto& vehicle : vehicles) {
        const auto key = std::make_pair(service, vehicle);
        if (lost == (lost_.count(key) > 0)) {
            continue;  // no change
        }
        if (lost) {
            lost_.insert(key);
        } else {
            lost_.erase(key);
        }
        // Raised while any service covering the vehicle is lost, cleared when none is.
        bool any = false;
        for (const auto& [s, v] : lost_) {
            any = any || v == vehicle;
        }
        const msg::FaultEvent f =
            own_fault(vehicle, core::to_string(core::FaultKind::kDetectorLost), "arbiter", service,
                      any, dds::now_ns());
        faults.push_back(f);
        on_fault(f, out);
    }
}

void ArbiterAdapter::on_operator(const msg::OperatorRequest& r,
                                 std::vector<msg::FaultEvent>& faults,
                                 std::vector<msg::OverrideCommand>& out, std::string* refused) {
    const std::string vehicle = r.vehicle().c_str();
    const auto last = last_t_us_.find(vehicle);
    if (last == last_t_us_.end()) {
        // No state nor fault of it yet: no time to decide at, and perhaps a name mistyped.
        if (refused != nullptr) {
            *refused = "no state of vehicle '" + vehicle + "' yet";
        }
        return;
    }
    const auto raise = [&](core::FaultKind kind, bool on) {
        if (operator_active_[vehicle][kind == core::FaultKind::kOperatorStop] == on) {
            return;
        }
        const msg::FaultEvent f =
            own_fault(vehicle, core::to_string(kind), "operator",
                      r.who().size() == 0 ? "operator" : r.who().c_str(), on, r.requested_ns());
        faults.push_back(f);
        on_fault(f, out);
    };
    const std::size_t before = faults.size();
    switch (r.action()) {
        case msg::OPERATOR_LAND:
            raise(core::FaultKind::kOperatorLand, true);
            break;
        case msg::OPERATOR_STOP:
            raise(core::FaultKind::kOperatorStop, true);
            break;
        case msg::OPERATOR_RELEASE:
            raise(core::FaultKind::kOperatorLand, false);
            raise(core::FaultKind::kOperatorStop, false);
            break;
        default:
            if (refused != nullptr) {
                *refused = "unknown operator action " + std::to_string(r.action());
            }
            return;
    }
    if (faults.size() == before && refused != nullptr) {
        *refused = std::string("already ") +
                   (r.action() == msg::OPERATOR_RELEASE ? "released" : "requested");
    }
}

}  // namespace cfguard::svc
