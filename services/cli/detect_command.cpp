// SPDX-License-Identifier: Apache-2.0
#include "detect_command.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "event_output.hpp"

namespace cfguard::svc {

namespace {

constexpr std::uint64_t kMaxLineWarnings = 10;
constexpr std::uint64_t kProgressEveryLines = 1u << 20;

bool feed(core::DetectorEngine& engine, const InputRecord& r,
          std::vector<core::DetectionEvent>& events) {
    switch (r.type) {
        case InputRecord::Type::kState:
            return engine.process(core::StateSample{r.t_us, r.vehicle, r.vel, r.pos, r.flying},
                                  events);
        case InputRecord::Type::kUpdate:
            return engine.process(
                core::UpdateSample{r.t_us, r.vehicle, r.name, r.innovation, r.variance, r.nis},
                events);
        case InputRecord::Type::kDecks:
            return engine.process(core::DeckSample{r.t_us, r.vehicle, r.count}, events);
        case InputRecord::Type::kVar:
            return engine.process(core::VarSample{r.t_us, r.vehicle, r.name, r.value}, events);
    }
    return false;
}

std::string read_file(const std::string& path, std::string& error) {
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        error = std::strerror(errno);
        return {};
    }
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace

std::variant<core::DetectorConfig, std::string> load_detector_config(const std::string& path) {
    std::string io_error;
    const std::string text = read_file(path, io_error);
    if (!io_error.empty()) {
        return "config error: " + path + ": cannot read: " + io_error;
    }
    auto result = core::parse_detector_config(text);
    if (!result.config) {
        const auto& e = result.error;
        return "config error: " + path + ": " + (e.pointer.empty() ? "" : e.pointer + ": ") +
               e.reason;
    }
    return std::move(*result.config);
}

void detect_stream(core::DetectorEngine& engine, std::istream& in, std::ostream& out,
                   OutputFormat format, std::ostream& err, DetectSummary& summary,
                   const std::function<void(std::uint64_t)>& on_progress) {
    std::string line;
    std::string detail;
    InputRecord record;
    std::vector<core::DetectionEvent> events;
    std::map<std::pair<std::string, std::string>, std::uint64_t> violations;
    std::uint64_t warnings = 0;
    if (format == OutputFormat::kTable) {
        out << TimelineTable::header();
    }
    while (std::getline(in, line)) {
        ++summary.lines;
        if (on_progress && summary.lines % kProgressEveryLines == 0) {
            on_progress(summary.lines);
        }
        if (line.find_first_not_of(" \t\r") == std::string::npos) {
            ++summary.blank;
            continue;
        }
        const InputError e = parse_input_line(line, record, detail);
        if (e != InputError::kNone) {
            ++summary.input_errors[static_cast<std::size_t>(e)];
            if (++warnings <= kMaxLineWarnings) {
                err << "cfguard detect: line " << summary.lines << ": "
                    << kInputErrorNames[static_cast<std::size_t>(e)] << ": " << detail << '\n';
                if (warnings == kMaxLineWarnings) {
                    err << "cfguard detect: further bad lines are counted, not shown\n";
                }
            }
            continue;
        }
        events.clear();
        feed(engine, record, events);
        for (const auto& ev : events) {
            ++summary.events;
            if (format == OutputFormat::kJsonl) {
                out << event_to_json(ev) << '\n';
            } else if (ev.type == core::EventType::kViolation) {
                ++violations[{std::string(ev.vehicle), std::string(ev.channel)}];
            } else {
                out << TimelineTable::row(ev);
            }
        }
    }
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
    out.flush();
}

std::string format_summary(const DetectSummary& summary, const core::DetectorEngine& engine) {
    std::ostringstream s;
    std::uint64_t bad_lines = 0;
    for (const auto n : summary.input_errors) {
        bad_lines += n;
    }
    s << "cfguard detect: " << summary.lines << " lines read, " << engine.accepted()
      << " samples accepted, " << bad_lines + engine.rejected_total() << " rejected";
    std::string reasons;
    auto add = [&reasons](std::string_view name, std::uint64_t n) {
        if (n > 0) {
            reasons += (reasons.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(n);
        }
    };
    for (std::size_t i = 1; i < summary.input_errors.size(); ++i) {
        add(kInputErrorNames[i], summary.input_errors[i]);
    }
    for (std::size_t i = 0; i < core::kRejectReasonNames.size(); ++i) {
        add(core::kRejectReasonNames[i], engine.rejected(static_cast<core::RejectReason>(i)));
    }
    if (!reasons.empty()) {
        s << " (" << reasons << ")";
    }
    s << ", " << engine.vehicle_count() << " vehicles, " << engine.reboots() << " reboots, "
      << summary.events << " events written";
    return s.str();
}

int run_detect(const DetectOptions& options, std::ostream& err) {
    core::DetectorConfig config = core::default_detector_config();
    if (!options.config_path.empty()) {
        auto loaded = load_detector_config(options.config_path);
        if (const auto* msg = std::get_if<std::string>(&loaded)) {
            err << "cfguard detect: " << *msg << '\n';
            return 2;
        }
        config = std::move(std::get<core::DetectorConfig>(loaded));
    }

    std::ifstream in_file;
    std::istream* in = &std::cin;
    if (options.input_path != "-") {
        in_file.open(options.input_path, std::ios::binary);
        if (!in_file) {
            err << "cfguard detect: cannot read input " << options.input_path << ": "
                << std::strerror(errno) << '\n';
            return 1;
        }
        in = &in_file;
    }
    std::ofstream out_file;
    std::ostream* out = &std::cout;
    if (options.output_path != "-") {
        out_file.open(options.output_path, std::ios::binary | std::ios::trunc);
        if (!out_file) {
            err << "cfguard detect: cannot write output " << options.output_path << ": "
                << std::strerror(errno) << '\n';
            return 1;
        }
        out = &out_file;
    }

    std::function<void(std::uint64_t)> progress;
    if (options.progress && in != &std::cin && isatty(STDERR_FILENO) == 1) {
        in_file.seekg(0, std::ios::end);
        const auto size = static_cast<double>(in_file.tellg());
        in_file.seekg(0, std::ios::beg);
        progress = [&in_file, &err, size](std::uint64_t lines) {
            const auto pos = static_cast<double>(in_file.tellg());
            err << "\rcfguard detect: " << lines << " lines ("
                << static_cast<int>(100.0 * pos / size) << " %)" << std::flush;
        };
    }

    core::DetectorEngine engine(std::move(config));
    DetectSummary summary;
    detect_stream(engine, *in, *out, options.format, err, summary, progress);
    if (progress) {
        err << '\r';
    }
    if (in->bad()) {
        err << "cfguard detect: error while reading " << options.input_path << '\n';
        return 1;
    }
    if (!*out) {
        err << "cfguard detect: error while writing " << options.output_path << '\n';
        return 1;
    }
    err << format_summary(summary, engine) << '\n';
    return 0;
}

}  // namespace cfguard::svc
