// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <variant>

#include "cfguard/core/detector_config.hpp"
#include "cfguard/core/detector_engine.hpp"
#include "jsonl_input.hpp"

namespace cfguard::svc {

enum class OutputFormat { kJsonl, kTable };

struct DetectOptions {
    std::string config_path;  // empty: the built-in defaults (equal to config/detectors.json)
    std::string input_path = "-";
    std::string output_path = "-";
    OutputFormat format = OutputFormat::kJsonl;
    bool progress = true;  // progress on stderr when it is a terminal and the input is a file
};

/// What a run read, refused and wrote: the summary printed on exit.
struct DetectSummary {
    std::uint64_t lines = 0;
    std::uint64_t blank = 0;
    std::array<std::uint64_t, kInputErrorNames.size()> input_errors{};
    std::uint64_t events = 0;
};

/// Reads and validates a detector config file; on failure the message names the file, the JSON
/// pointer and the reason.
std::variant<core::DetectorConfig, std::string> load_detector_config(const std::string& path);

/// Runs the engine over JSON lines from `in`, writing events to `out` in `format`. Bad lines
/// are counted (and the first few reported on `err` with their line number), never fatal.
void detect_stream(core::DetectorEngine& engine, std::istream& in, std::ostream& out,
                   OutputFormat format, std::ostream& err, DetectSummary& summary,
                   const std::function<void(std::uint64_t lines)>& on_progress = {});

/// One line: lines read, rejections by reason, vehicles, reboots, events written.
std::string format_summary(const DetectSummary& summary, const core::DetectorEngine& engine);

/// `cfguard detect`: returns the process exit code (0 ok, 1 I/O error, 2 bad config).
int run_detect(const DetectOptions& options, std::ostream& err);

}  // namespace cfguard::svc
