// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>

#include "cfguard/core/unbalance_ekf.hpp"
#include "command_io.hpp"

namespace cfguard::svc {

struct UnbalanceOptions : CommandOptions {
    std::int64_t every_ms = 0;  // > 0: also a line every that many ms of vehicle time
};

/// Runs the estimators over JSON lines (imu; other types are counted as ignored), writing the
/// periodic reports as they fall due and every vehicle's final estimate at the end.
void unbalance_stream(core::UnbalanceBank& bank, std::istream& in, std::ostream& out,
                      std::ostream& err, RunSummary& summary,
                      const std::function<void(std::uint64_t lines)>& on_progress = {});

/// `cfguard unbalance`: returns the process exit code (0 ok, 1 I/O error, 2 bad config).
int run_unbalance(const UnbalanceOptions& options, std::ostream& err);

}  // namespace cfguard::svc
