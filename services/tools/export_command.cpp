// SPDX-License-Identifier: Apache-2.0
#include "export_command.hpp"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "cfguard/dds/dds.hpp"
#include "cfguard/recorder/recording.hpp"
#include "msg_json.hpp"
#include "recording_input.hpp"

namespace cfguard::svc {
namespace {

using nlohmann::json;
using Type = InputRecord::Type;

const std::map<std::string, Type> kTypes{{"state", Type::kState}, {"update", Type::kUpdate},
                                         {"imu", Type::kImu},     {"decks", Type::kDecks},
                                         {"var", Type::kVar},     {"fault", Type::kFault}};

template <std::size_t N>
json array_of(const std::array<double, N>& a) {
    json j = json::array();
    for (const double v : a) {
        j.push_back(v);
    }
    return j;
}

/// The JSON line of `cfguard detect` / `arbitrate` / `unbalance` for one record.
std::string to_line(const InputRecord& r) {
    json j;
    j["t_us"] = r.t_us;
    j["vehicle"] = r.vehicle;
    switch (r.type) {
        case Type::kState:
            j["type"] = "state";
            j["vel"] = array_of(r.vel);
            j["pos"] = array_of(r.pos);
            j["flying"] = r.flying.value_or(false);
            j["tumbled"] = r.tumbled;
            if (r.thrust) {
                j["thrust"] = *r.thrust;
            }
            j["rpy"] = array_of(r.rpy);
            if (r.bs_active) {
                j["bs_active"] = *r.bs_active;
                j["lighthouse_deck"] = r.lighthouse_deck;
            }
            if (r.stations_fresh) {
                j["stations_fresh"] = *r.stations_fresh;
            }
            break;
        case Type::kUpdate:
            j["type"] = "update";
            j["channel"] = r.name;
            j["sensor"] = r.sensor;
            j["basestation"] = r.basestation;
            if (r.nis) {
                j["nis"] = *r.nis;
            } else {
                j["innovation"] = r.innovation;
                j["variance"] = r.variance;
            }
            if (r.predicted) {
                j["predicted"] = true;
            }
            break;
        case Type::kImu:
            j["type"] = "imu";
            j["acc"] = array_of(r.acc);
            j["gyro"] = array_of(r.gyro);
            j["pwm"] = array_of(r.pwm);
            break;
        case Type::kDecks:
            j["type"] = "decks";
            j["count"] = r.count;
            break;
        case Type::kFault:
            j["type"] = "fault";
            j["kind"] = r.name;
            j["active"] = r.active;
            break;
        case Type::kVar:
            j["type"] = "var";
            j["name"] = r.name;
            j["value"] = r.value;
            break;
        case Type::kSweep:  // recordings carry innovations, not raw angles; kept for the switch
            j["type"] = "sweep";
            j["basestation"] = r.basestation;
            j["sensor"] = r.sensor;
            j["sweep"] = r.sweep;
            j["angle"] = r.value;
            break;
    }
    return json_text(j);
}

}  // namespace

int run_export(const ExportOptions& o, std::ostream& out, std::ostream& err) {
    std::set<Type> types;
    for (const auto& t : o.types) {
        const auto it = kTypes.find(t);
        if (it == kTypes.end()) {
            err << "cfguard export: unknown line type '" << t
                << "' (state, update, imu, decks, var, fault)\n";
            return 2;
        }
        types.insert(it->second);
    }
    if (types.empty()) {
        for (const auto& [name, type] : kTypes) {
            types.insert(type);
        }
    }
    auto opened = recorder::RecordingReader::open(o.recording);
    if (auto* e = std::get_if<std::string>(&opened)) {
        err << "cfguard export: " << *e << "\n";
        return 1;
    }
    const auto& reader = *std::get<std::unique_ptr<recorder::RecordingReader>>(opened);
    if (o.info) {
        json j;
        j["meta"] = reader.meta();
        j["samples"] = reader.counts();
        out << json_text(j, 2) << "\n";
        return 0;
    }
    std::ofstream file;
    std::ostream* sink = &out;
    if (o.output != "-") {
        file.open(o.output, std::ios::binary | std::ios::trunc);
        if (!file) {
            err << "cfguard export: cannot write " << o.output << "\n";
            return 1;
        }
        sink = &file;
    }
    RecordingInputStats stats;
    const auto error = for_each_input(
        reader, o.vehicle, types, [&](const InputRecord& r) { *sink << to_line(r) << '\n'; },
        stats);
    sink->flush();
    if (error) {
        err << "cfguard export: " << o.recording << ": " << *error << "\n";
        return 1;
    }
    if (!*sink) {
        err << "cfguard export: cannot write " << o.output << "\n";
        return 1;
    }
    err << "cfguard export: " << stats.samples << " samples read, " << stats.records
        << " lines written"
        << (stats.undecodable > 0 ? ", " + std::to_string(stats.undecodable) + " undecodable" : "")
        << "\n";
    return 0;
}

}  // namespace cfguard::svc
