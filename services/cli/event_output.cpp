// SPDX-License-Identifier: Apache-2.0
#include "event_output.hpp"

#include "cfguard/core/time.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>

namespace cfguard::svc {

using core::DetectionEvent;
using core::Detector;
using core::EventType;

std::string event_to_json(const DetectionEvent& e, std::optional<double> arl0_s) {
    nlohmann::ordered_json j;
    j["t_us"] = e.t_us;
    j["vehicle"] = e.vehicle;
    j["detector"] = core::to_string(e.detector);
    if (e.type == EventType::kReboot) {
        j["event"] = "reboot";
        j["previous_t_us"] = static_cast<std::int64_t>(e.statistic * 1e6 + 0.5);
        return j.dump();
    }
    j["channel"] = e.channel;
    j["event"] = core::to_string(e.type);
    if (e.type == EventType::kFault) {
        j["kind"] = core::to_string(e.kind);
        j["active"] = e.active;
    }
    if (e.cleared_by_reboot) {
        j["reason"] = "reboot";
        return j.dump();
    }
    switch (e.detector) {
        case Detector::kResidual:
            j["g"] = e.statistic;
            j["h"] = e.threshold;
            if (e.type == EventType::kFault && arl0_s) {
                j["arl0_s"] = *arl0_s;
            }
            break;
        case Detector::kOutage:
            if (e.active) {
                j["silent_s"] = e.statistic;
            }
            j["timeout_s"] = e.threshold;
            break;
        case Detector::kDeck:
            j["count"] = static_cast<std::int64_t>(e.statistic);
            j["boot_count"] = static_cast<std::int64_t>(e.threshold);
            break;
        case Detector::kUser:
            j["statistic"] = e.statistic;
            j["threshold"] = e.threshold;
            break;
        case Detector::kVehicle:
            break;
    }
    return j.dump();
}

namespace {
nlohmann::ordered_json modes_to_json(const core::Setpoints& s) {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < s.axes.size(); ++i) {
        if (const auto& a = s.axes[i]) {
            j[std::string(core::kAxisNames[i])] = {
                {"mode", core::kAxisModeNames[static_cast<std::size_t>(a->mode)]},
                {"value", a->value}};
        }
    }
    return j;
}
}  // namespace

std::string decision_to_json(std::int64_t t_us, std::string_view vehicle, const core::Decision& d) {
    nlohmann::ordered_json j;
    j["t_us"] = t_us;
    j["vehicle"] = vehicle;
    j["action"] = core::kActionNames[static_cast<std::size_t>(d.action)];
    j["reason"] =
        d.reason.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(d.reason);
    j["phase"] = core::kPhaseNames[static_cast<std::size_t>(d.phase)];
    j["levelout_timeout_ms"] = d.plan.levelout_timeout_ms;
    j["descent_timeout_ms"] = d.plan.descent_timeout_ms;
    j["levelout"] = modes_to_json(d.plan.levelout);
    j["descent"] = modes_to_json(d.plan.descent);
    if (d.plan.hover_thrust) {
        j["hover_thrust"] = *d.plan.hover_thrust;
    }
    return j.dump();
}

std::string estimate_to_json(std::int64_t t_us, std::string_view vehicle,
                             const core::UnbalanceEstimate& e) {
    nlohmann::ordered_json j;
    j["t_us"] = t_us;
    j["vehicle"] = vehicle;
    j["unbalance_mg_mm"] = e.unbalance_mg_mm;
    j["noise_std"] = e.noise_std_mps2;
    j["damaged"] = e.damaged;
    j["confidence"] = e.confidence;
    j["steps"] = e.steps;
    return j.dump();
}

std::string TimelineTable::header() {
    return "  time [s]  vehicle      detector  channel       change  kind         detail\n"
           "  --------  -----------  --------  ------------  ------  -----------  "
           "------------------------------\n";
}

std::string TimelineTable::row(const DetectionEvent& e) {
    if (e.type == EventType::kViolation) {
        return {};
    }
    char detail[96] = "";
    const char* change = e.active ? "START" : "clear";
    const std::string kind(e.type == EventType::kReboot ? std::string_view("-")
                                                        : core::to_string(e.kind));
    if (e.type == EventType::kReboot) {
        change = "REBOOT";
        std::snprintf(detail, sizeof detail, "time went back from %.3f s", e.statistic);
    } else if (e.cleared_by_reboot) {
        std::snprintf(detail, sizeof detail, "cleared by reboot");
    } else if (e.active) {
        switch (e.detector) {
            case Detector::kResidual:
                std::snprintf(detail, sizeof detail, "CUSUM g=%.1f > h=%.1f", e.statistic,
                              e.threshold);
                break;
            case Detector::kOutage:
                std::snprintf(detail, sizeof detail, "silent %.2f s (timeout %.2f s)", e.statistic,
                              e.threshold);
                break;
            case Detector::kDeck:
                std::snprintf(detail, sizeof detail, "%.0f decks, %.0f at boot", e.statistic,
                              e.threshold);
                break;
            case Detector::kUser:
                std::snprintf(detail, sizeof detail, "statistic %.6g vs %.6g", e.statistic,
                              e.threshold);
                break;
            case Detector::kVehicle:
                break;
        }
    }
    char line[256];
    const std::string vehicle(e.vehicle.substr(0, 11));
    const std::string channel(e.channel.substr(0, 12));
    std::snprintf(line, sizeof line, "%10.3f  %-11s  %-8s  %-12s  %-6s  %-11s  %s\n",
                  core::to_seconds(e.t_us), vehicle.c_str(),
                  std::string(core::to_string(e.detector)).c_str(),
                  channel.empty() ? "-" : channel.c_str(), change, kind.c_str(), detail);
    return line;
}

}  // namespace cfguard::svc
