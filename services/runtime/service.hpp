// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/dds/dds.hpp"
#include "dds_options.hpp"
#include "runtime.hpp"

namespace CLI {
class App;
}

namespace cfguard::svc {

/// The options every DDS service takes: domain, QoS file, partitions, config file, scheduling.
struct ServiceOptions {
    dds::ParticipantOptions dds;
    std::string config_path;       // empty: built-in defaults (identical to config/detectors.json)
    std::string sched = "normal";  // --sched: normal or batch (dds::ParticipantOptions)
};
void add_service_options(CLI::App& app, ServiceOptions& o);

/// What every service has once it runs: its participant and its configuration.
struct Started {
    std::unique_ptr<dds::Participant> participant;
    core::Config config;
};
/// Parses the command line, loads the config file and creates the participant; on failure the
/// exit code (0 for --help, 2 for bad arguments, config or DDS settings), the reason logged.
std::variant<Started, int> start_service(CLI::App& cli, const ServiceOptions& o, int argc,
                                         char** argv);

/// The vehicles a service covers (at most the 64 the type holds), and (when given, in the same
/// order) the samples it took of each since its last heartbeat: what lets the arbiter see a
/// reader that stopped hearing.
void set_heartbeat_vehicles(msg::Heartbeat& beat, const std::vector<std::string>& vehicles,
                            const std::vector<std::uint32_t>& received = {});

void log_fatal(const std::string& what);

/// Unwraps a writer/reader creation result, logging the reason on failure.
template <class T>
std::unique_ptr<T> require(std::variant<std::unique_ptr<T>, std::string> v, bool& ok) {
    if (auto* e = std::get_if<std::string>(&v)) {
        log_fatal(*e);
        ok = false;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<T>>(v));
}

}  // namespace cfguard::svc
