// SPDX-License-Identifier: Apache-2.0
#include "replay_command.hpp"

#include <chrono>
#include <cstdio>
#include <ostream>
#include <thread>

#include "cfguard/recorder/recording.hpp"

namespace cfguard::svc {
namespace {

using Clock = std::chrono::steady_clock;

/// One writer per topic, and the decode-then-write of a recorded sample onto it.
template <class T>
struct Republisher {
    std::unique_ptr<dds::Writer<T>> writer;
    std::uint64_t written = 0;
    std::uint64_t undecodable = 0;

    bool open(dds::Participant& p, const char* topic, const char* profile, std::ostream& err) {
        auto w = p.writer<T>(topic, profile);
        if (auto* e = std::get_if<std::string>(&w)) {
            err << "cfguard replay: " << *e << "\n";
            return false;
        }
        writer = std::move(std::get<std::unique_ptr<dds::Writer<T>>>(w));
        return true;
    }
    void publish(const recorder::RecordedSample& s) {
        T m;
        if (!dds::from_cdr(s.cdr.data(), s.cdr.size(), m)) {
            ++undecodable;
            return;
        }
        written += writer->write(m) ? 1 : 0;
    }
};

}  // namespace

int run_replay(const ReplayOptions& o, std::ostream& out, std::ostream& err,
               const std::atomic<bool>& stop) {
    auto opened = recorder::RecordingReader::open(o.recording);
    if (auto* e = std::get_if<std::string>(&opened)) {
        err << "cfguard replay: " << *e << "\n";
        return 1;
    }
    const auto& reader = *std::get<std::unique_ptr<recorder::RecordingReader>>(opened);
    dds::ParticipantOptions po = o.dds;
    po.service = "cfguard-replay";
    auto created = dds::Participant::create(po);
    if (auto* e = std::get_if<std::string>(&created)) {
        err << "cfguard replay: " << *e << "\n";
        return 1;
    }
    auto& p = *std::get<std::unique_ptr<dds::Participant>>(created);
    Republisher<msg::State> state;
    Republisher<msg::InnovationBatch> innovation;
    Republisher<msg::ImuBatch> imu;
    Republisher<msg::Decks> decks;
    Republisher<msg::NamedValues> values;
    Republisher<msg::LinkStatus> link;
    Republisher<msg::Capability> capability;
    Republisher<msg::FaultEvent> fault;
    Republisher<msg::UnbalanceHealth> health;
    Republisher<msg::OverrideCommand> command;
    Republisher<msg::OverrideAck> ack;
    bool ok = state.open(p, dds::topic::kState, "state_writer", err) &&
              innovation.open(p, dds::topic::kInnovation, "innovation_writer", err) &&
              imu.open(p, dds::topic::kImu, "imu_writer", err) &&
              decks.open(p, dds::topic::kDecks, "decks_writer", err) &&
              values.open(p, dds::topic::kValues, "values_writer", err) &&
              link.open(p, dds::topic::kLink, "link_writer", err) &&
              capability.open(p, dds::topic::kCapability, "capability_writer", err);
    if (ok && o.all_topics) {
        ok = fault.open(p, dds::topic::kFault, "fault_writer", err) &&
             health.open(p, dds::topic::kUnbalance, "health_writer", err) &&
             command.open(p, dds::topic::kOverride, "override_writer", err) &&
             ack.open(p, dds::topic::kAck, "ack_writer", err);
    }
    if (!ok) {
        return 1;
    }
    // The readers of the telemetry first: samples published before they match are lost.
    const auto deadline = Clock::now() + std::chrono::duration<double>(o.wait_s);
    while (Clock::now() < deadline && !stop.load() &&
           (state.writer->matched() == 0 || innovation.writer->matched() == 0)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (state.writer->matched() == 0 && innovation.writer->matched() == 0) {
        err << "cfguard replay: no reader of the telemetry after " << o.wait_s
            << " s; replaying anyway\n";
    } else {
        // A writer may match a reader before that reader matches it back.
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }

    std::optional<std::int64_t> first_ns;
    const auto start = Clock::now();
    auto last_report = start;
    std::uint64_t samples = 0;
    bool interrupted = false;
    const auto error = reader.for_each(
        [&](const recorder::RecordedSample& s) {
            if (stop.load()) {
                interrupted = true;
                return false;
            }
            if (!first_ns) {
                first_ns = s.received_ns;
            }
            if (o.speed > 0.0) {
                const double offset_s = static_cast<double>(s.received_ns - *first_ns) / 1e9;
                std::this_thread::sleep_until(
                    start + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(offset_s / o.speed)));
            }
            const std::string& t = s.topic;
            if (t == dds::topic::kState) {
                state.publish(s);
            } else if (t == dds::topic::kInnovation) {
                innovation.publish(s);
            } else if (t == dds::topic::kImu) {
                imu.publish(s);
            } else if (t == dds::topic::kDecks) {
                decks.publish(s);
            } else if (t == dds::topic::kValues) {
                values.publish(s);
            } else if (t == dds::topic::kLink) {
                link.publish(s);
            } else if (t == dds::topic::kCapability) {
                capability.publish(s);
            } else if (o.all_topics && t == dds::topic::kFault) {
                fault.publish(s);
            } else if (o.all_topics && t == dds::topic::kUnbalance) {
                health.publish(s);
            } else if (o.all_topics && t == dds::topic::kOverride) {
                command.publish(s);
            } else if (o.all_topics && t == dds::topic::kAck) {
                ack.publish(s);
            } else {
                return true;  // heartbeats (and the rest without --all) stay in the recording
            }
            ++samples;
            const auto now = Clock::now();
            if (now - last_report >= std::chrono::seconds(5)) {
                char buf[160];
                std::snprintf(buf, sizeof buf, "cfguard replay: %llu samples, %.1f s of recording",
                              static_cast<unsigned long long>(samples),
                              static_cast<double>(s.received_ns - *first_ns) / 1e9);
                err << buf << "\n";
                last_report = now;
            }
            return true;
        },
        o.vehicle);
    // Let the last reliable samples reach their readers before the writers go.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (error) {
        err << "cfguard replay: " << o.recording << ": " << *error << "\n";
        return 1;
    }
    const std::uint64_t undecodable = state.undecodable + innovation.undecodable + imu.undecodable +
                                      decks.undecodable + link.undecodable + fault.undecodable +
                                      health.undecodable + command.undecodable + ack.undecodable;
    const double took = std::chrono::duration<double>(Clock::now() - start).count();
    out << "cfguard replay: " << samples << " samples republished in " << took << " s"
        << (undecodable > 0 ? ", " + std::to_string(undecodable) + " undecodable" : "") << "\n";
    return interrupted ? 130 : 0;
}

}  // namespace cfguard::svc
