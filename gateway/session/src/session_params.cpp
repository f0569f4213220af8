// SPDX-License-Identifier: Apache-2.0
// Params by name (reference §4): read, and written with the vehicle's acknowledgement.
#include "cfguard/session/session.hpp"

#include "session_internal.hpp"

namespace cfguard::gateway::session {

using namespace detail;

std::variant<double, std::string> Session::read_param(std::string_view full_name) {
    const TocEntry* e = param_toc_.find(full_name);
    if (e == nullptr) {
        return "no param " + std::string(full_name);
    }
    const std::uint16_t id = e->id;
    const auto reply = request(crtp::param_read_request(id), [id](const Packet& p) {
        const auto b = p.payload();
        return on(p, Port::kParam, 1) && b.size() >= 2 && (b[0] | (b[1] << 8)) == id;
    });
    if (!reply) {
        return "no reply reading " + std::string(full_name);
    }
    const auto v = crtp::decode_param_read(*reply, crtp::ParamType{e->type});
    if (const auto* err = std::get_if<crtp::Error>(&v)) {
        count_error(*err);
        return "malformed reply reading " + std::string(full_name) + ": " + error_name(*err);
    }
    const auto& pv = std::get<crtp::ParamValue>(v);
    if (pv.status != 0 || !pv.value) {
        return "the vehicle refused to read " + std::string(full_name) + " (errno " +
               std::to_string(pv.status) + ")";
    }
    return *pv.value;
}

std::variant<double, std::string> Session::write_param(std::string_view full_name, double value) {
    const TocEntry* e = param_toc_.find(full_name);
    if (e == nullptr) {
        return "no param " + std::string(full_name);
    }
    const crtp::ParamType type{e->type};
    if (type.read_only()) {
        return std::string(full_name) + " is read-only";
    }
    const auto req = crtp::param_write_request(e->id, type, value);
    if (std::holds_alternative<crtp::Error>(req)) {
        return "value out of range for " + std::string(full_name);
    }
    const std::uint16_t id = e->id;
    const auto reply = request(std::get<Packet>(req), [id](const Packet& p) {
        const auto b = p.payload();
        return on(p, Port::kParam, 2) && b.size() >= 2 && (b[0] | (b[1] << 8)) == id;
    });
    if (!reply) {
        return "no reply writing " + std::string(full_name);
    }
    const auto v = crtp::decode_param_write_ack(*reply, type);
    if (const auto* err = std::get_if<crtp::Error>(&v)) {
        count_error(*err);
        return "malformed ack writing " + std::string(full_name) + ": " + error_name(*err);
    }
    const auto& pv = std::get<crtp::ParamValue>(v);
    if (pv.status != 0 || !pv.value) {
        return "the vehicle refused to write " + std::string(full_name);
    }
    return *pv.value;
}

}  // namespace cfguard::gateway::session
