// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>

#include "cfguard/core/detector_engine.hpp"
#include "command_io.hpp"
#include "jsonl_input.hpp"

namespace cfguard::svc {

enum class OutputFormat { kJsonl, kTable };

struct DetectOptions : CommandOptions {
    OutputFormat format = OutputFormat::kJsonl;
};

/// Runs the engine over JSON lines from `in` (state, update, decks, var; other types are
/// counted as ignored), writing events to `out` in `format`.
void detect_stream(core::DetectorEngine& engine, std::istream& in, std::ostream& out,
                   OutputFormat format, std::ostream& err, RunSummary& summary,
                   const std::function<void(std::uint64_t lines)>& on_progress = {});

/// The detectors' view of a state line (refers to `r`'s vehicle name: keep `r` alive).
core::StateSample state_sample(const InputRecord& r);

/// `cfguard detect`: returns the process exit code (0 ok, 1 I/O error, 2 bad config).
int run_detect(const DetectOptions& options, std::ostream& err);

}  // namespace cfguard::svc
