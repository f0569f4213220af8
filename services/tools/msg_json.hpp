// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <nlohmann/json.hpp>

#include "cfguard/dds/dds.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {

/// Every wire type as the JSON object `cfguard echo` prints: field names as in the IDL, enums
/// as lower-case names without their prefix, fixed strings as strings.
nlohmann::json to_json(const msg::State& m);
nlohmann::json to_json(const msg::InnovationBatch& m);
nlohmann::json to_json(const msg::ImuBatch& m);
nlohmann::json to_json(const msg::Decks& m);
nlohmann::json to_json(const msg::NamedValues& m);
nlohmann::json to_json(const msg::LinkStatus& m);
nlohmann::json to_json(const msg::Capability& m);
nlohmann::json to_json(const msg::FaultEvent& m);
nlohmann::json to_json(const msg::UnbalanceHealth& m);
nlohmann::json to_json(const msg::ResidualHealth& m);
nlohmann::json to_json(const msg::Heartbeat& m);
nlohmann::json to_json(const msg::OverrideCommand& m);
nlohmann::json to_json(const msg::OverrideAck& m);
nlohmann::json to_json(const msg::OperatorRequest& m);
nlohmann::json to_json(const msg::FleetFault& m);

/// A document as the tools print it: bytes that are not UTF-8 (a string from another
/// participant, a damaged recording) replaced by U+FFFD, never an exception.
inline std::string json_text(const nlohmann::json& j, int indent = -1) {
    return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace cfguard::svc
