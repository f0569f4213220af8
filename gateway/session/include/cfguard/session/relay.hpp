// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/packet.hpp"
#include "cfguard/session/session.hpp"

namespace cfguard::gateway::session {

/// What becomes of a packet a client sends through the relay (docs/protocol.md, "The relay").
enum class Uplink : std::uint8_t {
    kForward,     // to the vehicle as it is
    kEcho,        // link echo: to the vehicle, its echo back to the client
    kNull,        // a null packet (cflib's scan probe): answered by the relay
    kLogToc,      // log TOC: answered from the gateway's TOC, the radio carries nothing
    kParamToc,    // param TOC: likewise
    kLogControl,  // log block commands: block ids remapped, starts held to the radio budget
    kCommand,     // setpoints and high-level commands: held back while an override runs
    kEmergency,   // emergency stops: always to the vehicle, override or not
    kRefused,     // what only the gateway may send (cfguard's own app messages, log data)
};
inline constexpr std::array<std::string_view, 9> kUplinkNames{"forward", "echo",      "null",
                                                              "log_toc", "param_toc", "log_control",
                                                              "command", "emergency", "refused"};

/// One row of the uplink table: port, channel (kAny) and first payload byte (kAny).
struct UplinkRule {
    static constexpr int kAny = -1;
    crtp::Port port;
    int channel;
    int command;
    Uplink route;
};

/// First match wins; the last row takes everything else (reference §1.2 for the ports).
inline constexpr std::array<UplinkRule, 17> kUplinkRules{{
    {crtp::Port::kLink, 0, UplinkRule::kAny, Uplink::kEcho},
    {crtp::Port::kLink, 3, UplinkRule::kAny, Uplink::kNull},
    {crtp::Port::kLog, 0, UplinkRule::kAny, Uplink::kLogToc},
    {crtp::Port::kLog, 1, UplinkRule::kAny, Uplink::kLogControl},
    {crtp::Port::kLog, 2, UplinkRule::kAny, Uplink::kRefused},
    {crtp::Port::kParam, 0, UplinkRule::kAny, Uplink::kParamToc},
    {crtp::Port::kCommander, UplinkRule::kAny, UplinkRule::kAny, Uplink::kCommand},
    {crtp::Port::kGenericSetpoint, UplinkRule::kAny, UplinkRule::kAny, Uplink::kCommand},
    {crtp::Port::kHighLevel, UplinkRule::kAny, UplinkRule::kAny, Uplink::kCommand},
    // Localization: positions flow on; its emergency stops (generic types 3 and 4) pass.
    {crtp::Port::kLocalization, 1, 3, Uplink::kEmergency},
    {crtp::Port::kLocalization, 1, 4, Uplink::kEmergency},
    // Supervisor commands (protocol 12): emergency stops pass, arm and recover wait.
    {crtp::Port::kSupervisor, 1, 3, Uplink::kEmergency},
    {crtp::Port::kSupervisor, 1, 4, Uplink::kEmergency},
    {crtp::Port::kSupervisor, 1, UplinkRule::kAny, Uplink::kCommand},
    // cfguard's own messages carry 0xC0 | version in their first byte (crtp/app.hpp).
    {crtp::Port::kPlatform, crtp::kAppChannel, crtp::kAppMagic | crtp::kAppVersion,
     Uplink::kRefused},
    {crtp::Port::kPlatform, UplinkRule::kAny, UplinkRule::kAny, Uplink::kForward},
    {crtp::Port::kConsole, UplinkRule::kAny, UplinkRule::kAny, Uplink::kForward},
}};

/// The route of a client's packet; ports the table does not name are forwarded.
constexpr Uplink uplink_route(std::uint8_t port, std::uint8_t channel,
                              std::optional<std::uint8_t> first) {
    for (const auto& r : kUplinkRules) {
        if (static_cast<std::uint8_t>(r.port) == port &&
            (r.channel == UplinkRule::kAny || r.channel == channel) &&
            (r.command == UplinkRule::kAny || (first && r.command == *first))) {
            return r.route;
        }
    }
    return Uplink::kForward;
}
static_assert(uplink_route(6, 1, 3) == Uplink::kEmergency, "a localization e-stop passes");
static_assert(uplink_route(6, 0, std::nullopt) == Uplink::kForward, "positions flow");
static_assert(uplink_route(9, 1, 1) == Uplink::kCommand, "arming waits out an override");
static_assert(uplink_route(8, 0, 7) == Uplink::kCommand, "a take-off waits out an override");
static_assert(uplink_route(2, 1, 0) == Uplink::kForward, "param reads go to the vehicle");
static_assert(uplink_route(4, 1, 0) == Uplink::kForward, "memory reads go to the vehicle");

/// What the relay serves while the vehicle is connected.
struct RelayVehicle {
    Toc log_toc;
    Toc param_toc;
    std::vector<std::uint8_t> gateway_blocks;  // the gateway's own log block ids
    double gateway_pps = 0.0;                  // what they cost the link [packets/s]
    double budget_pps = 1000.0;                // the link's budget, shared with the client
};

struct RelayStats {
    std::uint64_t from_client = 0;
    std::uint64_t to_vehicle = 0;
    std::uint64_t to_client = 0;
    std::uint64_t answered = 0;          // by the relay itself: TOC, log reset, refusals
    std::uint64_t held = 0;              // setpoints and commands held back by an override
    std::uint64_t refused_blocks = 0;    // starts over the budget, creates with no id left
    std::uint64_t refused = 0;           // packets only the gateway may send
    std::uint64_t not_connected = 0;     // client packets while the vehicle was away
    std::uint64_t blocks_recreated = 0;  // client blocks set up again after a reconnect
};

/// The CRTP relay of one vehicle (docs/protocol.md): a client that connects to the gateway as
/// to a Crazyflie (cflib's udp:// driver) shares the vehicle with the gateway's own session.
/// TOCs are served from the gateway's copy; the client's log blocks get vehicle ids the
/// gateway does not use (and back), cost the same radio budget and are refused with ENOMEM
/// beyond it; while an override runs, the client's setpoints and commands are held back and
/// its emergency stops pass. Pure: no sockets, no clock of its own, one thread.
class Relay {
public:
    using Clock = std::chrono::steady_clock;
    struct Out {
        std::vector<crtp::Packet> to_vehicle;
        std::vector<crtp::Packet> to_client;
    };
    /// A client counts as attached this long after its last packet (cflib echoes at 10 Hz).
    static constexpr std::chrono::milliseconds kAttachedFor{2000};

    explicit Relay(std::string vehicle) : vehicle_(std::move(vehicle)) {}

    /// The vehicle (re)connected. The client's blocks of an earlier connection are set up
    /// again when the log TOC is the same one (out.to_vehicle), else dropped and the client
    /// told on its console.
    void attach(RelayVehicle v, Out& out);
    /// The link is lost: client packets are dropped (counted) until attach().
    void detach() { vehicle_attached_ = false; }
    [[nodiscard]] bool vehicle_attached() const { return vehicle_attached_; }

    void from_client(const crtp::Packet& p, Clock::time_point now, Out& out);
    /// A packet from the vehicle, before the gateway's session reads it: true when it is the
    /// client's (its log blocks' data and replies, its echoes), then in out.to_client.
    bool claim(const crtp::Packet& p, Out& out);
    /// A packet from the vehicle the gateway had no use for (console, param and memory
    /// replies, ...): to the client while one is attached.
    void forward(const crtp::Packet& p, Clock::time_point now, Out& out);

    /// An override runs: the client's commands are held back, and it is told once.
    void hold(std::string_view why, Out& out);
    /// The override ended: the client's next command goes through (held ones are gone).
    void release(Out& out);
    [[nodiscard]] bool holding() const { return holding_; }

    [[nodiscard]] bool client_attached(Clock::time_point now) const {
        return last_client_ && now - *last_client_ < kAttachedFor;
    }
    [[nodiscard]] std::size_t client_blocks() const { return blocks_.size(); }
    /// Packets per second the client's started blocks cost.
    [[nodiscard]] double client_pps() const;
    [[nodiscard]] const RelayStats& stats() const { return stats_; }

private:
    struct Block {
        std::uint8_t vehicle_id = 0;
        std::vector<crtp::Packet> setup;  // create and appends as sent, vehicle id in byte 1
        std::optional<crtp::Packet> start;
        double pps = 0.0;
        int replies_to_swallow = 0;  // the set-up sent again after a reconnect
    };

    void log_control(const crtp::Packet& p, Out& out);
    void answer(Out& out, const crtp::Packet& p);
    void to_vehicle(Out& out, const crtp::Packet& p);
    void tell(Out& out, std::string_view text);
    [[nodiscard]] std::optional<std::uint8_t> free_vehicle_id() const;
    std::map<std::uint8_t, Block>::iterator by_vehicle_id(std::uint8_t id);

    std::string vehicle_;
    bool vehicle_attached_ = false;
    RelayVehicle v_;
    std::optional<std::uint32_t> log_crc_;  // of the TOC the blocks were made against
    std::map<std::uint8_t, Block> blocks_;  // by the client's id
    std::set<std::uint8_t> deleting_;       // vehicle ids a client reset deleted, until acked
    std::vector<std::vector<std::uint8_t>> echoes_;  // the client's echo payloads in flight
    std::optional<Clock::time_point> last_client_;
    bool holding_ = false;
    RelayStats stats_;
};

}  // namespace cfguard::gateway::session
