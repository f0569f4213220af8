// SPDX-License-Identifier: Apache-2.0
#include "msg_json.hpp"

#include <cmath>

namespace cfguard::svc {

using nlohmann::json;

namespace {

template <std::size_t N>
std::string str(const eprosima::fastrtps::fixed_string<N>& s) {
    return s.c_str();
}

json hops(const msg::Hops& h) {
    return {{"telemetry_received_ns", h.telemetry_received_ns()},
            {"telemetry_published_ns", h.telemetry_published_ns()},
            {"detected_ns", h.detected_ns()},
            {"arbitrated_ns", h.arbitrated_ns()},
            {"override_sent_ns", h.override_sent_ns()},
            {"acked_ns", h.acked_ns()}};
}

json axes(const wire::WireAxes& a) {
    json out = json::object();
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (a[i].mode() != msg::AXIS_UNSET) {
            out[std::string(core::kAxisNames[i])] = {{"mode", wire::name(a[i].mode())},
                                                     {"value", a[i].value()}};
        }
    }
    return out;
}

}  // namespace

json to_json(const msg::State& m) {
    return {{"vehicle", str(m.vehicle())},
            {"t_us", m.t_us()},
            {"pos_m", m.pos_m()},
            {"vel_mps", m.vel_mps()},
            {"rpy_deg", m.rpy_deg()},
            {"supervisor_bits", m.supervisor_bits()},
            {"flying", m.flying()},
            {"tumbled", m.tumbled()},
            {"vbat_v", m.vbat_v()},
            {"thrust", m.thrust()},
            {"bs_active", m.bs_active_valid() ? json(m.bs_active()) : json(nullptr)},
            {"lighthouse_deck", m.lighthouse_deck()},
            {"stations_fresh", m.stations_fresh_valid() ? json(m.stations_fresh()) : json(nullptr)},
            {"received_ns", m.received_ns()}};
}

json to_json(const msg::InnovationBatch& m) {
    json updates = json::array();
    for (const auto& u : m.updates()) {
        json j = {{"t_us", u.t_us()},         {"channel", wire::name(u.channel())},
                  {"sensor", u.sensor()},     {"basestation", u.basestation()},
                  {"accepted", u.accepted()}, {"nis", u.nis()}};
        if (u.has_residual()) {
            j["innovation"] = u.epsilon();
            j["variance"] = u.variance();
        }
        if (u.predicted()) {
            j["predicted"] = true;
        }
        updates.push_back(std::move(j));
    }
    return {{"vehicle", str(m.vehicle())}, {"updates", updates}, {"received_ns", m.received_ns()}};
}

json to_json(const msg::ImuBatch& m) {
    json samples = json::array();
    for (const auto& s : m.samples()) {
        samples.push_back({{"t_us", s.t_us()},
                           {"acc_mps2", s.acc_mps2()},
                           {"gyro_dps", s.gyro_dps()},
                           {"pwm", s.pwm()}});
    }
    return {{"vehicle", str(m.vehicle())},
            {"samples", samples},
            {"raw_acc", m.raw_acc()},
            {"received_ns", m.received_ns()}};
}

json to_json(const msg::Decks& m) {
    return {{"vehicle", str(m.vehicle())}, {"t_us", m.t_us()}, {"count", m.count()}};
}

json to_json(const msg::NamedValues& m) {
    json values = json::object();
    for (const auto& v : m.values()) {
        values[str(v.name())] = v.value();
    }
    return {{"vehicle", str(m.vehicle())},
            {"t_us", m.t_us()},
            {"values", values},
            {"received_ns", m.received_ns()}};
}

json to_json(const msg::LinkStatus& m) {
    return {{"vehicle", str(m.vehicle())},
            {"uri", str(m.uri())},
            {"connected", m.connected()},
            {"protocol_version", m.protocol_version()},
            {"extension", m.extension()},
            {"last_packet_ns", m.last_packet_ns()},
            {"log_samples", m.log_samples()},
            {"gaps", m.gaps()},
            {"malformed", m.malformed()},
            {"implausible", m.implausible()},
            {"reconnects", m.reconnects()},
            {"quality", m.quality()},
            {"packets_up", m.packets_up()},
            {"packets_down", m.packets_down()},
            {"radio_exchanges", m.radio_exchanges()},
            {"radio_lost", m.radio_lost()},
            {"radio_retries", m.radio_retries()},
            {"relay_port", m.relay_port()},
            {"client_attached", m.client_attached()},
            {"client_packets", m.client_packets()},
            {"client_held", m.client_held()}};
}

json to_json(const msg::Capability& m) {
    const auto names = [](const auto& seq) {
        std::vector<std::string> out;
        for (const auto& n : seq) {
            out.push_back(str(n.name()));
        }
        return out;
    };
    json detectors = json::array();
    for (const auto& d : m.detectors()) {
        detectors.push_back({{"name", str(d.name())},
                             {"coverage", wire::name(d.coverage())},
                             {"detail", str(d.detail())}});
    }
    return {{"vehicle", str(m.vehicle())},
            {"uri", str(m.uri())},
            {"firmware", str(m.firmware())},
            {"device", str(m.device())},
            {"protocol_version", m.protocol_version()},
            {"extension", m.extension()},
            {"decks", str(m.decks())},
            {"subscribed", names(m.subscribed())},
            {"missing", names(m.missing())},
            {"detectors", detectors},
            {"log_packets_per_s", m.log_packets_per_s()},
            {"connected_ns", m.connected_ns()}};
}

json to_json(const msg::FaultEvent& m) {
    return {{"vehicle", str(m.vehicle())},
            {"kind", str(m.kind())},
            {"detector", str(m.detector())},
            {"channel", str(m.channel())},
            {"source", str(m.source())},
            {"active", m.active()},
            {"statistic", m.statistic()},
            {"threshold", m.threshold()},
            {"arl0_s", m.arl0_s()},
            {"t_us", m.t_us()},
            {"seq", m.seq()},
            {"hops", hops(m.hops())}};
}

json to_json(const msg::UnbalanceHealth& m) {
    return {{"vehicle", str(m.vehicle())}, {"t_us", m.t_us()},
            {"mr_mg_mm", m.mr_mg_mm()},    {"sigma_mg_mm", m.sigma_mg_mm()},
            {"flagged", m.flagged()},      {"confidence", m.confidence()}};
}

json to_json(const msg::ResidualHealth& m) {
    json channels = json::array();
    for (const auto& c : m.channels()) {
        channels.push_back(
            {{"channel", str(c.channel())}, {"g", c.g()}, {"h", c.h()}, {"active", c.active()}});
    }
    return {{"vehicle", str(m.vehicle())}, {"t_us", m.t_us()}, {"channels", channels}};
}

json to_json(const msg::Heartbeat& m) {
    json vehicles = json::array();
    for (const auto& v : m.vehicles()) {
        vehicles.push_back(str(v));
    }
    return {{"service", str(m.service())},
            {"detector", str(m.detector())},
            {"count", m.count()},
            {"vehicles", vehicles}};
}

json to_json(const msg::OverrideCommand& m) {
    return {{"vehicle", str(m.vehicle())},
            {"seq", m.seq()},
            {"action", wire::name(m.action())},
            {"reason", str(m.reason())},
            {"phase", str(m.phase())},
            {"levelout", axes(m.levelout())},
            {"descent", axes(m.descent())},
            {"levelout_timeout_ms", m.levelout_timeout_ms()},
            {"descent_timeout_ms", m.descent_timeout_ms()},
            {"shadow", m.shadow()},
            {"t_us", m.t_us()},
            {"rule", str(m.rule())},
            {"detector", str(m.detector())},
            {"statistic", m.statistic()},
            {"threshold", m.threshold()},
            {"hover_thrust", m.hover_thrust()},
            {"hops", hops(m.hops())}};
}

json to_json(const msg::OverrideAck& m) {
    return {{"vehicle", str(m.vehicle())},
            {"seq", m.seq()},
            {"status", wire::name(m.status())},
            {"via", str(m.via())},
            {"supervisor_state", m.supervisor_state()},
            {"detail", str(m.detail())},
            {"hops", hops(m.hops())}};
}

json to_json(const msg::OperatorRequest& m) {
    return {{"vehicle", str(m.vehicle())},
            {"action", wire::name(m.action())},
            {"who", str(m.who())},
            {"source", str(m.source())},
            {"seq", m.seq()},
            {"requested_ns", m.requested_ns()}};
}

json to_json(const msg::FleetFault& m) {
    json covered = json::array();
    for (const auto& e : m.covered()) {
        covered.push_back({{"vehicle", str(e.vehicle())},
                           {"kind", str(e.kind())},
                           {"channel", str(e.channel())},
                           {"onset_ns", e.onset_ns()}});
    }
    return {{"kind", str(m.kind())}, {"subject", str(m.subject())},   {"source", str(m.source())},
            {"active", m.active()},  {"covered", std::move(covered)}, {"t_ns", m.t_ns()},
            {"seq", m.seq()}};
}

}  // namespace cfguard::svc
