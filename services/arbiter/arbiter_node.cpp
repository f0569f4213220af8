// SPDX-License-Identifier: Apache-2.0
#include "arbiter_node.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>

#include "arbiter_adapter.hpp"
#include "cfguard/core/fault_kind.hpp"
#include "cfguard/wire/wire.hpp"
#include "reception_watch.hpp"
#include "service.hpp"

namespace cfguard::svc {

using namespace std::chrono_literals;

namespace {

bool raw_descent(const msg::OverrideCommand& c) {
    return (c.action() == msg::Action::ACTION_DESCENT ||
            c.action() == msg::Action::ACTION_LEVELOUT_THEN_DESCENT) &&
           c.descent()[4].mode() == msg::AxisMode::AXIS_RAW;
}

std::string raw_descent_note(const msg::OverrideCommand& c) {
    if (!raw_descent(c)) {
        return "";
    }
    char note[96];
    if (c.hover_thrust() > 0.0f) {
        std::snprintf(note, sizeof note, ", raw descent at %.0f (%.1f %% of its hover thrust %.0f)",
                      c.descent()[4].value(), 100.0 * c.descent()[4].value() / c.hover_thrust(),
                      c.hover_thrust());
    } else {
        std::snprintf(note, sizeof note, ", raw descent at the absolute base_thrust %.0f",
                      c.descent()[4].value());
    }
    return note;
}

}  // namespace

int run_arbiter_node(int argc, char** argv) {
    CLI::App cli{
        "cfguard-arbiter: turns fault events into one severity-ordered action per vehicle "
        "(thesis 4.4, Algorithm 4) and publishes overrides (cfguard/override/command)"};
    ServiceOptions o;
    o.dds.service = "cfguard-arbiter";
    o.dds.track_discovery = true;  // a silent link is blamed on its gateway, by name
    add_service_options(cli, o);
    bool shadow = false;
    cli.add_flag("--shadow", shadow,
                 "Decide and publish everything, but mark the overrides as not to be executed: "
                 "the gateway only logs them (a dry run for a new configuration)");
    int warmup_ms = 1000;
    cli.add_option("--warmup-ms", warmup_ms,
                   "At start, only the fault history is read for this long (and until a fault "
                   "writer has been matched for half of it, at most three times this): active "
                   "faults are recovered before anything is decided")
        ->capture_default_str()
        ->check(CLI::Range(0, 10000));
    auto started_service = start_service(cli, o, argc, argv);
    if (const int* rc = std::get_if<int>(&started_service)) {
        return *rc;
    }
    auto& [participant, config] = std::get<Started>(started_service);
    const std::string me = participant->name();
    ArbiterAdapter core(config.arbiter, me, shadow, config.fleet, config.room);

    bool ok = true;
    FaultWriters writers = fault_writers(*participant, ok);
    auto commands = require(
        participant->writer<msg::OverrideCommand>(dds::topic::kOverride, "override_writer"), ok);
    // The fleet's common causes keep the fault events' QoS: reliable, and a dashboard that
    // starts late gets the current ones.
    auto fleet_writer =
        require(participant->writer<msg::FleetFault>(dds::topic::kFleet, "fault_writer"), ok);
    if (!ok) {
        return 2;
    }
    if (config.fleet.enabled) {
        const auto action = [&](const char* kind) {
            return core::kActionNames[static_cast<std::size_t>(config.arbiter.action_for(kind))];
        };
        spdlog::info(
            "{}: common causes on: {} or more vehicles losing the same base station within {} "
            "ms, still lost {} ms later, raise station_down ({}); with noisy updates of the "
            "same base station within {} ms, still noisy {} ms later, raise station_degraded "
            "({}); {}",
            me, config.fleet.min_vehicles, config.fleet.window_us / 1000,
            config.fleet.hold_us / 1000, action("station_down"), config.fleet.window_us / 1000,
            config.fleet.noise_hold_us / 1000, action("station_degraded"),
            config.fleet.links
                ? fmt::format(
                      "flying ones losing their links on the same radio radio_down ({}), their "
                      "link statuses from the same gateway gateway_down ({})",
                      action("radio_down"), action("gateway_down"))
                : std::string("lost links off (arbiter.fleet.links)"));
        if (config.fleet.others_hold) {
            spdlog::info(
                "{}: others hold: while a common cause is active, every flying vehicle it does "
                "not cover raises fleet_hold ({})",
                me, action("fleet_hold"));
        }
    } else {
        spdlog::info("{}: common causes off (arbiter.fleet.enabled)", me);
    }
    if (config.room.enabled) {
        spdlog::info(
            "{}: make room on: a flying vehicle within {:.2f} m of the path of one that descends "
            "or falls raises make_room ({}) until it has been on the ground {} ms",
            me, config.room.radius_m,
            core::kActionNames[static_cast<std::size_t>(config.arbiter.action_for("make_room"))],
            config.room.settle_us / 1000);
    }

    // The core is single-threaded: the DDS callbacks (each sample handled in the thread that
    // delivers it: no hand-off on the fault path) and the timer loop take turns.
    std::mutex mutex;
    struct Service {
        std::string name;
        std::vector<std::string> vehicles;
        bool lost = false;
    };
    std::map<dds::Handle, Service> services;  // by the heartbeat writer's handle
    const auto started = std::chrono::steady_clock::now();
    bool warm = warmup_ms == 0;
    std::vector<msg::OverrideCommand> out;
    std::vector<msg::FaultEvent> lost_faults;
    std::uint64_t recovered = 0;
    ReceptionWatch reception;  // a live detector that stopped hearing
    // Applies what the reception watch found (under the lock).
    const auto deafness = [&](const std::vector<ReceptionWatch::Change>& changes) {
        for (const auto& c : changes) {
            if (c.deaf) {
                spdlog::warn(
                    "{}: detector {} no longer hears {} although its telemetry flows (a stalled "
                    "or collapsed reader); raising detector_lost",
                    me, c.service, c.vehicle);
            } else {
                spdlog::info("{}: detector {} hears {} again", me, c.service, c.vehicle);
            }
            core.on_detector(c.service, {c.vehicle}, c.deaf, lost_faults, out);
        }
    };
    // Our own samples as the topics carry them: the arbiter reads the topics it writes.
    msg::FaultEvent own;
    wire::put(own.source(), me);
    HeartbeatWriter beat(std::move(writers.heartbeat), me, "arbiter", 100ms, started);
    // The log's view of each common cause; publish() runs on several threads, unlocked.
    std::mutex causes_mutex;
    std::map<std::string, bool> causes_active;
    // Written after the lock is released: the arbiter reads its own fault and heartbeat topics,
    // and Fast DDS delivers to a reader of the same participant inside write().
    const auto publish = [&](std::vector<msg::FaultEvent>& lost,
                             std::vector<msg::OverrideCommand>& cmds,
                             std::vector<msg::FleetFault>& fleet) {
        for (const auto& c : fleet) {
            std::string vehicles;
            for (const auto& e : c.covered()) {
                vehicles += (vehicles.empty() ? "" : ", ") + std::string(e.vehicle().c_str());
            }
            bool grown = false;
            {
                std::lock_guard causes_lock(causes_mutex);
                bool& was =
                    causes_active[std::string(c.kind().c_str()) + " " + c.subject().c_str()];
                grown = was && c.active();
                was = c.active();
            }
            spdlog::warn("{}: common cause {} {} {}: {} vehicle(s): {}", me, c.kind().c_str(),
                         c.subject().c_str(),
                         !c.active() ? "cleared" : (grown ? "grown" : "raised"), c.covered().size(),
                         vehicles);
            if (!fleet_writer->write(c)) {
                spdlog::error("{}: could not publish the fleet fault {} {}", me, c.kind().c_str(),
                              c.subject().c_str());
            }
        }
        for (const auto& f : lost) {
            if (f.kind().c_str() == core::to_string(core::FaultKind::kMakeRoom)) {
                if (f.active()) {
                    spdlog::warn("{}: {} makes room: {} comes down {:.2f} m from it", me,
                                 f.vehicle().c_str(), f.channel().c_str(), f.statistic());
                } else {
                    spdlog::info("{}: {} no longer makes room for {}", me, f.vehicle().c_str(),
                                 f.channel().c_str());
                }
            } else if (f.kind().c_str() == core::to_string(core::FaultKind::kFleetHold)) {
                if (f.active()) {
                    spdlog::warn("{}: {} holds while the common cause on {} is active", me,
                                 f.vehicle().c_str(), f.channel().c_str());
                } else {
                    spdlog::info("{}: {} no longer holds for {}", me, f.vehicle().c_str(),
                                 f.channel().c_str());
                }
            }
            writers.faults->write(f);
        }
        for (const auto& c : cmds) {
            if (!commands->write(c)) {
                spdlog::error("{}: could not publish the override for {}", me, c.vehicle().c_str());
            }
            spdlog::info(
                "{}: {} -> {} ({}), phase {}, seq {}{}{}", me, c.vehicle().c_str(),
                wire::name(c.action()), c.reason().size() == 0 ? "no fault" : c.reason().c_str(),
                c.phase().c_str(), c.seq(), c.shadow() ? " [shadow]" : "", raw_descent_note(c));
            if (raw_descent(c) && c.hover_thrust() <= 0.0f &&
                std::strcmp(c.phase().c_str(), "levelout") == 0) {
                spdlog::warn(
                    "{}: {} descends on the absolute base_thrust {:.0f}: its hover thrust is "
                    "not known (no thrust in its state, or under 1 s of flight); check "
                    "base_thrust against what it hovers on",
                    me, c.vehicle().c_str(), c.descent()[4].value());
            }
        }
    };
    // Under the lock: what the last step decided, to publish once the lock is released.
    struct Decided {
        std::vector<msg::FaultEvent> lost;
        std::vector<msg::OverrideCommand> commands;
        std::vector<msg::FleetFault> fleet;
    };
    const auto take = [&] {
        Decided d;
        d.lost.swap(lost_faults);
        d.commands.swap(out);
        core.take_fleet(d.lost, d.fleet);
        return d;
    };
    const auto on_fault = [&](msg::FaultEvent&& f, const dds::SampleMeta&) {
        const bool own_event = f.source() == own.source();
        const auto kind = core::fault_kind(f.kind().c_str());
        const bool hold = kind == core::FaultKind::kMakeRoom || kind == core::FaultKind::kFleetHold;
        Decided d;
        {
            std::lock_guard lock(mutex);
            if (own_event && (warm || !hold)) {
                return;  // our own events, echoed; a predecessor's holds are read back
            }
            if (warm) {
                core.on_fault(f, out);
            } else {
                core.recover(f);
                ++recovered;
            }
            d = take();
        }
        publish(d.lost, d.commands, d.fleet);
    };
    const auto on_state = [&](msg::State&& s, const dds::SampleMeta&) {
        Decided d;
        {
            std::lock_guard lock(mutex);
            reception.telemetry(s.vehicle().c_str(), std::chrono::steady_clock::now());
            if (!warm) {
                return;
            }
            core.on_state(s, out);
            d = take();
        }
        publish(d.lost, d.commands, d.fleet);
    };
    const auto on_heartbeat = [&](msg::Heartbeat&& h, const dds::SampleMeta& meta) {
        if (h.service() == beat.identity().service()) {
            return;
        }
        Decided d;
        std::unique_lock lock(mutex);
        Service& svc = services[meta.publication];
        svc.name = h.service().c_str();
        svc.vehicles.assign(h.vehicles().begin(), h.vehicles().end());
        // The detectors that read the state topic, as the arbiter does, are judged on what they
        // received of it.
        const std::string detector = h.detector().c_str();
        if ((detector == "residual" || detector == "outage") &&
            h.received().size() == h.vehicles().size()) {
            std::vector<std::pair<std::string, std::uint32_t>> received;
            for (std::size_t i = 0; i < h.vehicles().size(); ++i) {
                received.emplace_back(h.vehicles()[i].c_str(), h.received()[i]);
            }
            deafness(reception.heartbeat(svc.name, received, std::chrono::steady_clock::now()));
        }
        if (svc.lost) {
            svc.lost = false;
            spdlog::info("{}: detector {} is back", me, svc.name);
            core.on_detector(svc.name, svc.vehicles, false, lost_faults, out);
        }
        // A restarted service has a new writer: it clears what its old one left.
        for (auto& [handle, other] : services) {
            if (handle != meta.publication && other.name == svc.name && other.lost) {
                other.lost = false;
                core.on_detector(other.name, other.vehicles, false, lost_faults, out);
            }
        }
        d = take();
        lock.unlock();
        publish(d.lost, d.commands, d.fleet);
    };
    const auto on_liveliness = [&](const dds::LivelinessChange& c) {
        std::unique_lock lock(mutex);
        const auto found = services.find(c.publication);
        if (found == services.end() || c.alive || found->second.lost) {
            return;
        }
        found->second.lost = true;
        reception.forget(found->second.name);
        spdlog::warn(
            "{}: detector {} lost (no heartbeat within its lease); raising detector_lost for {} "
            "vehicle(s)",
            me, found->second.name, found->second.vehicles.size());
        core.on_detector(found->second.name, found->second.vehicles, true, lost_faults, out);
        Decided d = take();
        lock.unlock();
        publish(d.lost, d.commands, d.fleet);
    };
    const auto on_operator = [&](msg::OperatorRequest&& r, const dds::SampleMeta&) {
        Decided d;
        std::string refused;
        {
            std::lock_guard lock(mutex);
            if (warm) {
                core.on_operator(r, lost_faults, out, &refused);
            } else {
                refused = "still reading the fault history";
            }
            d = take();
        }
        const std::string_view action = wire::name(r.action());
        if (refused.empty()) {
            spdlog::warn("{}: operator {} ({}) asks {} for {}", me, r.who().c_str(),
                         r.source().c_str(), action, r.vehicle().c_str());
        } else {
            spdlog::warn("{}: operator {} ({}) asks {} for {}: nothing to do, {}", me,
                         r.who().c_str(), r.source().c_str(), action, r.vehicle().c_str(), refused);
        }
        publish(d.lost, d.commands, d.fleet);
    };
    // A step of the core once warm, and what it decided published after the lock.
    const auto when_warm = [&](auto&& step) {
        Decided d;
        {
            std::lock_guard lock(mutex);
            if (!warm) {
                return;
            }
            step();
            d = take();
        }
        publish(d.lost, d.commands, d.fleet);
    };
    const auto on_link = [&](msg::LinkStatus&& l, const dds::SampleMeta& meta) {
        // The gateway a silence is blamed on: the participant that published the status.
        const std::string gateway = participant->participant_of(meta.publication);
        when_warm([&] { core.on_link(l, gateway, out); });
    };
    // The link reader's deadline is `cfguard watch`'s and the dashboard's: silent alike.
    const auto on_link_silence = [&](const std::string& vehicle, bool silent) {
        when_warm([&] { core.on_link_silence(vehicle, silent, out); });
    };
    auto fault_reader = require(
        participant->reader<msg::FaultEvent>(dds::topic::kFault, "fault_reader", on_fault), ok);
    auto state_reader =
        require(participant->reader<msg::State>(dds::topic::kState, "state_reader", on_state), ok);
    auto beat_reader =
        require(participant->reader<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_reader",
                                                    on_heartbeat, on_liveliness),
                ok);
    auto operator_reader = require(participant->reader<msg::OperatorRequest>(
                                       dds::topic::kOperator, "operator_reader", on_operator),
                                   ok);
    auto link_reader = require(participant->reader<msg::LinkStatus>(
                                   dds::topic::kLink, "link_reader", on_link, {}, on_link_silence),
                               ok);
    if (!ok) {
        return 2;
    }
    install_stop_handlers();
    spdlog::info("{}: running{}", me, shadow ? " in shadow mode (overrides are not executed)" : "");

    std::optional<std::chrono::steady_clock::time_point> matched_since;
    while (!stop_requested().load()) {
        std::this_thread::sleep_for(10ms);
        const auto now = std::chrono::steady_clock::now();
        // Warm once the history had time to arrive: the warm-up has passed and a fault writer
        // has been matched for half of it (its durable history follows the match; a busy
        // machine may take long to discover the writer and then to deliver), or three warm-ups
        // have passed without any (a lab whose detectors are not up yet).
        const auto elapsed = now - started;
        const auto warmup = std::chrono::milliseconds(warmup_ms);
        if (fault_reader->matched() > 0) {
            matched_since = matched_since.value_or(now);
        }
        const bool history_source = matched_since && now - *matched_since >= warmup / 2;
        {
            std::lock_guard lock(mutex);
            if (!warm && elapsed >= warmup && (history_source || elapsed >= 3 * warmup)) {
                warm = true;
                spdlog::info("{}: {} fault events read from the durable history; deciding", me,
                             recovered);
            }
        }
        {
            Decided d;
            {
                std::lock_guard lock(mutex);
                if (warm) {
                    deafness(reception.check(now));
                    core.advance_fleet(out);
                }
                d = take();
            }
            publish(d.lost, d.commands, d.fleet);
        }
        if (beat.due(now)) {  // outside the lock: our own heartbeat reader gets it
            beat.beat(now);
        }
    }
    fault_reader.reset();
    state_reader.reset();
    beat_reader.reset();
    operator_reader.reset();
    link_reader.reset();
    commands.reset();
    fleet_writer.reset();
    writers.faults.reset();
    beat.close();
    spdlog::info("{}: stopped", me);
    return 0;
}

}  // namespace cfguard::svc
