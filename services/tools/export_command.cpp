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

namespace cfguard::svc {
namespace {

using nlohmann::json;

constexpr std::int64_t kReorderWindowUs = 2000000;  // samples arrive at most this far out of order
const std::set<std::string> kTypes{"state", "update", "imu", "decks", "fault"};

/// Lines of one vehicle, released in vehicle-time order once nothing older can still come.
class Reorder {
public:
    explicit Reorder(std::ostream& out) : out_(out) {}
    void push(const std::string& vehicle, std::int64_t t_us, std::string line) {
        auto& q = pending_[vehicle];
        q.emplace(t_us, std::move(line));
        while (!q.empty() && q.begin()->first <= t_us - kReorderWindowUs) {
            write(q.begin()->second);
            q.erase(q.begin());
        }
    }
    void flush() {
        for (auto& [vehicle, q] : pending_) {
            for (const auto& [t, line] : q) {
                write(line);
            }
            q.clear();
        }
    }
    [[nodiscard]] std::uint64_t written() const { return written_; }

private:
    void write(const std::string& line) {
        out_ << line << '\n';
        ++written_;
    }
    std::ostream& out_;
    std::map<std::string, std::multimap<std::int64_t, std::string>> pending_;
    std::uint64_t written_ = 0;
};

json base(std::int64_t t_us, const std::string& vehicle, const char* type) {
    json j;
    j["t_us"] = t_us;
    j["vehicle"] = vehicle;
    j["type"] = type;
    return j;
}

template <class T, std::size_t N>
json array_of(const std::array<T, N>& a) {
    json j = json::array();
    for (const T v : a) {
        j.push_back(static_cast<double>(v));
    }
    return j;
}

}  // namespace

int run_export(const ExportOptions& o, std::ostream& out, std::ostream& err) {
    std::set<std::string> types(o.types.begin(), o.types.end());
    for (const auto& t : types) {
        if (kTypes.count(t) == 0) {
            err << "cfguard export: unknown line type '" << t
                << "' (state, update, imu, decks, fault)\n";
            return 2;
        }
    }
    if (types.empty()) {
        types = kTypes;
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
        out << j.dump(2) << "\n";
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
    Reorder reorder(*sink);
    std::uint64_t samples = 0;
    std::uint64_t undecodable = 0;
    const auto decode = [&](const recorder::RecordedSample& s, auto& m) {
        if (!dds::from_cdr(s.cdr.data(), s.cdr.size(), m)) {
            ++undecodable;
            return false;
        }
        return true;
    };
    const auto error = reader.for_each(
        [&](const recorder::RecordedSample& s) {
            ++samples;
            if (s.topic == dds::topic::kState && types.count("state") != 0) {
                msg::State m;
                if (decode(s, m)) {
                    json j = base(m.t_us(), s.vehicle, "state");
                    j["vel"] = array_of(m.vel_mps());
                    j["pos"] = array_of(m.pos_m());
                    j["flying"] = m.flying();
                    j["tumbled"] = m.tumbled();
                    reorder.push(s.vehicle, m.t_us(), j.dump());
                }
            } else if (s.topic == dds::topic::kInnovation && types.count("update") != 0) {
                msg::InnovationBatch m;
                if (decode(s, m)) {
                    for (const auto& u : m.updates()) {
                        json j = base(u.t_us(), s.vehicle, "update");
                        j["channel"] = dds::channel_name(u.channel());
                        j["sensor"] = u.sensor();
                        j["basestation"] = u.basestation();
                        if (u.has_residual()) {
                            j["innovation"] = static_cast<double>(u.epsilon());
                            j["variance"] = static_cast<double>(u.variance());
                        } else {
                            j["nis"] = static_cast<double>(u.nis());
                        }
                        reorder.push(s.vehicle, u.t_us(), j.dump());
                    }
                }
            } else if (s.topic == dds::topic::kImu && types.count("imu") != 0) {
                msg::ImuBatch m;
                if (decode(s, m)) {
                    for (const auto& x : m.samples()) {
                        json j = base(x.t_us(), s.vehicle, "imu");
                        j["acc"] = array_of(x.acc_mps2());
                        j["gyro"] = array_of(x.gyro_dps());
                        j["pwm"] = array_of(x.pwm());
                        reorder.push(s.vehicle, x.t_us(), j.dump());
                    }
                }
            } else if (s.topic == dds::topic::kDecks && types.count("decks") != 0) {
                msg::Decks m;
                if (decode(s, m)) {
                    json j = base(m.t_us(), s.vehicle, "decks");
                    j["count"] = m.count();
                    reorder.push(s.vehicle, m.t_us(), j.dump());
                }
            } else if (s.topic == dds::topic::kFault && types.count("fault") != 0) {
                msg::FaultEvent m;
                if (decode(s, m)) {
                    json j = base(m.t_us(), s.vehicle, "fault");
                    j["kind"] = m.kind().c_str();
                    j["active"] = m.active();
                    reorder.push(s.vehicle, m.t_us(), j.dump());
                }
            }
            return static_cast<bool>(*sink);
        },
        o.vehicle);
    reorder.flush();
    sink->flush();
    if (error) {
        err << "cfguard export: " << o.recording << ": " << *error << "\n";
        return 1;
    }
    if (!*sink) {
        err << "cfguard export: cannot write " << o.output << "\n";
        return 1;
    }
    err << "cfguard export: " << samples << " samples read, " << reorder.written()
        << " lines written" << (undecodable > 0 ? ", " : "")
        << (undecodable > 0 ? std::to_string(undecodable) + " samples undecodable" : "") << "\n";
    return 0;
}

}  // namespace cfguard::svc
