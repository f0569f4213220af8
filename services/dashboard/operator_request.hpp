// SPDX-License-Identifier: Apache-2.0
#pragma once

// What the page posts to /api/operator, read strictly: {"action": "land" | "stop" | "release",
// "vehicle": NAME or "*" (every vehicle the dashboard knows: "land all"), "who": NAME (optional),
// "confirm": true}. The page asks its operator before it sets confirm.

#include <string>
#include <variant>
#include <vector>

#include "cfguard/dds/dds.hpp"
#include "web_server.hpp"

namespace cfguard::dash {

struct OperatorOrder {
    msg::OperatorAction action = msg::OPERATOR_LAND;
    std::vector<std::string> vehicles;
    std::string who = "operator";
};

/// The order, or the HTTP answer that refuses it: 400 for a body that is not such an object,
/// 428 without "confirm": true, 404 for a vehicle the dashboard has not heard of.
std::variant<OperatorOrder, Reply> read_operator_request(const std::string& body,
                                                         const std::vector<std::string>& known);

/// The requests of an order, one per vehicle, numbered from `first_seq`.
std::vector<msg::OperatorRequest> requests_of(const OperatorOrder& order, const std::string& source,
                                              std::uint64_t first_seq, std::uint64_t now_ns);

}  // namespace cfguard::dash
