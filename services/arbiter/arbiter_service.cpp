// SPDX-License-Identifier: Apache-2.0
#include "arbiter_service.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>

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

std::uint32_t clamp_ms(std::int64_t ms) {
    return static_cast<std::uint32_t>(std::clamp<std::int64_t>(ms, 0, 0xFFFFFFFF));
}

}  // namespace

std::uint32_t next_sequence(std::uint32_t last, std::uint64_t now_ns) {
    const auto tick = static_cast<std::uint32_t>(now_ns / 10000000u);
    return tick > last ? tick : last + 1;
}

msg::OverrideCommand to_command(const std::string& vehicle, std::int64_t t_us,
                                const core::Decision& d) {
    msg::OverrideCommand c;
    c.vehicle(vehicle);
    c.action(wire::to_wire(d.action));
    wire::put(c.reason(), d.reason);
    c.phase(std::string(core::kPhaseNames[static_cast<std::size_t>(d.phase)]));
    c.levelout(wire::to_wire(d.plan.levelout));
    c.descent(wire::to_wire(d.plan.descent));
    c.levelout_timeout_ms(clamp_ms(d.plan.levelout_timeout_ms));
    c.descent_timeout_ms(clamp_ms(d.plan.descent_timeout_ms));
    c.hover_thrust(static_cast<float>(d.plan.hover_thrust.value_or(0.0)));
    c.t_us(t_us);
    wire::put(c.rule(), d.reason.empty() ? "" : ("actions." + d.reason));
    return c;
}

ArbiterCore::ArbiterCore(const core::ArbiterConfig& config, std::string source, bool shadow)
    : bank_(config), source_(std::move(source)), shadow_(shadow) {}

void ArbiterCore::emit(const std::vector<core::ArbiterBank::Output>& outputs,
                       std::vector<msg::OverrideCommand>& out) {
    for (const auto& o : outputs) {
        const std::string vehicle(o.vehicle);
        msg::OverrideCommand c = to_command(vehicle, o.t_us, o.decision);
        const std::uint64_t now = dds::now_ns();
        std::uint32_t& last = last_seq_[vehicle];
        last = next_sequence(last, now);
        c.seq(last);
        c.shadow(shadow_);
        const auto& causes = causes_[vehicle];
        if (const auto found = causes.find(o.decision.reason); found != causes.end()) {
            c.detector(found->second.detector());
            c.statistic(found->second.statistic());
            c.threshold(found->second.threshold());
            c.hops(found->second.hops());
        }
        c.hops().arbitrated_ns(now);
        out.push_back(std::move(c));
    }
}

void ArbiterCore::on_fault(const msg::FaultEvent& f, std::vector<msg::OverrideCommand>& out) {
    const std::string vehicle = f.vehicle().c_str();
    const std::string kind = f.kind().c_str();
    std::int64_t& last = last_t_us_[vehicle];
    last = std::max(last, f.t_us());
    if (f.active()) {
        causes_[vehicle][kind] = f;
    }
    scratch_.clear();
    bank_.process_fault(last, vehicle, kind, f.active(), scratch_);
    emit(scratch_, out);
}

void ArbiterCore::on_state(const msg::State& s, std::vector<msg::OverrideCommand>& out) {
    const std::string vehicle = s.vehicle().c_str();
    std::int64_t& last = last_t_us_[vehicle];
    if (s.t_us() < last) {
        return;  // best-effort telemetry overtaken by a fault decided later
    }
    last = s.t_us();
    core::ArbiterStateSample a;
    a.vel_mps = {s.vel_mps()[0], s.vel_mps()[1], s.vel_mps()[2]};
    a.pos_m = {s.pos_m()[0], s.pos_m()[1], s.pos_m()[2]};
    a.flying = s.flying();
    a.tumbled = s.tumbled();
    a.thrust = s.thrust();
    a.roll_pitch_deg = {s.rpy_deg()[0], s.rpy_deg()[1]};
    scratch_.clear();
    bank_.process_state(last, vehicle, a, scratch_);
    emit(scratch_, out);
    if (const auto found = recovered_.find(vehicle); found != recovered_.end()) {
        const auto faults = std::move(found->second);
        recovered_.erase(found);
        for (auto [kind, f] : faults) {
            if (f.active()) {
                f.t_us(last);
                on_fault(f, out);
            }
        }
    }
}

void ArbiterCore::recover(const msg::FaultEvent& f) {
    recovered_[f.vehicle().c_str()][f.kind().c_str()] = f;
}

void ArbiterCore::on_detector(const std::string& service, const std::vector<std::string>& vehicles,
                              bool lost, std::vector<msg::FaultEvent>& faults,
                              std::vector<msg::OverrideCommand>& out) {
    for (const auto& vehicle : vehicles) {
        const auto key = std::make_pair(service, vehicle);
        if (lost == (lost_.count(key) > 0)) {
            continue;  // no change
        }
        if (lost) {
            lost_.insert(key);
        } else {
            lost_.erase(key);
        }
        // Raised while any service covering the vehicle is lost, cleared when none is.
        bool any = false;
        for (const auto& [s, v] : lost_) {
            any = any || v == vehicle;
        }
        msg::FaultEvent f;
        f.vehicle(vehicle);
        wire::put(f.kind(), core::to_string(core::FaultKind::kDetectorLost));
        f.detector("arbiter");
        wire::put(f.channel(), service);
        wire::put(f.source(), source_);
        f.active(any);
        f.t_us(last_t_us_[vehicle]);
        f.hops().detected_ns(dds::now_ns());
        faults.push_back(f);
        on_fault(f, out);
    }
}

int run_arbiter_service(int argc, char** argv) {
    CLI::App cli{
        "cfguard-arbiter: turns fault events into one severity-ordered action per vehicle "
        "(thesis 4.4, Algorithm 4) and publishes overrides (cfguard/override/command)"};
    ServiceOptions o;
    o.dds.service = "cfguard-arbiter";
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
    ArbiterCore core(config.arbiter, me, shadow);

    bool ok = true;
    auto commands = require(
        participant->writer<msg::OverrideCommand>(dds::topic::kOverride, "override_writer"), ok);
    auto faults =
        require(participant->writer<msg::FaultEvent>(dds::topic::kFault, "fault_writer"), ok);
    auto heartbeat = require(
        participant->writer<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_writer"), ok);
    if (!ok) {
        return 2;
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
    HeartbeatWriter beat(std::move(heartbeat), me, "arbiter", 100ms, started);
    // Written after the lock is released: the arbiter reads its own fault and heartbeat topics,
    // and Fast DDS delivers to a reader of the same participant inside write().
    const auto publish = [&](std::vector<msg::FaultEvent>& lost,
                             std::vector<msg::OverrideCommand>& cmds) {
        for (const auto& f : lost) {
            faults->write(f);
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
    };
    const auto take = [&] {
        Decided d;
        d.lost.swap(lost_faults);
        d.commands.swap(out);
        return d;
    };
    const auto on_fault = [&](msg::FaultEvent&& f, const dds::SampleMeta&) {
        if (f.source() == own.source()) {
            return;  // our own detector_lost, echoed
        }
        Decided d;
        {
            std::lock_guard lock(mutex);
            if (warm) {
                core.on_fault(f, out);
            } else {
                core.recover(f);
                ++recovered;
            }
            d = take();
        }
        publish(d.lost, d.commands);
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
        publish(d.lost, d.commands);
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
        publish(d.lost, d.commands);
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
        publish(d.lost, d.commands);
    };
    auto fault_reader = require(
        participant->reader<msg::FaultEvent>(dds::topic::kFault, "fault_reader", on_fault), ok);
    auto state_reader =
        require(participant->reader<msg::State>(dds::topic::kState, "state_reader", on_state), ok);
    auto beat_reader =
        require(participant->reader<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_reader",
                                                    on_heartbeat, on_liveliness),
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
                }
                d = take();
            }
            publish(d.lost, d.commands);
        }
        if (beat.due(now)) {  // outside the lock: our own heartbeat reader gets it
            beat.beat(now);
        }
    }
    fault_reader.reset();
    state_reader.reset();
    beat_reader.reset();
    commands.reset();
    faults.reset();
    beat.close();
    spdlog::info("{}: stopped", me);
    return 0;
}

}  // namespace cfguard::svc
