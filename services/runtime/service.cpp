// SPDX-License-Identifier: Apache-2.0
#include "service.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <thread>
#include <utility>

#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {

void add_service_options(CLI::App& app, ServiceOptions& o) {
    add_dds_options(app, o.dds);
    app.add_option("--config", o.config_path,
                   "Config file (config/detectors.json format; default: built-in defaults)")
        ->check(CLI::ExistingFile);
    app.add_option("--sched", o.sched,
                   "Scheduling policy: normal (a sample is handled as soon as it arrives) or "
                   "batch (arriving telemetry does not preempt its publisher: at 50 vehicles "
                   "about a fifth less CPU, and detection-to-override tails of a few ms)")
        ->capture_default_str()
        ->check(CLI::IsMember({"batch", "normal"}));
}

std::variant<Started, int> start_service(CLI::App& cli, const ServiceOptions& o, int argc,
                                         char** argv) {
    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = cli.exit(e);
        return rc == 0 ? 0 : 2;
    }
    auto config = load_config(o.config_path);
    if (auto* e = std::get_if<std::string>(&config)) {
        spdlog::critical("{}: {}", o.dds.service, *e);
        return 2;
    }
    dds::ParticipantOptions participant = o.dds;
    participant.batch_scheduling = o.sched == "batch";
    auto created = dds::Participant::create(participant);
    if (auto* e = std::get_if<std::string>(&created)) {
        spdlog::critical("{}: {}", o.dds.service, *e);
        return 2;
    }
    auto& p = std::get<std::unique_ptr<dds::Participant>>(created);
    stop_on_stall(*p, o.dds.service);
    return Started{std::move(p), std::move(std::get<core::Config>(config))};
}

void stop_on_stall(const dds::Participant& participant, std::string program) {
    const auto lease = participant.lease();
    if (!lease) {
        return;  // an infinite lease: nobody drops it
    }
    // Detached: it holds nothing but its own watch, and a program that exits takes it along.
    std::thread([lease = *lease, program = std::move(program)] {
        StallWatch watch(lease);
        while (!stop_requested().load()) {
            if (const auto gap = watch.tick(StallWatch::Clock::now())) {
                spdlog::error(
                    "{}: stood still for {} ms, longer than its {} ms participant lease: the "
                    "others have dropped it and may not be heard again; stopping to start afresh "
                    "(exit {})",
                    program, std::chrono::duration_cast<std::chrono::milliseconds>(*gap).count(),
                    lease.count(), kExitStalled);
                request_stop_stalled();
                return;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
    }).detach();
}

void set_heartbeat_vehicles(msg::Heartbeat& beat, const std::vector<std::string>& vehicles,
                            const std::vector<std::uint32_t>& received) {
    beat.vehicles().clear();
    beat.received().clear();
    for (std::size_t i = 0; i < vehicles.size() && i < 64; ++i) {
        beat.vehicles().push_back(vehicles[i]);
        if (received.size() == vehicles.size()) {
            beat.received().push_back(received[i]);
        }
    }
}

HeartbeatWriter::HeartbeatWriter(std::unique_ptr<dds::Writer<msg::Heartbeat>> writer,
                                 std::string_view service, std::string_view detector,
                                 Clock::duration period, Clock::time_point first)
    : writer_(std::move(writer)), period_(period), next_(first) {
    wire::put(identity_.service(), service);
    wire::put(identity_.detector(), detector);
    beat_ = identity_;
}

void HeartbeatWriter::beat(Clock::time_point now, const std::vector<std::string>& vehicles,
                           const std::vector<std::uint32_t>& received) {
    beat_.count(beat_.count() + 1);
    set_heartbeat_vehicles(beat_, vehicles, received);
    writer_->write(beat_);
    next_ = now + period_;
}

void log_fatal(const std::string& what) { spdlog::critical("{}", what); }

FaultWriters fault_writers(dds::Participant& participant, bool& ok) {
    FaultWriters w;
    w.faults = require(participant.writer<msg::FaultEvent>(dds::topic::kFault, "fault_writer"), ok);
    w.heartbeat =
        require(participant.writer<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_writer"), ok);
    return w;
}

}  // namespace cfguard::svc
