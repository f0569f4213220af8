// SPDX-License-Identifier: Apache-2.0
#pragma once

// The only cfguard header between a service and Fast DDS: participants, typed writers and
// readers, QoS from the XML profiles in config/qos/, and counters of every DDS status event.
// Services include the generated wire types (idl/) and this, never Fast DDS itself.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "fault.h"
#include "override.h"
#include "telemetry.h"

namespace cfguard::dds {

/// Topic names (DESIGN: all keyed by vehicle, but the fleet's common causes).
namespace topic {
inline constexpr const char* kState = "cfguard/telemetry/state";
inline constexpr const char* kInnovation = "cfguard/telemetry/innovation";
inline constexpr const char* kImu = "cfguard/telemetry/imu";
inline constexpr const char* kDecks = "cfguard/telemetry/decks";
inline constexpr const char* kValues = "cfguard/telemetry/values";
inline constexpr const char* kLink = "cfguard/telemetry/link";
inline constexpr const char* kCapability = "cfguard/telemetry/capability";
inline constexpr const char* kFault = "cfguard/fault/event";
inline constexpr const char* kFleet = "cfguard/fault/fleet";  // keyed by cause, not vehicle
inline constexpr const char* kUnbalance = "cfguard/health/unbalance";
inline constexpr const char* kResidualHealth = "cfguard/health/residual";
inline constexpr const char* kOverride = "cfguard/override/command";
inline constexpr const char* kAck = "cfguard/override/ack";
inline constexpr const char* kHeartbeat = "cfguard/service/heartbeat";
inline constexpr const char* kOperator = "cfguard/operator/request";
}  // namespace topic

struct ParticipantOptions {
    std::string service;  // participant name = service + "@" + host
    /// Domain id; nullopt = $CFGUARD_DOMAIN, else 0.
    std::optional<int> domain;
    /// The QoS profile file; nullopt = $FASTRTPS_DEFAULT_PROFILES_FILE when set (Fast DDS' own
    /// variable), else the shipped config/qos/cfguard.xml (installed: /etc/cfguard/qos/).
    std::optional<std::string> qos_file;
    /// Participant profile; empty = $CFGUARD_PARTICIPANT_PROFILE, else "cfguard_participant"
    /// (UDP on 127.0.0.1 plus shared memory). "cfguard_participant_udp" leaves out shared memory.
    std::string participant_profile;
    /// Partitions of every publisher and subscriber (logical lab separation).
    std::vector<std::string> partitions;
    /// SCHED_BATCH for the process before the participant starts its threads (they inherit
    /// it): an arriving sample then no longer preempts the thread that is publishing it.
    /// Subscribers of the telemetry take it in bursts instead of one context switch per sample
    /// each way (docs/benchmarks.md, scale). An idle core still runs a woken thread at once.
    bool batch_scheduling = false;
    /// Keep the list of the writers and readers this participant discovers
    /// (Participant::discovered(); `cfguard topics`).
    bool track_discovery = false;
    /// Count the datagrams the profile's UDPv4 transports receive
    /// (Counters::udp_datagrams_received): a diagnostic, for checking that samples between
    /// processes on one host travel over shared memory. Built-in transports are not counted.
    bool count_udp_datagrams = false;
    /// Discover through Fast DDS discovery servers instead of the profile's simple (multicast)
    /// discovery: "ADDR:PORT", or several separated by ';' where the i-th is the server with
    /// id i (the ROS_DISCOVERY_SERVER syntax; an empty position skips an id). Empty =
    /// $CFGUARD_DISCOVERY_SERVER, else the profile's own discovery. The transports stay the
    /// profile's: the servers must be reachable through them.
    std::string discovery_servers;
    /// Be discovery server `id` (0..255), listening on "ADDR:PORT" (`cfguard discovery-server`).
    struct Server {
        int id = 0;
        std::string listen;
    };
    std::optional<Server> serve_discovery;
    /// DDS-Security (docs/security.md): the directory `cfguard security init` made; empty =
    /// $CFGUARD_SECURITY_DIR, else off.
    std::string security_dir;
    /// The identity in it (a subdirectory: certificate, key, permissions); empty =
    /// $CFGUARD_SECURITY_IDENTITY, else the service's own (security::default_identity).
    std::string identity;
};

/// A writer or reader of another participant, as discovery announced it.
/// A remote participant: its GUID prefix (unique) and its name (service@host, which two
/// instances of one tool on one host share; empty when it has none).
struct DiscoveredParticipant {
    std::string id;
    std::string name;
};

struct DiscoveredEndpoint {
    std::string topic;
    std::string type;
    bool writer = false;
    std::string participant;  // its participant's name (service@host), or its GUID prefix
};

/// Status events, counted for every writer and reader of a participant (and logged).
struct Counters {
    std::atomic<std::uint64_t> incompatible_qos{0};
    std::atomic<std::uint64_t> deadline_missed{0};
    std::atomic<std::uint64_t> liveliness_lost{0};     // a writer of ours missed its lease
    std::atomic<std::uint64_t> liveliness_changed{0};  // a remote writer came or went
    std::atomic<std::uint64_t> samples_lost{0};
    std::atomic<std::uint64_t> write_failures{0};
    std::atomic<std::uint64_t> udp_datagrams_received{0};  // with options.count_udp_datagrams
};

/// A remote writer's identity (its instance handle).
using Handle = std::array<std::uint8_t, 16>;

struct SampleMeta {
    Handle publication;
    std::int64_t source_ns;  // the writer's timestamp
};

struct LivelinessChange {
    Handle publication;
    bool alive;
};

class Participant;

template <class T>
class Writer {
public:
    ~Writer();
    Writer(const Writer&) = delete;
    Writer& operator=(const Writer&) = delete;
    /// False when Fast DDS refuses or times out (counted as a write failure).
    bool write(const T& sample);
    /// MANUAL_BY_TOPIC liveliness without a sample.
    bool assert_liveliness();
    [[nodiscard]] int matched() const;

private:
    friend class Participant;
    struct Impl;
    explicit Writer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

template <class T>
class Reader {
public:
    /// Called from a DDS thread for every valid sample.
    using Callback = std::function<void(T&&, const SampleMeta&)>;
    using LivelinessCallback = std::function<void(const LivelinessChange&)>;
    /// A vehicle (the sample's key) fell silent: no sample within the profile's deadline
    /// (silent = true, once per silence), or its first sample after one (false). Logged too.
    using SilenceCallback = std::function<void(const std::string& vehicle, bool silent)>;
    ~Reader();
    Reader(const Reader&) = delete;
    Reader& operator=(const Reader&) = delete;
    [[nodiscard]] int matched() const;

private:
    friend class Participant;
    struct Impl;
    explicit Reader(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

/// One DDS participant per process. Writers and readers must be destroyed before it (declare
/// the participant first); its destructor then deletes what is left and the participant.
class Participant {
public:
    static std::variant<std::unique_ptr<Participant>, std::string> create(
        const ParticipantOptions& options);
    ~Participant();
    Participant(const Participant&) = delete;
    Participant& operator=(const Participant&) = delete;

    /// A writer on `topic` with the data-writer profile `profile` of the QoS file.
    template <class T>
    std::variant<std::unique_ptr<Writer<T>>, std::string> writer(const std::string& topic,
                                                                 const std::string& profile);
    template <class T>
    std::variant<std::unique_ptr<Reader<T>>, std::string> reader(
        const std::string& topic, const std::string& profile, typename Reader<T>::Callback cb,
        typename Reader<T>::LivelinessCallback on_liveliness = {},
        typename Reader<T>::SilenceCallback on_silence = {});

    [[nodiscard]] const std::string& name() const;
    [[nodiscard]] int domain() const;
    [[nodiscard]] Counters& counters();
    /// Whether Counters::udp_datagrams_received counts anything: options.count_udp_datagrams
    /// and a UDPv4 transport among the profile's own (not Fast DDS' built-in ones).
    [[nodiscard]] bool counts_udp() const;
    [[nodiscard]] const std::string& qos_file() const;
    /// How long the other participants keep this one without hearing from it (the profile's
    /// leaseDuration); none when infinite.
    [[nodiscard]] std::optional<std::chrono::milliseconds> lease() const;
    /// The remote writers and readers alive now (empty unless options.track_discovery).
    [[nodiscard]] std::vector<DiscoveredEndpoint> discovered() const;
    /// The remote participants alive now (empty unless options.track_discovery).
    [[nodiscard]] std::vector<DiscoveredParticipant> participants() const;
    /// The name (service@host) of the participant of a writer whose sample arrived
    /// (SampleMeta::publication), or its GUID prefix where the name is not known: without
    /// options.track_discovery, or before its announcement.
    [[nodiscard]] std::string participant_of(const Handle& writer) const;

    struct Impl;

private:
    explicit Participant(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

/// The wire enums by name, as the detectors' config and `cfguard echo` spell them.
/// A sample's CDR encoding as it travels on the wire, encapsulation header included: what a
/// recording stores, so that a replay publishes exactly the bytes that were received.
template <class T>
std::vector<std::uint8_t> to_cdr(const T& sample);
/// Decodes bytes of to_cdr(); false on truncated or malformed bytes (never throws).
template <class T>
bool from_cdr(const std::uint8_t* data, std::size_t size, T& sample);

/// Host time, ns since the Unix epoch (the hops of a fault's cause chain).
std::uint64_t now_ns();
/// The machine's host name, for service names.
std::string host_name();
/// A readable form of a handle (the last 4 bytes, which tell the writers of a host apart).
std::string to_string(const Handle& h);

}  // namespace cfguard::dds
