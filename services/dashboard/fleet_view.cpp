// SPDX-License-Identifier: Apache-2.0
#include "fleet_view.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <utility>

#include "cfguard/crtp/commands.hpp"
#include "msg_json.hpp"

namespace cfguard::dash {

using nlohmann::json;
namespace sup = gateway::crtp::supervisor_info;

namespace {

// The first row whose bit is set names the phase: the most telling state first.
constexpr std::array<std::pair<std::uint16_t, std::string_view>, 7> kPhases{{
    {sup::kIsCrashed, "crashed"},
    {sup::kIsLocked, "locked"},
    {sup::kIsTumbled, "tumbled"},
    {sup::kIsFlying, "flying"},
    {sup::kIsArmed, "armed"},
    {sup::kCanFly, "ready"},
    {sup::kCanBeArmed, "checks passed"},
}};

std::shared_ptr<const std::string> text_of(const json& j) {
    return std::make_shared<const std::string>(svc::json_text(j));
}

}  // namespace

std::string_view supervisor_phase(std::uint16_t bits) {
    for (const auto& [bit, name] : kPhases) {
        if ((bits & bit) != 0) {
            return name;
        }
    }
    return "not ready";
}

FleetView::FleetView(FleetViewConfig config) : config_(config) {}

FleetView::Card& FleetView::card(const std::string& vehicle) {
    auto [it, added] = cards_.try_emplace(vehicle);
    if (added) {
        it->second.json = {{"vehicle", vehicle}, {"silent", false}, {"faults", json::object()}};
    }
    return it->second;
}

namespace {

/// {"type":…,"seq":…,"vehicle":…,"data":PAYLOAD}: the sample's JSON is serialized once and
/// spliced in, for the pages and for Foxglove.
std::shared_ptr<const std::string> envelope(const std::string& type,
                                            std::optional<std::uint64_t> seq,
                                            const std::string& vehicle, const std::string& payload,
                                            std::int64_t now_ns) {
    json head = {{"type", type}, {"vehicle", vehicle}};
    if (seq) {
        head["seq"] = *seq;
    }
    if (now_ns != 0) {
        head["at_ns"] = now_ns;  // when the dashboard received the sample: where a delay lives
    }
    std::string text = svc::json_text(head);
    text.pop_back();  // the closing brace
    text += ",\"data\":";
    text += payload;
    text += '}';
    return std::make_shared<const std::string>(std::move(text));
}

}  // namespace

void FleetView::event(const std::string& type, const std::string& vehicle, const json& data,
                      std::vector<Message>& out, const char* topic, std::int64_t now_ns) {
    auto payload = text_of(data);
    auto text = envelope(type, ++seq_, vehicle, *payload, now_ns);
    recent_.push_back(text);
    while (recent_.size() > config_.recent_events) {
        recent_.pop_front();
    }
    out.push_back({Lane::kEvent, "", std::move(text), topic, std::move(payload), now_ns});
}

void FleetView::bulk(const std::string& type, const std::string& vehicle, const json& data,
                     std::vector<Message>& out, const char* topic, std::int64_t now_ns) {
    auto payload = text_of(data);
    out.push_back({Lane::kBulk, type + "/" + vehicle,
                   envelope(type, std::nullopt, vehicle, *payload, now_ns), topic,
                   std::move(payload), now_ns});
}

void FleetView::on_state(const msg::State& s, std::int64_t now_ns, std::vector<Message>& out) {
    const std::string vehicle = s.vehicle().c_str();
    Card& c = card(vehicle);
    c.last_state_ns = now_ns;
    if (s.flying() && !c.json.value("flew", false)) {
        c.json["flew"] = true;  // what makes "on the floor" a landing
    }
    if (c.state_sent_ns != 0 && now_ns - c.state_sent_ns < config_.state_interval_ns) {
        return;
    }
    c.state_sent_ns = now_ns;
    json data = {{"vehicle", vehicle},
                 {"t_us", s.t_us()},
                 {"pos_m", s.pos_m()},
                 {"vel_mps", s.vel_mps()},
                 {"rpy_deg", s.rpy_deg()},
                 {"vbat_v", s.vbat_v()},
                 {"flying", s.flying()},
                 {"tumbled", s.tumbled()},
                 {"supervisor_bits", s.supervisor_bits()},
                 {"phase", supervisor_phase(s.supervisor_bits())},
                 {"received_ns", s.received_ns()}};
    c.json["state"] = data;
    bulk("state", vehicle, data, out, dds::topic::kState, now_ns);
}

void FleetView::on_innovation(const msg::InnovationBatch& b, std::int64_t now_ns,
                              std::vector<Message>& out) {
    const std::string vehicle = b.vehicle().c_str();
    Card& c = card(vehicle);
    for (const auto& u : b.updates()) {
        // The gateway's predicted angles of a stock vehicle carry no measurement's NIS.
        if (u.channel() != msg::CHANNEL_SWEEP || u.predicted()) {
            continue;
        }
        if (c.nis.empty() || u.t_us() - c.nis.back().first >= config_.nis_bin_us ||
            u.t_us() < c.nis.back().first) {
            c.nis.emplace_back(u.t_us(), u.nis());
        } else {
            c.nis.back().second = std::max(c.nis.back().second, u.nis());
        }
    }
    if (c.nis.empty() || now_ns - c.nis_sent_ns < config_.nis_window_ns) {
        return;
    }
    json t = json::array();
    json nis = json::array();
    for (const auto& [t_us, value] : c.nis) {
        t.push_back(t_us);
        nis.push_back(value);
    }
    c.nis.clear();
    c.nis_sent_ns = now_ns;
    bulk("nis", vehicle, {{"t_us", std::move(t)}, {"nis", std::move(nis)}}, out);
}

void FleetView::on_link(const msg::LinkStatus& l, std::int64_t now_ns, std::vector<Message>& out) {
    const std::string vehicle = l.vehicle().c_str();
    json data = {{"vehicle", vehicle},
                 {"uri", l.uri().c_str()},
                 {"connected", l.connected()},
                 {"extension", l.extension()},
                 {"quality", l.quality()},
                 {"reconnects", l.reconnects()},
                 {"gaps", l.gaps()},
                 {"implausible", l.implausible()},
                 {"client_attached", l.client_attached()}};
    card(vehicle).json["link"] = data;
    bulk("link", vehicle, data, out, dds::topic::kLink, now_ns);
}

void FleetView::on_silence(const std::string& vehicle, bool silent, std::vector<Message>& out) {
    card(vehicle).json["silent"] = silent;
    event("silence", vehicle, json{{"silent", silent}}, out);
}

void FleetView::on_capability(const msg::Capability& c, std::vector<Message>& out) {
    const std::string vehicle = c.vehicle().c_str();
    json data = svc::to_json(c);
    card(vehicle).json["capability"] = data;
    event("capability", vehicle, data, out);
}

void FleetView::on_fault(const msg::FaultEvent& f, std::int64_t now_ns, std::vector<Message>& out) {
    const std::string vehicle = f.vehicle().c_str();
    json data = svc::to_json(f);
    // One entry per kind and channel: an outage of the sweeps and one of the headings are two.
    card(vehicle).json["faults"][std::string(f.kind().c_str()) + "/" + f.channel().c_str()] = data;
    event("fault", vehicle, data, out, dds::topic::kFault, now_ns);
}

void FleetView::on_override(const msg::OverrideCommand& c, std::int64_t now_ns,
                            std::vector<Message>& out) {
    const std::string vehicle = c.vehicle().c_str();
    json data = svc::to_json(c);
    card(vehicle).json["override"] = data;
    event("override", vehicle, data, out, dds::topic::kOverride, now_ns);
}

void FleetView::on_ack(const msg::OverrideAck& a, std::int64_t now_ns, std::vector<Message>& out) {
    const std::string vehicle = a.vehicle().c_str();
    json data = svc::to_json(a);
    card(vehicle).json["ack"] = data;
    event("ack", vehicle, data, out, dds::topic::kAck, now_ns);
}

void FleetView::on_unbalance(const msg::UnbalanceHealth& h, std::int64_t now_ns,
                             std::vector<Message>& out) {
    const std::string vehicle = h.vehicle().c_str();
    json data = svc::to_json(h);
    card(vehicle).json["unbalance"] = data;
    bulk("unbalance", vehicle, data, out, dds::topic::kUnbalance, now_ns);
}

void FleetView::on_residual(const msg::ResidualHealth& h, std::int64_t now_ns,
                            std::vector<Message>& out) {
    const std::string vehicle = h.vehicle().c_str();
    json data = svc::to_json(h);
    card(vehicle).json["residual"] = data;
    bulk("cusum", vehicle, data, out, dds::topic::kResidualHealth, now_ns);
}

std::string FleetView::snapshot(std::int64_t now_ns) const {
    json vehicles = json::array();
    for (const auto& [name, c] : cards_) {
        json j = c.json;
        j["age_ms"] = c.last_state_ns == 0
                          ? json(nullptr)
                          : json(static_cast<double>(now_ns - c.last_state_ns) / 1e6);
        vehicles.push_back(std::move(j));
    }
    // The events are already text: spliced in, not parsed again.
    std::string events = "[";
    for (const auto& e : recent_) {
        events += (events.size() > 1 ? "," : "") + *e;
    }
    events += "]";
    std::string head =
        svc::json_text({{"type", "snapshot"}, {"seq", seq_}, {"vehicles", vehicles}});
    head.pop_back();  // the closing brace
    return head + ",\"events\":" + events + "}";
}

std::vector<std::string> FleetView::vehicles() const {
    std::vector<std::string> names;
    for (const auto& [name, c] : cards_) {
        names.push_back(name);
    }
    return names;
}

}  // namespace cfguard::dash
