// SPDX-License-Identifier: Apache-2.0
// The Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1), server side, as far as
// cfguard needs it: server info, one JSON-encoded channel per topic with its JSON Schema, the
// client's subscribe and unsubscribe, and the binary message-data frame. No sockets here
// (web_server.cpp has them).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace cfguard::dash::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

struct Channel {
    std::uint32_t id;
    const char* topic;        // the DDS topic, as dds::topic names it
    const char* schema_name;  // the IDL type
};
/// Fault events, overrides, acks, unbalance health, state and link: one channel each.
const std::vector<Channel>& channels();
/// A channel's JSON Schema (draft 2020-12) for the JSON the dashboard sends on it.
std::string schema(const Channel& c);

/// The texts a new client is sent first.
std::string server_info(const std::string& name, const std::string& session_id);
std::string advertise();
std::string status(int level, const std::string& message);  // 0 info, 1 warning, 2 error
/// A message-data frame: opcode 0x01, subscription id (u32 LE), receive time (u64 LE, ns),
/// the payload.
std::string message_data(std::uint32_t subscription, std::uint64_t receive_ns,
                         std::string_view payload);

/// One client's subscriptions.
class Subscriptions {
public:
    /// A text message from the client (subscribe, unsubscribe); the status text to answer with
    /// when it is not understood or names what does not exist, else empty. Never throws.
    std::string on_text(std::string_view text);
    /// The client's subscriptions to a topic (none when it has none).
    [[nodiscard]] std::vector<std::uint32_t> of(std::string_view topic) const;
    [[nodiscard]] std::size_t size() const { return channel_of_.size(); }

private:
    std::map<std::uint32_t, std::uint32_t> channel_of_;  // subscription → channel
};

}  // namespace cfguard::dash::foxglove
