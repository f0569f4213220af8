// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <iosfwd>
#include <optional>
#include <string>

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
