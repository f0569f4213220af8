// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cfguard/dds/dds.hpp"

namespace cfguard::svc {

struct EchoOptions {
    dds::ParticipantOptions dds;
    std::string topic;  // full name (cfguard/fault/event) or short (fault)
    std::string vehicle;
    std::size_t count = 0;    // 0: no limit
    double duration_s = 0.0;  // 0: until Ctrl-C
};

/// `cfguard echo TOPIC`: one JSON line per sample, like `ros2 topic echo`. Exit 2 for an
/// unknown topic, 1 for a DDS error.
int run_echo(const EchoOptions& o, std::ostream& out, std::ostream& err,
             const std::atomic<bool>& stop);

struct WatchOptions {
    dds::ParticipantOptions dds;
    double duration_s = 0.0;
    double interval_s = 1.0;
    std::string json_path;  // the summary as JSON (for scripts), empty: none
};

/// One line of a vehicle's timeline in `cfguard watch` (vehicle time).
struct TimelineEntry {
    std::int64_t t_us;
    std::string text;
};

/// What `cfguard watch` knows of one vehicle from the topics.
struct WatchVehicle {
    bool flew = false;
    bool flying = false;
    std::optional<std::int64_t> landed_t_us;
    bool silent = false;    // no link status within the profile's deadline
    bool link_up = true;    // the gateway's radio link to it
    float quality = -1.0f;  // the radio's, cfclient's definition; -1 over UDP
    float rssi_dbm = std::numeric_limits<float>::quiet_NaN();
    /// Packets a second to and from the vehicle, between its last two link statuses; -1: not yet.
    double up_pps = -1.0;
    double down_pps = -1.0;
    std::uint64_t packets_up = 0;
    std::uint64_t packets_down = 0;
    std::int64_t link_status_ns = 0;  // the last one's source time
    bool client = false;              // a client flies it through the gateway's relay
    bool client_seen = false;
    std::uint64_t client_held = 0;
    int silences = 0;
    std::int64_t t_us = 0;
    float x = 0.0f;
    float y = 0.0f;
    float z = 0.0f;
    /// Since when (vehicle time) an outage fault says its estimate has no positions behind it.
    std::optional<std::int64_t> positions_lost_t_us;
    std::array<float, 2> touchdown{};    // where it landed (x, y), by its estimate then
    bool touchdown_estimated = false;    // ... which had no positions behind it
    std::map<std::string, bool> faults;  // kind → active
    std::vector<std::string> fault_kinds_seen;
    std::string action = "none";
    std::string phase = "-";
    std::int64_t command_t_us = 0;
    std::vector<TimelineEntry> timeline;
    std::vector<std::string> actions;
    std::vector<double> detect_to_sent_ms;
    std::vector<double> telemetry_to_acked_ms;
    std::optional<msg::Capability> capability;
};

/// A vehicle's status line: its state; z, marked as an estimate without positions (`z ~3.62 m
/// (no positions 15 s)`) while an outage fault is active, or where it landed; its faults, the
/// action and its phase, the radio's quality and a relay client.
std::string watch_status_line(const std::string& name, const WatchVehicle& v, double t_s);

/// `cfguard watch`: one status line per vehicle every interval, then a timeline per vehicle:
/// faults, actions and phases, touchdown, and the latency of each hop of the override.
int run_watch(const WatchOptions& o, std::ostream& out, std::ostream& err,
              const std::atomic<bool>& stop);

struct TopicsOptions {
    dds::ParticipantOptions dds;
    double duration_s = 3.0;  // how long to listen
    bool json = false;        // one JSON document instead of the table
};

/// `cfguard topics`: the topics seen on the domain (discovery) with their writers and readers
/// by participant name, and for cfguard's own topics the samples per second (from the writers'
/// timestamps, durable history left out) and the vehicles seen. Exit 1 when nothing at all was
/// discovered.
int run_topics(const TopicsOptions& o, std::ostream& out, std::ostream& err,
               const std::atomic<bool>& stop);

struct DiscoveryServerOptions {
    dds::ParticipantOptions dds;
    int id = 0;  // the server's position in the clients' lists
    std::string listen = "127.0.0.1:11811";
    double duration_s = 0.0;  // 0: until stopped
};

/// `cfguard discovery-server`: a Fast DDS discovery server (the clients' --discovery-server
/// or $CFGUARD_DISCOVERY_SERVER) on the QoS file's transports, logging the participants that
/// join and leave, until stopped (or for duration_s). Exit 2 on a bad address or id.
int run_discovery_server(const DiscoveryServerOptions& o, std::ostream& out, std::ostream& err,
                         const std::atomic<bool>& stop);

/// The topic names `cfguard echo` knows, short form first.
std::optional<std::string> resolve_topic(const std::string& name);

}  // namespace cfguard::svc
