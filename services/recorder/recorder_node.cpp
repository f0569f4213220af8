// SPDX-License-Identifier: Apache-2.0
#include "recorder_node.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <set>
#include <thread>

#include "service.hpp"

namespace cfguard::svc {

using namespace std::chrono_literals;

SampleKey key_of(const msg::State& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::InnovationBatch& m) {
    return {m.vehicle().c_str(),
            m.updates().empty() ? std::nullopt : std::optional(m.updates().front().t_us())};
}
SampleKey key_of(const msg::ImuBatch& m) {
    return {m.vehicle().c_str(),
            m.samples().empty() ? std::nullopt : std::optional(m.samples().front().t_us())};
}
SampleKey key_of(const msg::Decks& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::NamedValues& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::LinkStatus& m) { return {m.vehicle().c_str(), std::nullopt}; }
SampleKey key_of(const msg::Capability& m) { return {m.vehicle().c_str(), std::nullopt}; }
SampleKey key_of(const msg::FaultEvent& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::UnbalanceHealth& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::ResidualHealth& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::Heartbeat&) { return {"", std::nullopt}; }
SampleKey key_of(const msg::OverrideCommand& m) { return {m.vehicle().c_str(), m.t_us()}; }
SampleKey key_of(const msg::OverrideAck& m) { return {m.vehicle().c_str(), std::nullopt}; }
SampleKey key_of(const msg::OperatorRequest& m) { return {m.vehicle().c_str(), std::nullopt}; }
SampleKey key_of(const msg::FleetFault&) { return {"", std::nullopt}; }  // covers several

namespace {

std::string default_file_name() {
    const std::time_t now = std::time(nullptr);
    std::tm utc{};
    gmtime_r(&now, &utc);
    char buf[64];
    std::strftime(buf, sizeof buf, "cfguard-%Y%m%dT%H%M%SZ.sqlite", &utc);
    return buf;
}

}  // namespace

int run_recorder_node(int argc, char** argv) {
    CLI::App cli{
        "cfguard-recorder: writes every cfguard topic (telemetry, faults, health, overrides, "
        "acks, heartbeats) of the selected vehicles to one SQLite recording (WAL; schema in "
        "docs/recording.md), a transaction per flush interval; `cfguard export` and "
        "`cfguard replay` read it"};
    ServiceOptions o;
    o.dds.service = "cfguard-recorder";
    o.sched = "batch";  // not in the fault path: fewer wake-ups for the same samples
    add_service_options(cli, o);
    cli.remove_option(cli.get_option("--config"));  // records what others decide; no config
    std::string out;
    std::string dir = ".";
    std::vector<std::string> vehicles;
    recorder::WriterOptions wo;
    double duration_s = 0.0;
    cli.add_option("--out", out, "Recording file to create (never overwritten)");
    cli.add_option("--dir", dir, "Directory for the default file name cfguard-<UTC time>.sqlite")
        ->capture_default_str();
    cli.add_option("--vehicle", vehicles, "Record only this vehicle; repeatable (default: all)");
    cli.add_option("--flush-ms", wo.flush_ms, "Commit at least this often: what a kill can lose")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    cli.add_option("--duration", duration_s, "Seconds to record (default: until SIGINT/SIGTERM)")
        ->check(CLI::Range(0.0, 864000.0));
    bool lossless = false;
    cli.add_flag(
        "--lossless", lossless,
        "Subscribe to the innovation updates reliably, as the detectors do: a pause of the "
        "recorder shorter than the writer's history (32 batches, about 0.35 s) loses none of "
        "them, for half as much CPU again at 50 vehicles (default: best effort, like state and "
        "IMU; what is lost is counted and reported)");
    auto started_service = start_service(cli, o, argc, argv);
    if (const int* rc = std::get_if<int>(&started_service)) {
        return *rc;
    }
    auto& participant = std::get<Started>(started_service).participant;
    const std::string me = participant->name();
    if (out.empty()) {
        out = (std::filesystem::path(dir) / default_file_name()).string();
    }
    std::string partitions;
    for (const auto& p : o.dds.partitions) {
        partitions += (partitions.empty() ? "" : ",") + p;
    }
    auto created = recorder::RecordingWriter::create(
        out,
        {{"recorder", me},
         {"domain", std::to_string(participant->domain())},
         {"partitions", partitions},
         {"started_ns", std::to_string(dds::now_ns())},
         {"innovation_reception", lossless ? "reliable" : "best_effort"},
         {"cfguard_version", CFGUARD_VERSION}},
        wo);
    if (auto* e = std::get_if<std::string>(&created)) {
        log_fatal(*e);
        return 2;
    }
    auto& writer = std::get<std::unique_ptr<recorder::RecordingWriter>>(created);
    const std::set<std::string> only(vehicles.begin(), vehicles.end());

    const auto record = [&](const char* topic) {
        return [&writer, &only, topic](auto&& sample, const dds::SampleMeta& meta) {
            SampleKey key = key_of(sample);
            if (!only.empty() && !key.vehicle.empty() && only.count(key.vehicle) == 0) {
                return;
            }
            writer->push({topic, std::move(key.vehicle), key.t_us,
                          static_cast<std::int64_t>(dds::now_ns()), meta.source_ns,
                          dds::to_cdr(sample)});
        };
    };
    bool ok = true;
    auto r1 = require(participant->reader<msg::State>(dds::topic::kState, "state_reader",
                                                      record(dds::topic::kState)),
                      ok);
    auto r2 = require(
        participant->reader<msg::InnovationBatch>(
            dds::topic::kInnovation, lossless ? "innovation_reader" : "recorder_innovation_reader",
            record(dds::topic::kInnovation)),
        ok);
    auto r3 = require(participant->reader<msg::ImuBatch>(dds::topic::kImu, "imu_reader",
                                                         record(dds::topic::kImu)),
                      ok);
    auto r4 = require(participant->reader<msg::Decks>(dds::topic::kDecks, "decks_reader",
                                                      record(dds::topic::kDecks)),
                      ok);
    auto r5 = require(participant->reader<msg::LinkStatus>(dds::topic::kLink, "link_reader",
                                                           record(dds::topic::kLink)),
                      ok);
    auto r6 = require(participant->reader<msg::FaultEvent>(dds::topic::kFault, "fault_reader",
                                                           record(dds::topic::kFault)),
                      ok);
    auto r7 = require(participant->reader<msg::UnbalanceHealth>(
                          dds::topic::kUnbalance, "health_reader", record(dds::topic::kUnbalance)),
                      ok);
    auto r8 =
        require(participant->reader<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_reader",
                                                    record(dds::topic::kHeartbeat)),
                ok);
    auto r9 = require(participant->reader<msg::OverrideCommand>(
                          dds::topic::kOverride, "override_reader", record(dds::topic::kOverride)),
                      ok);
    auto r10 = require(participant->reader<msg::OverrideAck>(dds::topic::kAck, "ack_reader",
                                                             record(dds::topic::kAck)),
                       ok);
    auto r11 =
        require(participant->reader<msg::Capability>(dds::topic::kCapability, "capability_reader",
                                                     record(dds::topic::kCapability)),
                ok);
    auto r12 = require(participant->reader<msg::NamedValues>(dds::topic::kValues, "values_reader",
                                                             record(dds::topic::kValues)),
                       ok);
    auto r13 = require(participant->reader<msg::OperatorRequest>(
                           dds::topic::kOperator, "operator_reader", record(dds::topic::kOperator)),
                       ok);
    auto r14 = require(
        participant->reader<msg::ResidualHealth>(dds::topic::kResidualHealth, "health_reader",
                                                 record(dds::topic::kResidualHealth)),
        ok);
    auto r15 = require(participant->reader<msg::FleetFault>(dds::topic::kFleet, "fault_reader",
                                                            record(dds::topic::kFleet)),
                       ok);
    if (!ok) {
        writer->close();
        return 2;
    }
    install_stop_handlers();
    spdlog::info("{}: recording to {} (a transaction every {} ms; innovation updates {})", me, out,
                 wo.flush_ms, lossless ? "reliable" : "best effort");
    const auto start = std::chrono::steady_clock::now();
    auto last_report = start;
    std::uint64_t last_written = 0;
    std::uint64_t last_lost = 0;
    while (!stop_requested().load()) {
        std::this_thread::sleep_for(100ms);
        const auto now = std::chrono::steady_clock::now();
        if (duration_s > 0.0 && now - start >= std::chrono::duration<double>(duration_s)) {
            break;
        }
        if (now - last_report >= 5s) {
            const auto s = writer->stats();
            const double dt = std::chrono::duration<double>(now - last_report).count();
            const auto lost = participant->counters().samples_lost.load();
            spdlog::info("{}: {} samples written ({:.0f}/s), {} dropped, {} failed{}{}", me,
                         s.written, static_cast<double>(s.written - last_written) / dt, s.dropped,
                         s.failed, s.last_error.empty() ? "" : ": ", s.last_error);
            if (lost > last_lost) {
                spdlog::warn(
                    "{}: DDS reported {} samples lost in the last {:.0f} s ({} in all): "
                    "the recorder falls behind its best-effort topics{}",
                    me, lost - last_lost, dt, lost,
                    lossless ? "" : "; --lossless keeps every innovation update");
            }
            last_report = now;
            last_written = s.written;
            last_lost = lost;
        }
    }
    // Readers first, so that nothing arrives while the writer closes.
    r1.reset();
    r2.reset();
    r3.reset();
    r4.reset();
    r5.reset();
    r6.reset();
    r7.reset();
    r8.reset();
    r9.reset();
    r10.reset();
    writer->close();
    const auto s = writer->stats();
    spdlog::info(
        "{}: stopped: {} samples in {} transactions to {}, {} dropped, {} failed; DDS reported "
        "{} samples lost (best-effort topics), {} incompatible QoS",
        me, s.written, s.transactions, out, s.dropped, s.failed,
        participant->counters().samples_lost.load(),
        participant->counters().incompatible_qos.load());
    return s.failed == 0 ? 0 : 1;
}

}  // namespace cfguard::svc
