// SPDX-License-Identifier: Apache-2.0
#include "detect_command.hpp"

#include <map>
#include <vector>

#include "event_output.hpp"

namespace cfguard::svc {

namespace {}  // namespace

core::StateSample state_sample(const InputRecord& r) {
    core::StateSample s{r.t_us, r.vehicle, r.vel, r.pos, r.flying};
    s.bs_active = r.bs_active;
    s.lighthouse_deck = r.lighthouse_deck;
    s.stations_fresh = r.stations_fresh;
    return s;
}

namespace {

/// false when the record is not one the detectors use.
bool feed(core::DetectorEngine& engine, const InputRecord& r,
          std::vector<core::DetectionEvent>& events) {
    switch (r.type) {
        case InputRecord::Type::kState:
            engine.process(state_sample(r), events);
            return true;
        case InputRecord::Type::kUpdate:
            engine.process(core::UpdateSample{r.t_us, r.vehicle, r.name, r.innovation, r.variance,
                                              r.nis, r.predicted, station_of(r)},
                           events);
            return true;
        case InputRecord::Type::kDecks:
            engine.process(core::DeckSample{r.t_us, r.vehicle, r.count}, events);
            return true;
        case InputRecord::Type::kVar:
            engine.process(core::VarSample{r.t_us, r.vehicle, r.name, r.value}, events);
            return true;
        case InputRecord::Type::kFault:
        case InputRecord::Type::kImu:
        case InputRecord::Type::kSweep:
            break;
    }
    return false;
}

}  // namespace

void detect_stream(core::DetectorEngine& engine, std::istream& in, std::ostream& out,
                   OutputFormat format, std::ostream& err, RunSummary& summary,
                   const std::function<void(std::uint64_t)>& on_progress) {
    std::vector<core::DetectionEvent> events;
    std::map<std::pair<std::string, std::string>, std::uint64_t> violations;
    if (format == OutputFormat::kTable) {
        out << TimelineTable::header();
    }
    for_each_record(
        in, err, "detect", summary,
        [&](const InputRecord& record) {
            events.clear();
            if (!feed(engine, record, events)) {
                ++summary.ignored;
                return;
            }
            for (const auto& ev : events) {
                ++summary.written;
                if (format == OutputFormat::kJsonl) {
                    out << event_to_json(ev, core::arl0_of(engine.config().residual, ev.channel))
                        << '\n';
                } else if (ev.type == core::EventType::kViolation) {
                    ++violations[{std::string(ev.vehicle), std::string(ev.channel)}];
                } else {
                    out << TimelineTable::row(ev);
                }
            }
        },
        on_progress);
    if (format == OutputFormat::kTable) {
        out << "\nCUSUM violations:";
        if (violations.empty()) {
            out << " none";
        }
        for (const auto& [key, n] : violations) {
            out << "  " << key.first << '/' << key.second << ' ' << n;
        }
        out << '\n';
    }
}

int run_detect(const DetectOptions& options, std::ostream& err) {
    return run_command("detect", options, err, "events",
                       [&](core::Config& config, CommandIo& io, RunSummary& summary,
                           const std::function<void(std::uint64_t)>& progress) {
                           core::DetectorEngine engine(std::move(config.detect));
                           detect_stream(engine, io.in(), io.out(), options.format, err, summary,
                                         progress);
                           return CoreCounts::of(engine);
                       });
}

}  // namespace cfguard::svc
