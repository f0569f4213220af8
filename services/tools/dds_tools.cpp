// SPDX-License-Identifier: Apache-2.0
#include "dds_tools.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <set>
#include <thread>
#include <vector>

#include "msg_json.hpp"

namespace cfguard::svc {

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

struct TopicName {
    const char* short_name;
    const char* full;
};
constexpr TopicName kTopics[] = {
    {"state", dds::topic::kState},
    {"innovation", dds::topic::kInnovation},
    {"imu", dds::topic::kImu},
    {"decks", dds::topic::kDecks},
    {"values", dds::topic::kValues},
    {"link", dds::topic::kLink},
    {"capability", dds::topic::kCapability},
    {"fault", dds::topic::kFault},
    {"fleet", dds::topic::kFleet},
    {"unbalance", dds::topic::kUnbalance},
    {"residual", dds::topic::kResidualHealth},
    {"heartbeat", dds::topic::kHeartbeat},
    {"override", dds::topic::kOverride},
    {"ack", dds::topic::kAck},
    {"operator", dds::topic::kOperator},
};

const char* profile_of(const std::string& full) {
    if (full == dds::topic::kUnbalance || full == dds::topic::kResidualHealth) {
        return "health_reader";
    }
    if (full == dds::topic::kFleet) {
        return "fault_reader";  // the fault events' QoS
    }
    static std::map<std::string, std::string> profiles;
    for (const auto& t : kTopics) {
        profiles.try_emplace(t.full, std::string(t.short_name) + "_reader");
    }
    return profiles.at(full).c_str();
}

std::unique_ptr<dds::Participant> participant_for(dds::ParticipantOptions o, const char* service,
                                                  std::ostream& err) {
    o.service = service;
    auto p = dds::Participant::create(o);
    if (auto* e = std::get_if<std::string>(&p)) {
        err << "cfguard: " << *e << '\n';
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<dds::Participant>>(p));
}

/// Whether a sample is about `vehicle`: its key, or a common cause that covers it.
bool about(const json& j, const std::string& vehicle) {
    if (const auto covered = j.find("covered"); covered != j.end() && covered->is_array()) {
        return std::any_of(covered->begin(), covered->end(), [&](const json& e) {
            return e.value("vehicle", std::string()) == vehicle;
        });
    }
    return j.value("vehicle", std::string()) == vehicle;
}

template <class T>
int echo_typed(dds::Participant& p, const EchoOptions& o, const std::string& topic,
               std::ostream& out, std::ostream& err, const std::atomic<bool>& stop) {
    std::mutex m;
    std::size_t printed = 0;
    auto reader = p.reader<T>(topic, profile_of(topic), [&](T&& sample, const dds::SampleMeta&) {
        json j = to_json(sample);
        if (!o.vehicle.empty() && !about(j, o.vehicle)) {
            return;
        }
        std::lock_guard lock(m);
        if (o.count > 0 && printed >= o.count) {
            return;
        }
        out << json_text(j) << '\n';
        out.flush();
        ++printed;
    });
    if (auto* e = std::get_if<std::string>(&reader)) {
        err << "cfguard echo: " << *e << '\n';
        return 1;
    }
    const auto start = std::chrono::steady_clock::now();
    while (!stop.load()) {
        {
            std::lock_guard lock(m);
            if (o.count > 0 && printed >= o.count) {
                break;
            }
        }
        if (o.duration_s > 0.0 && std::chrono::steady_clock::now() - start >=
                                      std::chrono::duration<double>(o.duration_s)) {
            break;
        }
        std::this_thread::sleep_for(20ms);
    }
    return 0;
}

}  // namespace

std::optional<std::string> resolve_topic(const std::string& name) {
    for (const auto& t : kTopics) {
        if (name == t.short_name || name == t.full) {
            return std::string(t.full);
        }
    }
    return std::nullopt;
}

int run_echo(const EchoOptions& o, std::ostream& out, std::ostream& err,
             const std::atomic<bool>& stop) {
    const auto topic = resolve_topic(o.topic);
    if (!topic) {
        err << "cfguard echo: unknown topic '" << o.topic << "'; one of:";
        for (const auto& t : kTopics) {
            err << ' ' << t.short_name;
        }
        err << " (or the full cfguard/... name)\n";
        return 2;
    }
    auto p = participant_for(o.dds, "cfguard-echo", err);
    if (!p) {
        return 1;
    }
    const std::string& t = *topic;
    if (t == dds::topic::kState) return echo_typed<msg::State>(*p, o, t, out, err, stop);
    if (t == dds::topic::kInnovation)
        return echo_typed<msg::InnovationBatch>(*p, o, t, out, err, stop);
    if (t == dds::topic::kImu) return echo_typed<msg::ImuBatch>(*p, o, t, out, err, stop);
    if (t == dds::topic::kDecks) return echo_typed<msg::Decks>(*p, o, t, out, err, stop);
    if (t == dds::topic::kValues) return echo_typed<msg::NamedValues>(*p, o, t, out, err, stop);
    if (t == dds::topic::kLink) return echo_typed<msg::LinkStatus>(*p, o, t, out, err, stop);
    if (t == dds::topic::kCapability) return echo_typed<msg::Capability>(*p, o, t, out, err, stop);
    if (t == dds::topic::kFault) return echo_typed<msg::FaultEvent>(*p, o, t, out, err, stop);
    if (t == dds::topic::kFleet) return echo_typed<msg::FleetFault>(*p, o, t, out, err, stop);
    if (t == dds::topic::kUnbalance)
        return echo_typed<msg::UnbalanceHealth>(*p, o, t, out, err, stop);
    if (t == dds::topic::kResidualHealth)
        return echo_typed<msg::ResidualHealth>(*p, o, t, out, err, stop);
    if (t == dds::topic::kHeartbeat) return echo_typed<msg::Heartbeat>(*p, o, t, out, err, stop);
    if (t == dds::topic::kOverride)
        return echo_typed<msg::OverrideCommand>(*p, o, t, out, err, stop);
    if (t == dds::topic::kOperator)
        return echo_typed<msg::OperatorRequest>(*p, o, t, out, err, stop);
    return echo_typed<msg::OverrideAck>(*p, o, t, out, err, stop);
}

namespace {

double ms_between(std::uint64_t a, std::uint64_t b) {
    return a == 0 || b == 0 || b < a ? -1.0 : static_cast<double>(b - a) / 1e6;
}

std::string fmt(const char* format, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}

/// What a vehicle's firmware lets cfguard see, in lines for a person: identity, each detector
/// grouped by coverage with the reason of what is not live, and the missing variables.
std::vector<std::string> describe(const msg::Capability& c) {
    std::vector<std::string> lines;
    const std::string device = c.device().size() == 0 ? "unnamed device" : c.device().c_str();
    const std::string firmware = c.firmware().size() == 0 ? "?" : c.firmware().c_str();
    lines.push_back(device + ", firmware " + firmware + ", protocol " +
                    std::to_string(c.protocol_version()) + ", " +
                    (c.extension() > 0 ? "cfguard extension v" + std::to_string(c.extension())
                                       : std::string("stock firmware")) +
                    "; decks at boot: " + (c.decks().size() == 0 ? "none" : c.decks().c_str()) +
                    fmt("; %.0f log packets/s", c.log_packets_per_s()));
    std::string live;
    for (const auto& d : c.detectors()) {
        if (d.coverage() == msg::COVERAGE_LIVE) {
            live += (live.empty() ? "" : ", ") + std::string(d.name().c_str());
        }
    }
    lines.push_back("live: " + (live.empty() ? std::string("nothing") : live));
    for (const auto& d : c.detectors()) {
        if (d.coverage() != msg::COVERAGE_LIVE) {
            lines.push_back(std::string(wire::name(d.coverage())) + ": " + d.name().c_str() + " (" +
                            d.detail().c_str() + ")");
        }
    }
    if (!c.missing().empty()) {
        std::string missing;
        for (const auto& m : c.missing()) {
            missing += (missing.empty() ? "" : ", ") + std::string(m.name().c_str());
        }
        lines.push_back("not in its log: " + missing);
    }
    return lines;
}

}  // namespace

std::string watch_status_line(const std::string& name, const WatchVehicle& v, double t_s) {
    std::string active;
    for (const auto& [kind, on] : v.faults) {
        if (on) {
            active += (active.empty() ? "" : ",") + kind;
        }
    }
    const auto no_positions_s = [&] {
        return static_cast<double>(v.t_us - *v.positions_lost_t_us) / 1e6;
    };
    std::string where;
    if (v.landed_t_us) {
        where = fmt(v.touchdown_estimated ? "at ~(%.2f, " : "at (%.2f, ",
                    static_cast<double>(v.touchdown[0])) +
                fmt("%.2f) m", static_cast<double>(v.touchdown[1]));
    } else if (v.positions_lost_t_us) {
        where = fmt("z ~%.2f m", static_cast<double>(v.z)) +
                fmt(" (no positions %.0f s)", no_positions_s());
    } else {
        where = fmt("z %5.2f m", static_cast<double>(v.z));
    }
    std::string extra;
    if (v.quality >= 0.0f) {
        extra += fmt("  link %.0f %%", 100.0 * static_cast<double>(v.quality));
        if (!std::isnan(v.rssi_dbm)) {
            extra += fmt(" %.0f dBm", static_cast<double>(v.rssi_dbm));
        }
        if (v.up_pps >= 0.0) {
            extra += fmt(" %.0f", v.up_pps) + fmt("/%.0f pkt/s", v.down_pps);
        }
    }
    if (v.client) {
        extra += v.client_held > 0 ? "  client (" + std::to_string(v.client_held) + " held)"
                                   : "  client";
    }
    char line[320];
    std::snprintf(line, sizeof line, "%6.1f s  %-11s %-9s %s  faults %-14s action %s (%s)%s", t_s,
                  name.c_str(),
                  v.silent        ? "SILENT"
                  : !v.link_up    ? "no-link"
                  : v.landed_t_us ? "landed"
                  : v.flying      ? "flying"
                                  : "ground",
                  where.c_str(), active.empty() ? "-" : active.c_str(), v.action.c_str(),
                  v.phase.c_str(), extra.c_str());
    return line;
}

int run_watch(const WatchOptions& o, std::ostream& out, std::ostream& err,
              const std::atomic<bool>& stop) {
    auto p = participant_for(o.dds, "cfguard-watch", err);
    if (!p) {
        return 1;
    }
    std::mutex m;
    std::map<std::string, WatchVehicle> vehicles;
    auto states = p->reader<msg::State>(
        dds::topic::kState, "state_reader", [&](msg::State&& s, const dds::SampleMeta&) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[s.vehicle().c_str()];
            v.t_us = s.t_us();
            v.x = s.pos_m()[0];
            v.y = s.pos_m()[1];
            v.z = s.pos_m()[2];
            if (v.flying && !s.flying() && !v.landed_t_us) {
                v.landed_t_us = s.t_us();
                v.touchdown = {v.x, v.y};
                v.touchdown_estimated = v.positions_lost_t_us.has_value();
                v.timeline.push_back({s.t_us(), "on the ground"});
            }
            v.flew = v.flew || s.flying();
            v.flying = s.flying();
        });
    // The gateway's link status: a lost radio link says so; a vehicle whose gateway falls
    // silent misses the link profile's deadline.
    auto links = p->reader<msg::LinkStatus>(
        dds::topic::kLink, "link_reader",
        [&](msg::LinkStatus&& l, const dds::SampleMeta& meta) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[l.vehicle().c_str()];
            if (v.link_status_ns > 0 && meta.source_ns > v.link_status_ns &&
                l.packets_up() >= v.packets_up && l.packets_down() >= v.packets_down) {
                const double dt = static_cast<double>(meta.source_ns - v.link_status_ns) / 1e9;
                v.up_pps = static_cast<double>(l.packets_up() - v.packets_up) / dt;
                v.down_pps = static_cast<double>(l.packets_down() - v.packets_down) / dt;
            }
            v.link_status_ns = meta.source_ns;
            v.packets_up = l.packets_up();
            v.packets_down = l.packets_down();
            if (v.link_up && !l.connected()) {
                v.timeline.push_back({v.t_us, "radio link lost"});
            }
            v.link_up = l.connected();
            if (l.client_attached() != v.client) {
                v.timeline.push_back({v.t_us, l.client_attached()
                                                  ? "client attached through the relay (udp port " +
                                                        std::to_string(l.relay_port()) + ")"
                                                  : "relay client gone"});
            }
            v.client = l.client_attached();
            v.quality = l.quality();
            v.rssi_dbm = l.rssi_dbm();
            v.client_seen = v.client_seen || v.client;
            v.client_held = l.client_held();
        },
        {},
        [&](const std::string& vehicle, bool silent) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[vehicle];
            v.silent = silent;
            v.silences += silent ? 1 : 0;
            v.timeline.push_back({v.t_us, silent ? "gateway silent (no link status within the "
                                                   "deadline)"
                                                 : "gateway heard again"});
        });
    // Printed as it comes: at each connect, what this vehicle's detection can see.
    auto capabilities = p->reader<msg::Capability>(
        dds::topic::kCapability, "capability_reader",
        [&](msg::Capability&& c, const dds::SampleMeta&) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[c.vehicle().c_str()];
            if (v.capability && v.capability->connected_ns() == c.connected_ns()) {
                return;
            }
            for (const auto& line : describe(c)) {
                out << "         " << c.vehicle().c_str() << ": " << line << '\n';
            }
            out.flush();
            v.capability = std::move(c);
        });
    auto faults = p->reader<msg::FaultEvent>(
        dds::topic::kFault, "fault_reader", [&](msg::FaultEvent&& f, const dds::SampleMeta&) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[f.vehicle().c_str()];
            const std::string kind = f.kind().c_str();
            v.faults[kind] = f.active();
            if (std::string(f.detector().c_str()) == "outage") {
                // The estimate goes on without positions: printed as one from here on.
                if (f.active() && !v.positions_lost_t_us) {
                    v.positions_lost_t_us = f.t_us();
                } else if (!f.active()) {
                    v.positions_lost_t_us.reset();
                }
            }
            if (f.active()) {
                v.fault_kinds_seen.push_back(kind);
            }
            v.timeline.push_back({f.t_us(), "fault " + kind + " " +
                                                (f.active() ? "active" : "cleared") + " (" +
                                                f.detector().c_str() + ", " + f.channel().c_str() +
                                                fmt(", statistic %.3g", f.statistic()) +
                                                fmt(" > %.3g)", f.threshold())});
        });
    auto commands = p->reader<msg::OverrideCommand>(
        dds::topic::kOverride, "override_reader",
        [&](msg::OverrideCommand&& c, const dds::SampleMeta&) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[c.vehicle().c_str()];
            v.action = wire::name(c.action());
            v.phase = c.phase().c_str();
            v.actions.push_back(v.action);
            v.command_t_us = c.t_us();
            v.timeline.push_back({c.t_us(), std::string("action ") + v.action + " (" +
                                                c.reason().c_str() + "), phase " + v.phase +
                                                (c.shadow() ? " [shadow]" : "")});
        });
    auto acks = p->reader<msg::OverrideAck>(
        dds::topic::kAck, "ack_reader", [&](msg::OverrideAck&& a, const dds::SampleMeta&) {
            std::lock_guard lock(m);
            WatchVehicle& v = vehicles[a.vehicle().c_str()];
            const auto& h = a.hops();
            const double d2s = ms_between(h.detected_ns(), h.override_sent_ns());
            const double t2a = ms_between(h.telemetry_received_ns(), h.acked_ns());
            if (std::string(a.via().c_str()) == "extension") {
                if (d2s >= 0) {
                    v.detect_to_sent_ms.push_back(d2s);
                }
                if (t2a >= 0) {
                    v.telemetry_to_acked_ms.push_back(t2a);
                }
                v.timeline.push_back(
                    {v.command_t_us,
                     "override " + std::string(wire::name(a.status())) + " by the vehicle" +
                         (d2s >= 0 ? fmt(": detection to override sent %.1f ms", d2s) : "") +
                         (t2a >= 0 ? fmt(", telemetry to ack %.1f ms", t2a) : "")});
            }
        });
    for (const auto* e :
         {std::get_if<std::string>(&states), std::get_if<std::string>(&links),
          std::get_if<std::string>(&capabilities), std::get_if<std::string>(&faults),
          std::get_if<std::string>(&commands), std::get_if<std::string>(&acks)}) {
        if (e != nullptr) {
            err << "cfguard watch: " << *e << '\n';
            return 1;
        }
    }
    const auto start = std::chrono::steady_clock::now();
    auto next = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(o.interval_s));
    while (!stop.load()) {
        const auto now = std::chrono::steady_clock::now();
        if (o.duration_s > 0.0 && now - start >= std::chrono::duration<double>(o.duration_s)) {
            break;
        }
        if (now >= next) {
            std::lock_guard lock(m);
            const double t = std::chrono::duration<double>(now - start).count();
            for (const auto& [name, v] : vehicles) {
                out << watch_status_line(name, v, t) << '\n';
            }
            out.flush();
            next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(o.interval_s));
        }
        std::this_thread::sleep_for(20ms);
    }
    // Stop the readers before reading what they filled.
    states = std::string();
    links = std::string();
    capabilities = std::string();
    faults = std::string();
    commands = std::string();
    acks = std::string();
    json summary = json::object();
    out << "\nTimeline (vehicle time)\n";
    for (auto& [name, v] : vehicles) {
        out << name << ":\n";
        std::stable_sort(v.timeline.begin(), v.timeline.end(),
                         [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
        if (v.timeline.empty()) {
            out << "  no fault, no action\n";
        }
        for (const auto& e : v.timeline) {
            out << fmt("  %7.2f s  ", static_cast<double>(e.t_us) / 1e6) << e.text << '\n';
        }
        json j = {{"flew", v.flew},
                  {"landed", v.landed_t_us.has_value()},
                  {"faults", v.fault_kinds_seen},
                  {"actions", v.actions},
                  {"silences", v.silences},
                  {"relay_client", v.client_seen},
                  {"client_held", v.client_held},
                  {"detect_to_override_sent_ms", v.detect_to_sent_ms},
                  {"telemetry_to_ack_ms", v.telemetry_to_acked_ms}};
        if (v.landed_t_us) {
            j["landed_t_s"] = static_cast<double>(*v.landed_t_us) / 1e6;
        }
        if (v.capability) {
            j["capability"] = to_json(*v.capability);
        }
        summary[name] = std::move(j);
    }
    if (!o.json_path.empty()) {
        std::ofstream f(o.json_path, std::ios::trunc);
        f << json_text(json{{"vehicles", summary}}, 2) << '\n';
        if (!f) {
            err << "cfguard watch: cannot write " << o.json_path << '\n';
            return 1;
        }
    }
    return 0;
}

namespace {

/// Samples of one topic counted by `cfguard topics`.
struct Tally {
    std::mutex mutex;
    std::uint64_t samples = 0;
    std::int64_t first_ns = 0;
    std::int64_t last_ns = 0;
    std::set<std::string> vehicles;
    bool keyed = false;  // the type has a vehicle
};

template <class T>
std::optional<std::string> count_typed(dds::Participant& p, const std::string& topic, Tally& t,
                                       std::int64_t since_ns,
                                       std::vector<std::shared_ptr<void>>& keep) {
    t.keyed = requires(T & x) { x.vehicle(); };
    auto reader =
        p.reader<T>(topic, profile_of(topic), [&t, since_ns](T&& s, const dds::SampleMeta& m) {
            if (m.source_ns < since_ns) {
                return;  // durable history written before we listened
            }
            const std::lock_guard lock(t.mutex);
            if (t.samples == 0) {
                t.first_ns = m.source_ns;
            }
            t.last_ns = std::max(t.last_ns, m.source_ns);
            ++t.samples;
            if constexpr (requires { s.vehicle(); }) {
                t.vehicles.insert(s.vehicle().c_str());
            }
        });
    if (auto* e = std::get_if<std::string>(&reader)) {
        return *e;
    }
    keep.push_back(std::shared_ptr<void>(std::move(std::get<0>(reader))));
    return std::nullopt;
}

std::optional<std::string> count_topic(dds::Participant& p, const std::string& t, Tally& tally,
                                       std::int64_t since,
                                       std::vector<std::shared_ptr<void>>& keep) {
    if (t == dds::topic::kState) return count_typed<msg::State>(p, t, tally, since, keep);
    if (t == dds::topic::kInnovation)
        return count_typed<msg::InnovationBatch>(p, t, tally, since, keep);
    if (t == dds::topic::kImu) return count_typed<msg::ImuBatch>(p, t, tally, since, keep);
    if (t == dds::topic::kDecks) return count_typed<msg::Decks>(p, t, tally, since, keep);
    if (t == dds::topic::kValues) return count_typed<msg::NamedValues>(p, t, tally, since, keep);
    if (t == dds::topic::kLink) return count_typed<msg::LinkStatus>(p, t, tally, since, keep);
    if (t == dds::topic::kCapability) return count_typed<msg::Capability>(p, t, tally, since, keep);
    if (t == dds::topic::kFault) return count_typed<msg::FaultEvent>(p, t, tally, since, keep);
    if (t == dds::topic::kFleet) return count_typed<msg::FleetFault>(p, t, tally, since, keep);
    if (t == dds::topic::kUnbalance)
        return count_typed<msg::UnbalanceHealth>(p, t, tally, since, keep);
    if (t == dds::topic::kResidualHealth)
        return count_typed<msg::ResidualHealth>(p, t, tally, since, keep);
    if (t == dds::topic::kHeartbeat) return count_typed<msg::Heartbeat>(p, t, tally, since, keep);
    if (t == dds::topic::kOverride)
        return count_typed<msg::OverrideCommand>(p, t, tally, since, keep);
    if (t == dds::topic::kOperator)
        return count_typed<msg::OperatorRequest>(p, t, tally, since, keep);
    return count_typed<msg::OverrideAck>(p, t, tally, since, keep);
}

std::string joined(const std::set<std::string>& names) {
    std::string s;
    for (const auto& n : names) {
        s += (s.empty() ? "" : ", ") + n;
    }
    return s.empty() ? "-" : s;
}

}  // namespace

int run_discovery_server(const DiscoveryServerOptions& o, std::ostream& out, std::ostream& err,
                         const std::atomic<bool>& stop) {
    dds::ParticipantOptions po = o.dds;
    po.serve_discovery = dds::ParticipantOptions::Server{o.id, o.listen};
    po.discovery_servers.clear();  // a server of its own, not a client of others
    po.track_discovery = true;
    auto p = participant_for(po, "cfguard-discovery", err);
    if (!p) {
        return 2;
    }
    out << "cfguard discovery-server: server " << o.id << " listening on udp://" << o.listen
        << "; clients use --discovery-server or CFGUARD_DISCOVERY_SERVER with "
        << std::string(static_cast<std::size_t>(o.id), ';') << o.listen << std::endl;
    // By GUID prefix: two instances of a tool on one host share their name.
    std::map<std::string, std::string> known;
    const auto label = [](const std::string& id, const std::string& name) {
        return name.empty() ? id : name + " (" + id + ")";
    };
    const auto start = std::chrono::steady_clock::now();
    while (!stop.load() &&
           (o.duration_s <= 0.0 || std::chrono::steady_clock::now() - start <
                                       std::chrono::duration<double>(o.duration_s))) {
        std::map<std::string, std::string> now;
        for (auto& d : p->participants()) {
            now.emplace(std::move(d.id), std::move(d.name));
        }
        for (const auto& [id, name] : now) {
            if (!known.contains(id)) {
                out << "cfguard discovery-server: joined: " << label(id, name) << " (" << now.size()
                    << " participants)" << std::endl;
            }
        }
        for (const auto& [id, name] : known) {
            if (!now.contains(id)) {
                out << "cfguard discovery-server: left: " << label(id, name) << " (" << now.size()
                    << " participants)" << std::endl;
            }
        }
        known = std::move(now);
        std::this_thread::sleep_for(200ms);
    }
    return 0;
}

int run_topics(const TopicsOptions& o, std::ostream& out, std::ostream& err,
               const std::atomic<bool>& stop) {
    dds::ParticipantOptions po = o.dds;
    po.track_discovery = true;
    po.count_udp_datagrams = true;
    auto p = participant_for(po, "cfguard-topics", err);
    if (!p) {
        return 1;
    }
    const auto since = static_cast<std::int64_t>(dds::now_ns());
    std::map<std::string, Tally> tallies;  // cfguard's topics
    std::vector<std::shared_ptr<void>> readers;
    for (const auto& t : kTopics) {
        if (auto e = count_topic(*p, t.full, tallies[t.full], since, readers)) {
            err << "cfguard topics: " << *e << '\n';
            return 1;
        }
    }
    // Every vehicle's capability, the durable history included: what its detection sees.
    std::mutex capability_mutex;
    std::map<std::string, msg::Capability> capabilities;
    auto capability_reader =
        p->reader<msg::Capability>(dds::topic::kCapability, "capability_reader",
                                   [&](msg::Capability&& c, const dds::SampleMeta&) {
                                       const std::lock_guard lock(capability_mutex);
                                       capabilities[c.vehicle().c_str()] = std::move(c);
                                   });
    if (auto* e = std::get_if<std::string>(&capability_reader)) {
        err << "cfguard topics: " << *e << '\n';
        return 1;
    }
    err << "cfguard topics: listening on DDS domain " << p->domain() << " for " << o.duration_s
        << " s\n";
    const auto start = std::chrono::steady_clock::now();
    while (!stop.load() &&
           std::chrono::steady_clock::now() - start < std::chrono::duration<double>(o.duration_s)) {
        std::this_thread::sleep_for(20ms);
    }
    const std::uint64_t datagrams = p->counters().udp_datagrams_received.load();
    struct Row {
        std::string type;
        std::set<std::string> writers;
        std::set<std::string> readers;
    };
    std::map<std::string, Row> rows;
    for (const auto& e : p->discovered()) {
        Row& r = rows[e.topic];
        r.type = e.type;
        (e.writer ? r.writers : r.readers).insert(e.participant);
    }
    readers.clear();  // no more callbacks into the tallies
    capability_reader = std::string();
    std::uint64_t samples = 0;
    for (const auto& [topic, t] : tallies) {
        samples += t.samples;
    }
    json doc = {{"domain", p->domain()},
                {"duration_s", o.duration_s},
                {"samples", samples},
                {"udp_datagrams", p->counts_udp() ? json(datagrams) : json(nullptr)},
                {"topics", json::array()}};
    for (const auto& [topic, row] : rows) {
        json j = {{"topic", topic},
                  {"type", row.type},
                  {"writers", std::vector<std::string>(row.writers.begin(), row.writers.end())},
                  {"readers", std::vector<std::string>(row.readers.begin(), row.readers.end())}};
        if (const auto t = tallies.find(topic); t != tallies.end()) {
            const Tally& c = t->second;
            const double span_s = static_cast<double>(c.last_ns - c.first_ns) / 1e9;
            j["samples"] = c.samples;
            j["rate_hz"] =
                c.samples >= 2 && span_s > 0.0 ? static_cast<double>(c.samples - 1) / span_s : 0.0;
            if (c.keyed) {
                j["vehicles"] = c.vehicles.size();
            }
        }
        doc["topics"].push_back(std::move(j));
    }
    doc["vehicles"] = json::object();
    for (const auto& [name, c] : capabilities) {
        doc["vehicles"][name] = to_json(c);
    }
    if (o.json) {
        out << json_text(doc, 2) << '\n';
    } else {
        char line[256];
        std::snprintf(line, sizeof line, "%-32s %-28s %7s %7s %10s %8s\n", "topic", "type",
                      "writers", "readers", "samples/s", "vehicles");
        out << line;
        for (const auto& j : doc["topics"]) {
            const std::string rate =
                j.contains("rate_hz") ? fmt("%.1f", j["rate_hz"].get<double>()) : "-";
            const std::string vehicles =
                j.contains("vehicles") ? std::to_string(j["vehicles"].get<std::size_t>()) : "-";
            std::snprintf(line, sizeof line, "%-32s %-28s %7zu %7zu %10s %8s\n",
                          j["topic"].get<std::string>().c_str(),
                          j["type"].get<std::string>().c_str(), j["writers"].size(),
                          j["readers"].size(), rate.c_str(), vehicles.c_str());
            out << line;
            const Row& r = rows.at(j["topic"].get<std::string>());
            out << "    writers: " << joined(r.writers) << "\n    readers: " << joined(r.readers)
                << '\n';
        }
        for (const auto& [name, c] : capabilities) {
            out << "vehicle " << name << ":\n";
            for (const auto& text : describe(c)) {
                out << "    " << text << '\n';
            }
        }
        // UDP carries discovery, and the data of other hosts and of participants without
        // shared memory; between cfguard's processes on one host the data should not need it.
        if (p->counts_udp()) {
            out << "received " << samples << " samples of cfguard topics and " << datagrams
                << " UDP datagrams (discovery included)";
            if (samples >= 100 && datagrams * 10 < samples) {
                out << ": the data came over shared memory";
            }
        } else {
            out << "received " << samples
                << " samples of cfguard topics (UDP not counted: the participant profile has "
                   "no UDPv4 transport of its own)";
        }
        out << '\n';
    }
    if (rows.empty()) {
        err << "cfguard topics: nothing discovered on DDS domain " << p->domain() << " in "
            << o.duration_s
            << " s: nothing running there, or on another domain, partition or transport\n";
        return 1;
    }
    return 0;
}

}  // namespace cfguard::svc
