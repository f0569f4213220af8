// SPDX-License-Identifier: Apache-2.0
#include "command_io.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <sstream>

namespace cfguard::svc {

namespace {
constexpr std::uint64_t kMaxLineWarnings = 10;
constexpr std::uint64_t kProgressEveryLines = 1u << 20;
}  // namespace

std::string format_summary(std::string_view command, const RunSummary& s, const CoreCounts& c,
                           std::string_view written_what) {
    std::uint64_t rejected = 0;
    std::string reasons;
    auto add = [&](std::string_view name, std::uint64_t n) {
        rejected += n;
        if (n > 0) {
            reasons += (reasons.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(n);
        }
    };
    for (std::size_t i = 1; i < s.input_errors.size(); ++i) {
        add(kInputErrorNames[i], s.input_errors[i]);
    }
    for (std::size_t i = 0; i < c.rejected.size(); ++i) {
        add(core::kRejectReasonNames[i], c.rejected[i]);
    }
    std::ostringstream out;
    out << "cfguard " << command << ": " << s.lines << " lines read, " << c.accepted
        << " samples accepted, " << rejected << " rejected";
    if (!reasons.empty()) {
        out << " (" << reasons << ")";
    }
    if (s.ignored > 0) {
        out << ", " << s.ignored << " ignored";
    }
    out << ", " << c.vehicles << " vehicles, " << c.reboots << " reboots, " << s.written << ' '
        << written_what << " written";
    return out.str();
}

void for_each_record(std::istream& in, std::ostream& err, std::string_view command,
                     RunSummary& summary, const std::function<void(const InputRecord&)>& on_record,
                     const std::function<void(std::uint64_t)>& on_progress) {
    std::string line;
    std::string detail;
    InputRecord record;
    std::uint64_t warnings = 0;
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
                err << "cfguard " << command << ": line " << summary.lines << ": "
                    << kInputErrorNames[static_cast<std::size_t>(e)] << ": " << detail << '\n';
                if (warnings == kMaxLineWarnings) {
                    err << "cfguard " << command << ": further bad lines are counted, not shown\n";
                }
            }
            continue;
        }
        on_record(record);
    }
}

int run_command(std::string_view command, const CommandOptions& options, std::ostream& err,
                std::string_view written_what, const CommandBody& body) {
    auto loaded = load_config(options.config_path);
    if (const auto* msg = std::get_if<std::string>(&loaded)) {
        err << "cfguard " << command << ": " << *msg << '\n';
        return 2;
    }
    CommandIo io;
    if (!io.open(command, options, err)) {
        return 1;
    }
    RunSummary summary;
    const auto progress = io.progress(command, options.progress, err);
    const CoreCounts counts = body(std::get<core::Config>(loaded), io, summary, progress);
    if (progress) {
        err << '\n';
    }
    if (!io.finish(command, options, err)) {
        return 1;
    }
    err << format_summary(command, summary, counts, written_what) << '\n';
    return 0;
}

bool CommandIo::open(std::string_view command, const CommandOptions& o, std::ostream& err) {
    in_ = &std::cin;
    out_ = &std::cout;
    if (o.input_path != "-") {
        in_file_.open(o.input_path, std::ios::binary);
        if (!in_file_) {
            err << "cfguard " << command << ": cannot read input " << o.input_path << ": "
                << std::strerror(errno) << '\n';
            return false;
        }
        in_ = &in_file_;
    }
    if (o.output_path != "-") {
        out_file_.open(o.output_path, std::ios::binary | std::ios::trunc);
        if (!out_file_) {
            err << "cfguard " << command << ": cannot write output " << o.output_path << ": "
                << std::strerror(errno) << '\n';
            return false;
        }
        out_ = &out_file_;
    }
    return true;
}

std::function<void(std::uint64_t)> CommandIo::progress(std::string_view command, bool wanted,
                                                       std::ostream& err) {
    if (!wanted || in_ != &in_file_ || isatty(STDERR_FILENO) != 1) {
        return {};
    }
    in_file_.seekg(0, std::ios::end);
    const auto size = static_cast<double>(in_file_.tellg());
    in_file_.seekg(0, std::ios::beg);
    return [this, &err, size, name = std::string(command)](std::uint64_t lines) {
        const auto pos = static_cast<double>(in_file_.tellg());
        err << "\rcfguard " << name << ": " << lines << " lines ("
            << static_cast<int>(100.0 * pos / size) << " %)" << std::flush;
    };
}

bool CommandIo::finish(std::string_view command, const CommandOptions& o, std::ostream& err) {
    out_->flush();
    if (in_->bad()) {
        err << "cfguard " << command << ": error while reading " << o.input_path << '\n';
        return false;
    }
    if (!*out_) {
        err << "cfguard " << command << ": error while writing " << o.output_path << '\n';
        return false;
    }
    return true;
}

bool write_text_file(std::string_view command, const std::string& path, const std::string& text,
                     std::ostream& err) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << text;
    f.flush();
    if (!f) {
        err << "cfguard " << command << ": cannot write " << path << "\n";
        return false;
    }
    return true;
}

std::string plot_prefix(const std::string& report_path) {
    std::string prefix = report_path;
    if (prefix.size() > 3 && prefix.compare(prefix.size() - 3, 3, ".md") == 0) {
        prefix.resize(prefix.size() - 3);
    }
    return prefix + "-";
}

}  // namespace cfguard::svc
