// SPDX-License-Identifier: Apache-2.0
#include "foxglove.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <optional>

#include "cfguard/core/plan.hpp"
#include "cfguard/dds/dds.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::dash::foxglove {

using nlohmann::json;

namespace {

// JSON Schema pieces. A float the wire carries may be NaN or infinite, which JSON writes as
// null: numbers allow null.
json text() { return {{"type", "string"}}; }
json number() { return {{"type", json::array({"number", "null"})}}; }
json integer() { return {{"type", "integer"}}; }
json boolean() { return {{"type", "boolean"}}; }
json numbers(std::optional<std::size_t> n = std::nullopt) {
    json a = {{"type", "array"}, {"items", number()}};
    if (n) {
        a["minItems"] = *n;
        a["maxItems"] = *n;
    }
    return a;
}
/// The names of an IDL enum's codes first..last, as the tools print them (wire::name).
template <class Enum>
json names(Enum first, Enum last) {
    json e = json::array();
    for (auto code = static_cast<int>(first); code <= static_cast<int>(last); ++code) {
        e.push_back(wire::name(static_cast<Enum>(code)));
    }
    return {{"type", "string"}, {"enum", e}};
}
json object(json properties) {
    json required = json::array();
    for (const auto& [key, value] : properties.items()) {
        required.push_back(key);
    }
    return {{"type", "object"},
            {"properties", std::move(properties)},
            {"required", std::move(required)},
            {"additionalProperties", false}};
}
json hops() {
    return object({{"telemetry_received_ns", integer()},
                   {"telemetry_published_ns", integer()},
                   {"detected_ns", integer()},
                   {"arbitrated_ns", integer()},
                   {"override_sent_ns", integer()},
                   {"acked_ns", integer()}});
}
json axes() {
    json names_of_axes = json::array();
    for (const auto a : core::kAxisNames) {
        names_of_axes.push_back(a);
    }
    return {{"type", "object"},
            {"propertyNames", {{"enum", names_of_axes}}},
            {"additionalProperties", object({{"mode", text()}, {"value", number()}})}};
}

json body(std::string_view topic) {
    if (topic == dds::topic::kFault) {
        return object({{"vehicle", text()},
                       {"kind", text()},
                       {"detector", text()},
                       {"channel", text()},
                       {"source", text()},
                       {"active", boolean()},
                       {"statistic", number()},
                       {"threshold", number()},
                       {"arl0_s", number()},
                       {"t_us", integer()},
                       {"seq", integer()},
                       {"hops", hops()}});
    }
    if (topic == dds::topic::kOverride) {
        return object({{"vehicle", text()},
                       {"seq", integer()},
                       {"action", names(msg::ACTION_NONE, msg::ACTION_FREEFALL)},
                       {"reason", text()},
                       {"phase", text()},
                       {"levelout", axes()},
                       {"descent", axes()},
                       {"levelout_timeout_ms", integer()},
                       {"descent_timeout_ms", integer()},
                       {"shadow", boolean()},
                       {"t_us", integer()},
                       {"rule", text()},
                       {"detector", text()},
                       {"statistic", number()},
                       {"threshold", number()},
                       {"hover_thrust", number()},
                       {"hops", hops()}});
    }
    if (topic == dds::topic::kAck) {
        return object({{"vehicle", text()},
                       {"seq", integer()},
                       {"status", names(msg::ACK_DELIVERED, msg::ACK_FAILED)},
                       {"via", text()},
                       {"supervisor_state", integer()},
                       {"detail", text()},
                       {"hops", hops()}});
    }
    if (topic == dds::topic::kUnbalance) {
        return object({{"vehicle", text()},
                       {"t_us", integer()},
                       {"mr_mg_mm", numbers()},
                       {"sigma_mg_mm", numbers()},
                       {"flagged", integer()},
                       {"confidence", number()}});
    }
    if (topic == dds::topic::kState) {
        return object({{"vehicle", text()},
                       {"t_us", integer()},
                       {"pos_m", numbers(3)},
                       {"vel_mps", numbers(3)},
                       {"rpy_deg", numbers(3)},
                       {"vbat_v", number()},
                       {"flying", boolean()},
                       {"tumbled", boolean()},
                       {"supervisor_bits", integer()},
                       {"phase", text()},
                       {"received_ns", integer()}});
    }
    return object({{"vehicle", text()},
                   {"uri", text()},
                   {"connected", boolean()},
                   {"extension", integer()},
                   {"quality", number()},
                   {"reconnects", integer()},
                   {"gaps", integer()},
                   {"implausible", integer()},
                   {"client_attached", boolean()}});
}

void put_le(std::string& out, std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) {
        out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
    }
}

}  // namespace

const std::vector<Channel>& channels() {
    static const std::vector<Channel> kChannels = {
        {1, dds::topic::kFault, "cfguard.msg.FaultEvent"},
        {2, dds::topic::kOverride, "cfguard.msg.OverrideCommand"},
        {3, dds::topic::kAck, "cfguard.msg.OverrideAck"},
        {4, dds::topic::kUnbalance, "cfguard.msg.UnbalanceHealth"},
        {5, dds::topic::kState, "cfguard.msg.State"},
        {6, dds::topic::kLink, "cfguard.msg.LinkStatus"},
    };
    return kChannels;
}

std::string schema(const Channel& c) {
    json s = body(c.topic);
    s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
    s["title"] = c.schema_name;
    return s.dump();
}

std::string server_info(const std::string& name, const std::string& session_id) {
    return json{{"op", "serverInfo"},
                {"name", name},
                {"capabilities", json::array()},
                {"metadata", {{"dds_topics", "cfguard/*"}}},
                {"sessionId", session_id}}
        .dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string advertise() {
    json list = json::array();
    for (const auto& c : channels()) {
        list.push_back({{"id", c.id},
                        {"topic", c.topic},
                        {"encoding", "json"},
                        {"schemaName", c.schema_name},
                        {"schema", schema(c)},
                        {"schemaEncoding", "jsonschema"}});
    }
    return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string status(int level, const std::string& message) {
    return json{{"op", "status"}, {"level", level}, {"message", message}}.dump(
        -1, ' ', false, json::error_handler_t::replace);
}

std::string message_data(std::uint32_t subscription, std::uint64_t receive_ns,
                         std::string_view payload) {
    std::string out;
    out.reserve(13 + payload.size());
    out.push_back(static_cast<char>(0x01));
    put_le(out, subscription, 4);
    put_le(out, receive_ns, 8);
    out.append(payload);
    return out;
}

std::string Subscriptions::on_text(std::string_view text) {
    const json m = json::parse(text, nullptr, false);
    if (m.is_discarded() || !m.is_object() || !m.contains("op") || !m["op"].is_string()) {
        return status(2, "not a JSON object with an \"op\"");
    }
    const std::string op = m["op"].get<std::string>();
    const auto ids = [&](const char* key) -> const json* {
        const auto it = m.find(key);
        return it != m.end() && it->is_array() ? &*it : nullptr;
    };
    if (op == "subscribe") {
        const json* subs = ids("subscriptions");
        if (subs == nullptr) {
            return status(2, "subscribe: no \"subscriptions\" array");
        }
        std::string refused;
        for (const auto& s : *subs) {
            if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
                !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
                refused += " (a subscription without unsigned id and channelId)";
                continue;
            }
            const auto id = s["id"].get<std::uint32_t>();
            const auto channel = s["channelId"].get<std::uint32_t>();
            const auto& all = channels();
            if (std::none_of(all.begin(), all.end(),
                             [&](const Channel& c) { return c.id == channel; })) {
                refused += " (no channel " + std::to_string(channel) + ")";
            } else if (!channel_of_.emplace(id, channel).second) {
                refused += " (subscription " + std::to_string(id) + " already in use)";
            }
        }
        return refused.empty() ? "" : status(1, "subscribe: ignored" + refused);
    }
    if (op == "unsubscribe") {
        const json* subs = ids("subscriptionIds");
        if (subs == nullptr) {
            return status(2, "unsubscribe: no \"subscriptionIds\" array");
        }
        for (const auto& id : *subs) {
            if (id.is_number_unsigned()) {
                channel_of_.erase(id.get<std::uint32_t>());
            }
        }
        return "";
    }
    return status(1, "\"" + op + "\" is not supported by this server");
}

std::vector<std::uint32_t> Subscriptions::of(std::string_view topic) const {
    std::vector<std::uint32_t> out;
    for (const auto& [sub, channel] : channel_of_) {
        for (const auto& c : channels()) {
            if (c.id == channel && topic == c.topic) {
                out.push_back(sub);
            }
        }
    }
    return out;
}

}  // namespace cfguard::dash::foxglove
