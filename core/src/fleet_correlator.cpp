// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/fleet_correlator.hpp"

#include <algorithm>

namespace cfguard::core {

namespace {

auto find_vehicle(std::vector<FleetEvidence>& list, std::string_view vehicle) {
    return std::find_if(list.begin(), list.end(),
                        [vehicle](const FleetEvidence& e) { return e.vehicle == vehicle; });
}

}  // namespace

FleetCorrelator::Cause& FleetCorrelator::cause(FaultKind kind, std::string_view subject) {
    const auto found = std::find_if(causes_.begin(), causes_.end(), [&](const Cause& c) {
        return c.kind == kind && c.subject == subject;
    });
    if (found != causes_.end()) {
        return *found;
    }
    return causes_.emplace_back(Cause{kind, std::string(subject), {}, {}});
}

bool FleetCorrelator::raised(FaultKind kind, std::string_view subject) const {
    return std::any_of(causes_.begin(), causes_.end(), [&](const Cause& c) {
        return c.kind == kind && c.subject == subject && !c.covered.empty();
    });
}

void FleetCorrelator::on_fault(std::int64_t t_us, std::string_view vehicle, FaultKind kind,
                               std::string_view channel, bool active,
                               std::vector<FleetChange>& out) {
    const auto fleet = fleet_kind_of(kind);
    if (!config_.enabled || !fleet) {
        return;
    }
    Cause& c = cause(*fleet, channel);
    const auto held = find_vehicle(c.active, vehicle);
    if (!active) {
        if (held == c.active.end()) {
            return;
        }
        c.active.erase(held);
        if (c.active.empty() && !c.covered.empty()) {
            out.push_back({t_us, c.kind, c.subject, false, std::move(c.covered)});
            c.covered.clear();
        }
        return;
    }
    if (held != c.active.end() || c.active.size() >= static_cast<std::size_t>(kMaxVehicles)) {
        return;  // heard already (from another detector service), or beyond what a cause holds
    }
    c.active.push_back({std::string(vehicle), kind, std::string(channel), t_us});
    if (!c.covered.empty()) {
        if (find_vehicle(c.covered, vehicle) == c.covered.end()) {
            c.covered.push_back(c.active.back());
            out.push_back({t_us, c.kind, c.subject, true, c.covered});
        }
        return;
    }
    raise_due(c, t_us, out);
}

void FleetCorrelator::advance_to(std::int64_t t_us, std::vector<FleetChange>& out) {
    for (Cause& c : causes_) {
        if (c.covered.empty()) {
            raise_due(c, t_us, out);
        }
    }
}

std::optional<std::int64_t> FleetCorrelator::due(const Cause& c) const {
    // Active evidence is kept by onset: the first run of min_vehicles within the window.
    const auto n = static_cast<std::size_t>(config_.min_vehicles);
    for (std::size_t last = n - 1; last < c.active.size(); ++last) {
        if (c.active[last].onset_us - c.active[last + 1 - n].onset_us <= config_.window_us) {
            return c.active[last].onset_us + hold_of(config_, c.kind);
        }
    }
    return std::nullopt;
}

void FleetCorrelator::raise_due(Cause& c, std::int64_t t_us, std::vector<FleetChange>& out) {
    const auto at = due(c);
    if (at && *at <= t_us) {
        c.covered = c.active;
        out.push_back({*at, c.kind, c.subject, true, c.covered});
    }
}

}  // namespace cfguard::core
