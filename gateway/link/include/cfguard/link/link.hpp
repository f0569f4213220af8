// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::link {

/// A link URI as the official client writes them (reference §13-§14):
///   udp://HOST:PORT                          one CRTP packet per datagram
///   radio://DONGLE/CHANNEL/RATE/ADDRESS[?…]  Crazyradio PA / 2.0; DONGLE is an index (0..15) or
///                                            a serial number; a missing CHANNEL is 2, as in
///                                            cflib; options safelink=0|1, autoping=0|1,
///                                            ackfilter=0|1 (as crazyflie-link-cpp, which
///                                            cfclient writes) and rate_limit=N (cflib)
struct LinkUri {
    enum class Scheme { kUdp, kRadio };
    enum class DataRate { k250K, k1M, k2M };
    /// kAuto: the handshake is tried and the link falls back without it, as cflib does; kOn:
    /// a vehicle that does not answer it is an error; kOff: turned off on the vehicle too.
    enum class Safelink { kAuto, kOn, kOff };
    Scheme scheme = Scheme::kUdp;
    std::string host;        // udp
    std::uint16_t port = 0;  // udp
    int dongle = 0;          // radio: the index, when `serial` is empty
    std::string serial;      // radio: the dongle's USB serial number, upper case
    int channel = 80;        // radio, 0..125 (parse_uri: 2 when the URI has none)
    DataRate rate = DataRate::k2M;
    std::uint64_t address = 0xE7E7E7E7E7ull;  // radio, 40 bits
    Safelink safelink = Safelink::kAuto;
    bool autoping = true;           // null packets when there is nothing to send (always: the
                                    // Crazyflie answers only inside an ACK)
    bool ackfilter = true;          // empty ACKs are not delivered (never are)
    std::optional<int> rate_limit;  // packets/s on the air for this vehicle (cflib's rate_limit)
};

/// Parses a URI; on failure a sentence saying which part is wrong.
std::variant<LinkUri, std::string> parse_uri(std::string_view uri);

/// Counters every link keeps.
struct LinkStats {
    std::uint64_t sent = 0;
    std::uint64_t received = 0;
    std::uint64_t malformed = 0;  // datagrams that are no CRTP packet (empty or > 31 bytes)
    std::uint64_t send_errors = 0;
};

/// A bidirectional carrier of CRTP packets. send() never blocks for long; receive() waits at
/// most `timeout`. Implementations are safe to use from one sender and one receiver thread.
class Link {
public:
    virtual ~Link() = default;
    virtual bool send(const crtp::Packet& p) = 0;
    virtual std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) = 0;
    [[nodiscard]] virtual LinkStats stats() const = 0;
    /// 0..1 for a link that measures it (a radio's acks and retries); none for UDP.
    [[nodiscard]] virtual std::optional<double> quality() const { return std::nullopt; }
    /// The vehicle's uplink RSSI [dBm] where its radio reports one; none otherwise.
    [[nodiscard]] virtual std::optional<double> rssi_dbm() const { return std::nullopt; }
    /// What a radio link counts on the air (none for UDP).
    struct AirStats {
        std::uint64_t exchanges = 0;  // packets put on the air, null polls included
        std::uint64_t lost = 0;       // not acknowledged after the dongle's retries
        std::uint64_t retries = 0;    // the dongle's retransmissions
    };
    [[nodiscard]] virtual std::optional<AirStats> air_stats() const { return std::nullopt; }
};

/// Two ends of an in-memory link: what one sends the other receives, in order.
std::pair<std::unique_ptr<Link>, std::unique_ptr<Link>> make_memory_pair();

/// The client side of udp://HOST:PORT. On failure a sentence saying why.
std::variant<std::unique_ptr<Link>, std::string> open_udp(const std::string& host,
                                                          std::uint16_t port);

/// The vehicle side of a UDP link (the simulator's): bound to `port` on `bind_address` (0 picks
/// a free port), answering whichever client sent last.
class UdpServer : public Link {
public:
    static std::variant<std::unique_ptr<UdpServer>, std::string> bind(
        const std::string& bind_address, std::uint16_t port);
    [[nodiscard]] virtual std::uint16_t port() const = 0;
};

/// Opens a link by URI: udp:// directly, radio:// through the Crazyradio (crazyradio.hpp).
std::variant<std::unique_ptr<Link>, std::string> open_link(std::string_view uri);

}  // namespace cfguard::gateway::link
