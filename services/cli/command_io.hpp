// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <fstream>
#include <functional>
#include <iosfwd>
#include <string>
#include <string_view>
#include <variant>

#include "cfguard/core/config_json.hpp"
#include "cfguard/core/vehicle_clock.hpp"
#include "jsonl_input.hpp"
#include "runtime.hpp"

namespace cfguard::svc {

/// What every JSON-lines command takes.
struct CommandOptions {
    std::string config_path;  // empty: the built-in defaults (equal to config/detectors.json)
    std::string input_path = "-";
    std::string output_path = "-";
    bool progress = true;  // progress on stderr when it is a terminal and the input is a file
};

/// What a run read and wrote.
struct RunSummary {
    std::uint64_t lines = 0;
    std::uint64_t blank = 0;
    std::uint64_t ignored = 0;  // well-formed lines of a type this command does not use
    std::array<std::uint64_t, kInputErrorNames.size()> input_errors{};
    std::uint64_t written = 0;
};

/// The counters every per-vehicle core object keeps.
struct CoreCounts {
    std::uint64_t accepted = 0;
    std::array<std::uint64_t, core::kRejectReasonNames.size()> rejected{};
    std::size_t vehicles = 0;
    std::uint64_t reboots = 0;

    template <typename T>
    static CoreCounts of(const T& c) {
        return {c.counters().accepted, c.counters().rejected, c.vehicle_count(),
                c.counters().reboots};
    }
};

/// "cfguard CMD: N lines read, N samples accepted, N rejected (reasons), N vehicles,
/// N reboots, N <what> written".
std::string format_summary(std::string_view command, const RunSummary& s, const CoreCounts& c,
                           std::string_view written_what);

/// Decodes JSON lines and hands each good record to `on_record`; blank lines are skipped, bad
/// ones counted and the first few reported on `err` with their line number.
void for_each_record(std::istream& in, std::ostream& err, std::string_view command,
                     RunSummary& summary, const std::function<void(const InputRecord&)>& on_record,
                     const std::function<void(std::uint64_t lines)>& on_progress = {});

/// Writes `text` to `path` (replacing it); on failure says so on `err` as "cfguard COMMAND:
/// cannot write PATH" and returns false.
bool write_text_file(std::string_view command, const std::string& path, const std::string& text,
                     std::ostream& err);
/// Where a report's plots go: the report's path without ".md", then "-" (plots are named
/// `<prefix><name>.svg` beside it).
std::string plot_prefix(const std::string& report_path);

class CommandIo;

/// The body of a command: builds its core object from the config, runs the stream and returns
/// the object's counters.
using CommandBody =
    std::function<CoreCounts(core::Config& config, CommandIo& io, RunSummary& summary,
                             const std::function<void(std::uint64_t)>& progress)>;

/// The shape every JSON-lines command shares: load the config (exit 2 on error), open the
/// input and output (exit 1), run `body`, check the streams (exit 1) and print the summary.
int run_command(std::string_view command, const CommandOptions& options, std::ostream& err,
                std::string_view written_what, const CommandBody& body);

/// The input and output of a command: files, or stdin and stdout for "-".
class CommandIo {
public:
    /// Opens both; on failure says why on `err` and returns false.
    bool open(std::string_view command, const CommandOptions& o, std::ostream& err);
    std::istream& in() { return *in_; }
    std::ostream& out() { return *out_; }
    /// A progress reporter when stderr is a terminal and the input a file, else empty.
    std::function<void(std::uint64_t)> progress(std::string_view command, bool wanted,
                                                std::ostream& err);
    /// Checks the streams after the run; false (and a message) on a read or write error.
    bool finish(std::string_view command, const CommandOptions& o, std::ostream& err);

private:
    std::ifstream in_file_;
    std::ofstream out_file_;
    std::istream* in_ = nullptr;
    std::ostream* out_ = nullptr;
};

}  // namespace cfguard::svc
