// SPDX-License-Identifier: Apache-2.0
#include "operator_request.hpp"

#include <algorithm>
#include <array>
#include <nlohmann/json.hpp>

#include "cfguard/core/json_reader.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::dash {

namespace {

constexpr std::array<std::string_view, 3> kActions{"land", "stop", "release"};
constexpr std::size_t kWhoBound = 31;  // OperatorRequest.who

Reply refuse(int status, const std::string& text) { return {status, error_body(text)}; }

}  // namespace

std::variant<OperatorOrder, Reply> read_operator_request(const std::string& body,
                                                         const std::vector<std::string>& known) {
    core::ConfigError syntax;
    const auto doc = core::JsonReader::parse(body, syntax);
    if (!doc) {
        return refuse(400, syntax.reason);
    }
    core::JsonReader r;
    std::string action;
    std::string vehicle;
    OperatorOrder order;
    bool confirm = false;
    if (r.object(*doc, "", {"action", "vehicle", "who", "confirm"})) {
        r.one_of(*doc, "", "action", action, kActions) &&
            r.name(*doc, "", "vehicle", vehicle, true) &&
            r.name(*doc, "", "who", order.who, false) && r.boolean(*doc, "", "confirm", confirm);
    }
    if (r.ok() && action.empty()) {
        r.fail("/action", "missing required key \"action\"");
    }
    if (!r.ok()) {
        return refuse(400, r.error().pointer + ": " + r.error().reason);
    }
    if (order.who.size() > kWhoBound) {
        return refuse(400, "/who: at most " + std::to_string(kWhoBound) + " characters");
    }
    if (!confirm) {
        return refuse(428, "/confirm: must be true: the operator confirms the request");
    }
    order.action = *wire::operator_action(action);
    if (vehicle == "*") {
        order.vehicles = known;
        if (order.vehicles.empty()) {
            return refuse(404, "/vehicle: no vehicle heard of yet");
        }
    } else if (std::find(known.begin(), known.end(), vehicle) == known.end()) {
        return refuse(404, "/vehicle: no vehicle '" + vehicle + "' heard of");
    } else {
        order.vehicles = {vehicle};
    }
    return order;
}

std::vector<msg::OperatorRequest> requests_of(const OperatorOrder& order, const std::string& source,
                                              std::uint64_t first_seq, std::uint64_t now_ns) {
    std::vector<msg::OperatorRequest> out;
    for (const auto& vehicle : order.vehicles) {
        msg::OperatorRequest r;
        wire::put(r.vehicle(), vehicle);
        r.action(order.action);
        wire::put(r.who(), order.who);
        wire::put(r.source(), source);
        r.seq(first_seq++);
        r.requested_ns(now_ns);
        out.push_back(std::move(r));
    }
    return out;
}

}  // namespace cfguard::dash
