// SPDX-License-Identifier: Apache-2.0
#include "detector_node.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <array>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <set>
#include <thread>

#include "cfguard/wire/wire.hpp"
#include "detector_adapter.hpp"
#include "service.hpp"

namespace cfguard::svc {

namespace {
// A reader-collapse drill: SIGUSR1 makes the service drop what it receives while its
// heartbeats go on, a second one ends it; the arbiter must see it stop hearing (docs/dds.md).
std::atomic<bool> g_deaf{false};
extern "C" void toggle_deaf(int) { g_deaf.store(!g_deaf.load()); }
}  // namespace

using namespace std::chrono_literals;

namespace {

// Each service's detector, in DetectorService order; its program is cfguard-<detector>.
constexpr std::array<const char*, 3> kDetectorNames{"residual", "outage", "deck"};

const char* detector_name(DetectorService which) {
    return kDetectorNames[static_cast<std::size_t>(which)];
}

/// One update of a batch, ordered on its own.
struct Update {
    std::string vehicle;
    msg::Innovation innovation;
    std::uint64_t received_ns;
};

}  // namespace

int run_detector_node(DetectorService which, int argc, char** argv) {
    const std::string name = std::string("cfguard-") + detector_name(which);
    CLI::App cli{name + ": the " + detector_name(which) +
                 " detector of cfguard on DDS: subscribes telemetry, publishes fault events "
                 "(cfguard/fault/event) and a heartbeat"};
    ServiceOptions o;
    o.dds.service = name;
    add_service_options(cli, o);
    int reorder_ms = 250;
    cli.add_option("--reorder-ms", reorder_ms,
                   "How long state and deck samples may wait for the innovation updates of "
                   "the same vehicle time (updates themselves never wait)")
        ->capture_default_str()
        ->check(CLI::Range(0, 1000));
    int heartbeat_ms = 100;
    cli.add_option("--heartbeat-ms", heartbeat_ms, "Heartbeat period (the lease is 500 ms)")
        ->capture_default_str()
        ->check(CLI::Range(10, 400));
    auto started_service = start_service(cli, o, argc, argv);
    if (const int* rc = std::get_if<int>(&started_service)) {
        return *rc;
    }
    auto& [participant, config] = std::get<Started>(started_service);
    DetectorAdapter core(which, config.detect, participant->name());

    using Item = std::variant<msg::State, msg::InnovationBatch, msg::Decks, msg::NamedValues>;
    bool ok = true;
    FaultWriters writers = fault_writers(*participant, ok);
    // The residual service also says where each channel's CUSUM stands, with each heartbeat.
    std::unique_ptr<dds::Writer<msg::ResidualHealth>> residual_health;
    if (which == DetectorService::kResidual) {
        residual_health = require(
            participant->writer<msg::ResidualHealth>(dds::topic::kResidualHealth, "health_writer"),
            ok);
    }
    if (!ok) {
        return 2;
    }

    // The core is single-threaded: the DDS callbacks (which handle each sample in the thread
    // that delivers it, so the fault path has no hand-off) and the timer loop below take turns.
    std::mutex mutex;
    struct Held {
        Item item;
        dds::SampleMeta meta;
    };
    std::map<std::string, StreamMerge<Held>> merge;
    // The vehicles whose merge holds samples: the timer loop visits only these, so a vehicle
    // that went away costs nothing (the latency benchmark makes a new one per trial).
    std::set<std::string> holding;
    // The deck service reads no updates: nothing to wait for.
    const auto hold = std::chrono::milliseconds(which == DetectorService::kDeck ? 0 : reorder_ms);
    std::vector<msg::FaultEvent> out;
    std::atomic<std::uint64_t> published{0};
    const auto process_held = [&](const Held& h) {
        if (const auto* s = std::get_if<msg::State>(&h.item)) {
            core.on_state(*s, h.meta, out);
        } else if (const auto* d = std::get_if<msg::Decks>(&h.item)) {
            core.on_decks(*d, h.meta, out);
        } else if (const auto* v = std::get_if<msg::NamedValues>(&h.item)) {
            core.on_values(*v, h.meta, out);
        }
    };
    // Published outside the lock, like everything written while samples may arrive.
    const auto publish = [&](const std::vector<msg::FaultEvent>& events) {
        for (const auto& f : events) {
            if (!writers.faults->write(f)) {
                spdlog::error("{}: could not publish a fault event for {}", participant->name(),
                              f.vehicle().c_str());
            }
            spdlog::info("{}: {} {} {} on {} (statistic {:.3g}, threshold {:.3g})",
                         participant->name(), f.vehicle().c_str(), f.kind().c_str(),
                         f.active() ? "active" : "cleared", f.channel().c_str(), f.statistic(),
                         f.threshold());
            ++published;
        }
    };
    std::signal(SIGUSR1, toggle_deaf);
    std::map<std::string, std::uint32_t> taken;  // per vehicle since the last heartbeat
    const auto handle = [&](Item&& item, const dds::SampleMeta& meta) {
        if (g_deaf.load()) {
            return;
        }
        const auto arrived = std::chrono::steady_clock::now();
        std::vector<msg::FaultEvent> events;
        std::unique_lock lock(mutex);
        std::visit(
            [&](auto& sample) {
                using T = std::decay_t<decltype(sample)>;
                const std::string vehicle = sample.vehicle().c_str();
                ++taken[vehicle];
                auto& m = merge.try_emplace(vehicle, hold).first->second;
                if constexpr (std::is_same_v<T, msg::InnovationBatch>) {
                    for (const auto& u : sample.updates()) {
                        m.before_update(u.t_us(), process_held, arrived);
                        core.on_update(vehicle, u, sample.received_ns(), meta, out);
                    }
                } else {
                    const std::int64_t t = sample.t_us();
                    m.push_held(t, Held{Item(std::move(sample)), meta}, arrived, process_held);
                    holding.insert(vehicle);
                }
            },
            item);
        events.swap(out);
        lock.unlock();
        publish(events);
    };
    std::unique_ptr<dds::Reader<msg::State>> states;
    std::unique_ptr<dds::Reader<msg::InnovationBatch>> innovations;
    std::unique_ptr<dds::Reader<msg::Decks>> decks;
    std::unique_ptr<dds::Reader<msg::NamedValues>> values;
    if (which != DetectorService::kDeck) {
        states =
            require(participant->reader<msg::State>(
                        dds::topic::kState, "state_reader",
                        [&](msg::State&& s, const dds::SampleMeta& m) { handle(std::move(s), m); }),
                    ok);
        innovations = require(participant->reader<msg::InnovationBatch>(
                                  dds::topic::kInnovation, "innovation_reader",
                                  [&](msg::InnovationBatch&& b, const dds::SampleMeta& m) {
                                      handle(std::move(b), m);
                                  }),
                              ok);
    } else {
        decks =
            require(participant->reader<msg::Decks>(
                        dds::topic::kDecks, "decks_reader",
                        [&](msg::Decks&& d, const dds::SampleMeta& m) { handle(std::move(d), m); }),
                    ok);
        values = require(
            participant->reader<msg::NamedValues>(
                dds::topic::kValues, "values_reader",
                [&](msg::NamedValues&& v, const dds::SampleMeta& m) { handle(std::move(v), m); }),
            ok);
    }
    if (!ok) {
        return 2;
    }
    install_stop_handlers();
    spdlog::info("{}: running ({} detector)", participant->name(), detector_name(which));

    const auto started = std::chrono::steady_clock::now();
    HeartbeatWriter beat(std::move(writers.heartbeat), participant->name(), detector_name(which),
                         std::chrono::milliseconds(heartbeat_ms), started);
    constexpr auto kReportPeriod = std::chrono::seconds(5);
    auto next_report = started + kReportPeriod;
    core::SampleCounters reported;
    while (!stop_requested().load()) {
        std::this_thread::sleep_for(10ms);
        const auto now = std::chrono::steady_clock::now();
        std::vector<msg::FaultEvent> events;
        std::vector<std::string> vehicles;
        std::vector<std::uint32_t> received;
        std::vector<msg::ResidualHealth> health;
        const bool beat_due = beat.due(now);
        {
            std::lock_guard lock(mutex);
            for (auto it = holding.begin(); it != holding.end();) {
                auto& m = merge.at(*it);
                m.expire(now, process_held);
                it = m.held() == 0 ? holding.erase(it) : std::next(it);
            }
            events.swap(out);
            if (beat_due) {
                vehicles = core.vehicles();
                for (const auto& v : vehicles) {
                    const auto n = taken.find(v);
                    received.push_back(n == taken.end() ? 0 : n->second);
                }
                taken.clear();
                if (residual_health) {
                    health = core.residual_health();
                }
            }
        }
        publish(events);
        for (const auto& h : health) {
            residual_health->write(h);
        }
        if (now >= next_report) {
            core::SampleCounters counters;
            {
                std::lock_guard lock(mutex);
                counters = core.engine().counters();
            }
            if (auto text = rejection_report(
                    reported, counters, std::chrono::duration<double>(kReportPeriod).count())) {
                spdlog::warn("{}: {}", participant->name(), *text);
            }
            reported = counters;
            next_report = now + kReportPeriod;
        }
        if (beat_due) {
            beat.beat(now, vehicles, received);
        }
    }
    // Readers first: no callback may run while the rest goes.
    states.reset();
    innovations.reset();
    decks.reset();
    values.reset();
    const auto& c = core.engine().counters();
    const auto all = rejected_between(core::SampleCounters{}, c);
    spdlog::info("{}: stopping: {} samples accepted, {} rejected{}, {} vehicles, {} fault events",
                 participant->name(), c.accepted, all.count,
                 all.reasons.empty() ? "" : " (" + all.reasons + ")", core.engine().vehicle_count(),
                 published.load());
    writers.faults.reset();
    residual_health.reset();
    beat.close();
    return 0;
}

}  // namespace cfguard::svc
