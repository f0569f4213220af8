// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/link/link.hpp"
#include "cfguard/session/clock.hpp"
#include "cfguard/session/request_timer.hpp"

namespace cfguard::gateway::session {

/// One entry of a log or param TOC as the vehicle describes it.
struct TocEntry {
    std::uint16_t id = 0;
    std::uint8_t type = 0;  // log type code or param type byte
    std::string group;
    std::string name;
    [[nodiscard]] std::string full_name() const { return group + "." + name; }
};

struct Toc {
    std::uint32_t crc = 0;
    std::vector<TocEntry> entries;
    /// The log TOC's limits as its info reply gives them (blocks, operations); 0 for params.
    std::uint8_t max_blocks = 0;
    std::uint8_t max_ops = 0;
    [[nodiscard]] const TocEntry* find(std::string_view full_name) const;
};

/// TOCs on disk by CRC, like cflib's rw_cache: DIR/log-<crc>.json and DIR/param-<crc>.json.
/// A damaged or foreign file is ignored (and then overwritten), never trusted.
class TocCache {
public:
    explicit TocCache(std::filesystem::path dir) : dir_(std::move(dir)) {}
    [[nodiscard]] std::optional<Toc> load(std::string_view kind, std::uint32_t crc) const;
    /// False (with the reason in `error`) when the file cannot be written.
    bool store(std::string_view kind, const Toc& toc, std::string* error = nullptr) const;
    [[nodiscard]] std::filesystem::path path(std::string_view kind, std::uint32_t crc) const;

private:
    std::filesystem::path dir_;
};

/// A log block a client asks for: variables by "group.name" and a period.
struct LogBlockSpec {
    std::string name;
    std::vector<std::string> variables;
    std::uint32_t period_ms = 100;
    /// How to send each variable; empty = the TOC's own type for every one.
    std::vector<crtp::LogType> fetch_as;
};

/// One decoded log packet.
struct LogSample {
    std::uint8_t block_id;
    const std::string* block;                   // its spec's name
    const std::vector<std::string>* variables;  // its variables, in value order
    std::uint32_t vehicle_ms;                   // 24-bit tick, wraps at 2^24 ms
    std::vector<double> values;
};

/// One base station as the vehicle holds it in its Lighthouse memory (crtp::kMemTypeLighthouse):
/// its geometry, and its calibration where the vehicle has a valid one.
struct LighthouseStation {
    int id = 0;
    crtp::LighthouseGeometry geometry;
    std::optional<crtp::LighthouseCalibration> calibration;
};

struct VehicleInfo {
    int protocol_version = -1;
    std::string firmware;
    std::string device;
    /// The cfguard supervisor extension's version (param `cfguard.ext`), 0 without it.
    int extension = 0;
    /// The decks found at boot: the `deck.bc*` params that read non-zero, by name (`bcFlow2`).
    std::vector<std::string> decks;
    /// The one-wire deck memories read over the memory port at connect (what the firmware
    /// enumerated at boot).
    std::vector<crtp::DeckMemory> deck_memories;
    /// The base stations with a valid geometry in the vehicle's Lighthouse memory, read at
    /// connect (none without a Lighthouse deck: the firmware registers the memory with it).
    std::vector<LighthouseStation> lighthouse;
    /// A sentence per memory (or base station) that could not be read or decoded.
    std::vector<std::string> memory_errors;
    /// A Lighthouse deck, by its param or its memory (vid 0xBC, pid 0x10).
    [[nodiscard]] bool has_lighthouse_deck() const;
    /// "Lighthouse4, Flow2": the deck params' names, or where the firmware has no deck
    /// params, the memories' board names (without their "bc"); empty for none.
    [[nodiscard]] std::string deck_names() const;
    /// The decks found at boot: the firmware's own enumeration (its memories) where it lets us
    /// read it, else its deck params.
    [[nodiscard]] std::size_t deck_count() const {
        return deck_memories.empty() ? decks.size() : deck_memories.size();
    }
};

struct SessionOptions {
    /// A request is waited for attempts x request_timeout in all (1 s), as the official client
    /// waits; within it, it is sent again after RequestTimer's wait: request_timeout until the
    /// link's round trip is measured, then a few round trips, doubling at each timeout.
    std::chrono::milliseconds request_timeout{200};
    int attempts = 5;
    /// No packet from the vehicle for this long: the link is lost (pings run every 100 ms).
    std::chrono::milliseconds link_timeout{500};
    std::chrono::milliseconds ping_interval{100};
    /// No sample of any block for this long (at least three periods of the fastest block)
    /// while packets still arrive: the vehicle dropped its blocks. The firmware deletes them
    /// all once it heard nothing for 1 s (reference §1.4), which a host that stalled for longer
    /// has caused without ever seeing the link silent. Longer than link_timeout: a vehicle
    /// whose log timers lag (a starved SITL) costs a reconnect.
    std::chrono::milliseconds log_timeout{1000};
    /// TOC cache directory; none = always download.
    std::optional<std::filesystem::path> toc_cache;
    /// Packets per second the radio carries from this vehicle; add_block warns beyond it.
    double downlink_budget_pps = 1000.0;
};

/// Why a session's link is lost.
enum class LinkLoss {
    kNone,
    kSilent,      // nothing from the vehicle for link_timeout
    kLogStopped,  // the vehicle answers, but its blocks stopped (log_timeout)
};

struct SessionStats {
    std::uint64_t log_samples = 0;
    std::uint64_t innovation_batches = 0;
    std::uint64_t acks = 0;
    std::uint64_t unexpected = 0;  // well-formed packets nobody asked for
    std::uint64_t malformed = 0;   // packets that failed to decode (by the codec's error)
    std::uint64_t resent = 0;      // requests sent again after a timeout
    std::uint64_t unanswered = 0;  // requests that got no reply to any of their attempts
    std::uint64_t toc_cache_hits = 0;
    std::uint64_t toc_changed = 0;  // a TOC whose CRC or size changed during its download
    std::uint64_t log_gaps = 0;     // a block's sample came later than 1.5 periods after the last
};

/// The gateway's conversation with one vehicle over a link, as the official client holds it
/// (reference §2): connect (link source, protocol version, firmware, log reset, log TOC, memory
/// count, param TOC), params by name, log blocks, the extension's innovation stream and
/// overrides, keep-alive pings and link-loss detection. One thread drives it; every call that
/// waits keeps dispatching what arrives meanwhile (log data, acks) to the handlers.
class Session {
public:
    /// `clock`: what its timeouts and pings are measured by (it must outlive the session).
    Session(std::unique_ptr<link::Link> link, SessionOptions options = {},
            const Clock& clock = machine_clock());

    /// The connection sequence. Nullopt on success, else a sentence saying which step failed.
    std::optional<std::string> connect();
    /// connect() again and recreate the blocks and subscriptions the session had.
    std::optional<std::string> reconnect();

    [[nodiscard]] const VehicleInfo& info() const { return info_; }
    [[nodiscard]] const Toc& log_toc() const { return log_toc_; }
    [[nodiscard]] const Toc& param_toc() const { return param_toc_; }

    std::variant<double, std::string> read_param(std::string_view full_name);
    /// The vehicle's acknowledged value. Read-only params are refused here, as cflib does.
    std::variant<double, std::string> write_param(std::string_view full_name, double value);

    /// Creates and starts a block; its id, or a sentence (unknown variable, too big, refused).
    std::variant<std::uint8_t, std::string> add_block(const LogBlockSpec& spec);
    std::optional<std::string> stop_block(std::uint8_t id);
    /// Packets per second the started blocks cost.
    [[nodiscard]] double log_load_pps() const;
    /// What the vehicle sends: the blocks and the innovation stream [packets/s].
    [[nodiscard]] double downlink_pps() const;
    /// The innovation stream: 50 Lighthouse results/s of up to 9 updates, 5 per packet.
    static constexpr double kInnovationStreamPps = 90.0;
    /// The ids of the blocks this session made.
    [[nodiscard]] std::vector<std::uint8_t> block_ids() const;
    [[nodiscard]] const SessionOptions& options() const { return options_; }
    /// A sentence when the blocks (plus the innovation stream) exceed the link budget.
    [[nodiscard]] std::optional<std::string> budget_warning() const;

    /// Starts the extension's innovation stream; a sentence when the vehicle lacks it.
    std::optional<std::string> subscribe_innovations();
    /// Sends an override on the app channel (its ack arrives through on_ack).
    std::optional<std::string> send_override(const crtp::Override& o);
    /// Sends any packet (setpoints, supervisor commands).
    bool send(const crtp::Packet& p);

    /// Receives and dispatches for up to `timeout`, pinging as cflib does. False once the link
    /// is lost: nothing arrived for link_timeout, or no block's sample for log_timeout.
    bool poll(std::chrono::milliseconds timeout);
    /// Dispatches what has already arrived (at most `max_packets`) without waiting, pinging as
    /// poll() does: the paced loop of a gateway that serves many vehicles wakes once per tick
    /// instead of once per packet. False once the link is lost.
    bool drain(std::size_t max_packets = 1024);
    [[nodiscard]] bool link_lost() const { return loss_ != LinkLoss::kNone; }
    [[nodiscard]] LinkLoss loss() const { return loss_; }
    /// The log_timeout this session's blocks are held to.
    [[nodiscard]] std::chrono::milliseconds log_limit() const;

    /// Sees every packet first (the relay's client's blocks and echoes): true = taken.
    std::function<bool(const crtp::Packet&)> intercept;
    std::function<void(const LogSample&)> on_log;
    std::function<void(const crtp::InnovationBatch&)> on_innovations;
    std::function<void(const crtp::OverrideAck&)> on_ack;
    /// Everything else that arrives (console text, supervisor replies nobody waited for).
    std::function<void(const crtp::Packet&)> on_other;

    [[nodiscard]] const SessionStats& stats() const { return stats_; }
    [[nodiscard]] link::LinkStats link_stats() const { return link_->stats(); }
    [[nodiscard]] std::optional<double> link_quality() const { return link_->quality(); }
    [[nodiscard]] std::optional<double> link_rssi_dbm() const { return link_->rssi_dbm(); }
    [[nodiscard]] std::optional<link::Link::AirStats> link_air_stats() const {
        return link_->air_stats();
    }

private:
    struct Block {
        LogBlockSpec spec;
        std::vector<crtp::LogType> layout;
        std::optional<std::uint32_t> last_ms;
    };
    using Match = std::function<bool(const crtp::Packet&)>;

    /// Sends `req` and waits for the first packet `match` accepts, resending on timeout.
    std::optional<crtp::Packet> request(const crtp::Packet& req, const Match& match);
    void dispatch(const crtp::Packet& p);
    void count_error(crtp::Error e);
    void keep_alive();
    std::optional<std::string> fetch_toc(bool log);
    /// The deck and Lighthouse memories of the `count` memories the vehicle has.
    void read_memories(std::uint8_t count);
    /// `length` bytes of memory `id` from `address`, in reads of at most crtp::kMemReadMax;
    /// nullopt when a read fails (no reply, an error status, a short reply).
    std::optional<std::vector<std::uint8_t>> read_memory(std::uint8_t id, std::uint32_t address,
                                                         std::size_t length);
    void read_lighthouse_memory(std::uint8_t id, std::uint32_t size);
    std::optional<crtp::Packet> receive_until(Clock::time_point deadline);
    /// Something arrived from the vehicle.
    void received();
    /// poll()'s and drain()'s verdict on the link.
    bool check_link();

    std::unique_ptr<link::Link> link_;
    SessionOptions options_;
    const Clock& clock_;
    RequestTimer request_timer_;
    VehicleInfo info_;
    Toc log_toc_;
    Toc param_toc_;
    std::map<std::uint8_t, Block> blocks_;
    std::uint8_t next_block_id_ = 1;
    bool innovations_ = false;
    LinkLoss loss_ = LinkLoss::kNone;
    Clock::time_point last_rx_;
    Clock::time_point last_log_;  // a block's last sample, or its start
    Clock::time_point last_ping_;
    SessionStats stats_;
};

}  // namespace cfguard::gateway::session
