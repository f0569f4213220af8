// SPDX-License-Identifier: Apache-2.0
#include "whatif_command.hpp"

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <tuple>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/detector_engine.hpp"
#include "command_io.hpp"
#include "detect_command.hpp"
#include "msg_json.hpp"
#include "recording_input.hpp"

namespace cfguard::svc {
namespace {

using Type = InputRecord::Type;

std::string seconds(std::int64_t t_us) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", static_cast<double>(t_us) / 1e6);
    return buf;
}

const char* kind_name(OutcomeChange::Kind k) {
    switch (k) {
        case OutcomeChange::Kind::kSame:
            return "same";
        case OutcomeChange::Kind::kMoved:
            return "moved";
        case OutcomeChange::Kind::kGained:
            return "gained";
        case OutcomeChange::Kind::kLost:
            return "lost";
    }
    return "?";
}

}  // namespace

std::optional<std::string> decide(const recorder::RecordingReader& reader, const core::Config& c,
                                  const std::string& vehicle, std::vector<Outcome>& out) {
    core::DetectorEngine engine(c.detect);
    core::ArbiterBank arbiter(c.arbiter);
    std::vector<core::DetectionEvent> events;
    std::vector<core::ArbiterBank::Output> decisions;
    const auto record_decisions = [&] {
        for (const auto& d : decisions) {
            out.push_back({std::string(d.vehicle), "action",
                           std::string(core::kActionNames[static_cast<int>(d.decision.action)]) +
                               " (" + d.decision.reason + ") " +
                               std::string(core::kPhaseNames[static_cast<int>(d.decision.phase)]),
                           d.t_us});
        }
        decisions.clear();
    };
    const auto forward = [&] {
        for (const auto& e : events) {
            if (e.type != core::EventType::kFault) {
                continue;
            }
            const std::string kind(core::to_string(e.kind));
            out.push_back({std::string(e.vehicle), "fault",
                           kind + " " + std::string(e.channel) + (e.active ? " start" : " clear"),
                           e.t_us});
            arbiter.process_fault(e.t_us, e.vehicle, kind, e.active, decisions);
            record_decisions();
        }
        events.clear();
    };
    RecordingInputStats stats;
    return for_each_input(
        reader, vehicle, {Type::kState, Type::kUpdate, Type::kDecks, Type::kVar},
        [&](const InputRecord& r) {
            switch (r.type) {
                case Type::kState:
                    engine.process(state_sample(r), events);
                    forward();
                    arbiter.process_state(
                        r.t_us, r.vehicle,
                        {r.vel, r.pos, r.flying, r.tumbled, r.thrust, {r.rpy[0], r.rpy[1]}},
                        decisions);
                    record_decisions();
                    break;
                case Type::kUpdate:
                    engine.process(
                        core::UpdateSample{r.t_us, r.vehicle, r.name, r.innovation, r.variance,
                                           r.nis, r.predicted, station_of(r)},
                        events);
                    forward();
                    break;
                case Type::kDecks:
                    engine.process(core::DeckSample{r.t_us, r.vehicle, r.count}, events);
                    forward();
                    break;
                case Type::kVar:
                    engine.process(core::VarSample{r.t_us, r.vehicle, r.name, r.value}, events);
                    forward();
                    break;
                default:
                    break;
            }
        },
        stats);
}

std::vector<OutcomeChange> compare(const std::vector<Outcome>& base,
                                   const std::vector<Outcome>& other) {
    using Key = std::tuple<std::string, std::string, std::string>;
    std::map<Key, std::vector<const Outcome*>> pending;
    for (const Outcome& o : other) {
        pending[{o.vehicle, o.what, o.detail}].push_back(&o);
    }
    std::map<Key, std::size_t> used;
    std::vector<OutcomeChange> changes;
    for (const Outcome& b : base) {
        const Key key{b.vehicle, b.what, b.detail};
        auto& list = pending[key];
        std::size_t& n = used[key];
        if (n < list.size()) {
            const Outcome& o = *list[n++];
            changes.push_back(
                {o.t_us == b.t_us ? OutcomeChange::Kind::kSame : OutcomeChange::Kind::kMoved, b,
                 o});
        } else {
            changes.push_back({OutcomeChange::Kind::kLost, b, {}});
        }
    }
    for (auto& [key, list] : pending) {
        for (std::size_t i = used[key]; i < list.size(); ++i) {
            changes.push_back({OutcomeChange::Kind::kGained, {}, *list[i]});
        }
    }
    return changes;
}

int run_whatif(const WhatifOptions& o, std::ostream& out, std::ostream& err) {
    auto base_config = load_config(o.base_path);
    auto other_config = load_config(o.config_path);
    for (auto* c : {&base_config, &other_config}) {
        if (const auto* e = std::get_if<std::string>(c)) {
            err << "cfguard whatif: " << *e << "\n";
            return 2;
        }
    }
    auto opened = recorder::RecordingReader::open(o.recording);
    if (auto* e = std::get_if<std::string>(&opened)) {
        err << "cfguard whatif: " << *e << "\n";
        return 1;
    }
    const auto& reader = *std::get<std::unique_ptr<recorder::RecordingReader>>(opened);
    std::vector<Outcome> base;
    std::vector<Outcome> other;
    for (auto [config, outcomes] :
         {std::pair{&base_config, &base}, std::pair{&other_config, &other}}) {
        if (auto error = decide(reader, std::get<core::Config>(*config), o.vehicle, *outcomes)) {
            err << "cfguard whatif: " << o.recording << ": " << *error << "\n";
            return 1;
        }
    }
    const auto changes = compare(base, other);
    std::map<OutcomeChange::Kind, int> counts;
    for (const auto& c : changes) {
        ++counts[c.kind];
    }
    const std::string base_name = o.base_path.empty() ? "built-in defaults" : o.base_path;
    if (o.json) {
        nlohmann::ordered_json j;
        j["recording"] = o.recording;
        j["base"] = base_name;
        j["other"] = o.config_path;
        j["changes"] = nlohmann::ordered_json::array();
        for (const auto& c : changes) {
            const Outcome& x = c.kind == OutcomeChange::Kind::kGained ? c.other : c.base;
            nlohmann::ordered_json e;
            e["change"] = kind_name(c.kind);
            e["vehicle"] = x.vehicle;
            e["what"] = x.what;
            e["detail"] = x.detail;
            if (c.kind != OutcomeChange::Kind::kGained) {
                e["base_t_us"] = c.base.t_us;
            }
            if (c.kind != OutcomeChange::Kind::kLost) {
                e["other_t_us"] = c.other.t_us;
            }
            j["changes"].push_back(std::move(e));
        }
        out << json_text(j, 2) << "\n";
        return 0;
    }
    out << "cfguard whatif " << o.recording << ": " << base_name << " -> " << o.config_path << "\n";
    out << "  " << counts[OutcomeChange::Kind::kSame] << " the same, "
        << counts[OutcomeChange::Kind::kMoved] << " moved, " << counts[OutcomeChange::Kind::kGained]
        << " gained, " << counts[OutcomeChange::Kind::kLost] << " lost (of " << base.size()
        << " outcomes before, " << other.size() << " after)\n";
    for (const auto& c : changes) {
        if (c.kind == OutcomeChange::Kind::kSame) {
            continue;
        }
        const Outcome& x = c.kind == OutcomeChange::Kind::kGained ? c.other : c.base;
        std::string when;
        switch (c.kind) {
            case OutcomeChange::Kind::kMoved: {
                const double d = static_cast<double>(c.other.t_us - c.base.t_us) / 1e6;
                char delta[32];
                std::snprintf(delta, sizeof delta, "%+.3f", d);
                when =
                    seconds(c.base.t_us) + " -> " + seconds(c.other.t_us) + " s (" + delta + " s)";
                break;
            }
            case OutcomeChange::Kind::kGained:
                when = seconds(c.other.t_us) + " s";
                break;
            default:
                when = seconds(c.base.t_us) + " s";
        }
        char line[256];
        std::snprintf(line, sizeof line, "  %-7s %-11s %-6s %-40s %s\n", kind_name(c.kind),
                      x.vehicle.c_str(), x.what.c_str(), x.detail.c_str(), when.c_str());
        out << line;
    }
    return 0;
}

}  // namespace cfguard::svc
