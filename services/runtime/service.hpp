// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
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

/// Watches this process from a thread of its own (a tick every 100 ms) for a stall longer than
/// its participant's lease (none when infinite): by then the other participants have dropped it
/// while it may still hold them, and Fast DDS 2.9 does not always send again what they lost, so it
/// can stay unheard for good (docs/dds.md, "A stalled process"). A stall sets the stop flag: the
/// program shuts down in order, and exit_code() makes its code kExitStalled. start_service() starts
/// it.
void stop_on_stall(const dds::Participant& participant, std::string program);

/// The vehicles a service covers (at most the 64 the type holds), and (when given, in the same
/// order) the samples it took of each since its last heartbeat: what lets the arbiter see a
/// reader that stopped hearing.
void set_heartbeat_vehicles(msg::Heartbeat& beat, const std::vector<std::string>& vehicles,
                            const std::vector<std::uint32_t>& received = {});

/// A service's heartbeat (cfguard/service/heartbeat), written from its processing loop with
/// MANUAL_BY_TOPIC liveliness, so that a hung loop is seen as well as a dead process. Time is
/// passed in (the loop's steady clock). Not thread safe but for `identity()`.
class HeartbeatWriter {
public:
    using Clock = std::chrono::steady_clock;
    HeartbeatWriter(std::unique_ptr<dds::Writer<msg::Heartbeat>> writer, std::string_view service,
                    std::string_view detector, Clock::duration period, Clock::time_point first);

    [[nodiscard]] bool due(Clock::time_point now) const { return now >= next_; }
    /// Writes the next beat (count + 1) with the vehicles covered and, when given, what was
    /// received of each; the one after is due a period after `now`.
    void beat(Clock::time_point now, const std::vector<std::string>& vehicles = {},
              const std::vector<std::uint32_t>& received = {});
    /// The service name as the topic carries it (cut to the IDL bound): how a service that reads
    /// the heartbeats knows its own. Fixed at construction.
    [[nodiscard]] const msg::Heartbeat& identity() const { return identity_; }
    /// Ordered shutdown: the writer goes before the participant.
    void close() { writer_.reset(); }

private:
    std::unique_ptr<dds::Writer<msg::Heartbeat>> writer_;
    msg::Heartbeat identity_;
    msg::Heartbeat beat_;
    Clock::duration period_;
    Clock::time_point next_;
};

void log_fatal(const std::string& what);

/// The writers every fault-raising service has: its fault events and its heartbeat.
struct FaultWriters {
    std::unique_ptr<dds::Writer<msg::FaultEvent>> faults;
    std::unique_ptr<dds::Writer<msg::Heartbeat>> heartbeat;
};
/// Both created; `ok` cleared (the reason logged) when either cannot be.
FaultWriters fault_writers(dds::Participant& participant, bool& ok);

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
