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
    const auto recent = std::count_if(c.active.begin(), c.active.end(), [&](const auto& e) {
        return t_us - e.onset_us <= config_.window_us;
    });
    if (recent >= config_.min_vehicles) {
        c.covered = c.active;
        out.push_back({t_us, c.kind, c.subject, true, c.covered});
    }
}

}  // namespace cfguard::core
