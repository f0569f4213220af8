// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>

#include "cfguard/core/arbiter.hpp"
#include "command_io.hpp"

namespace cfguard::svc {

/// Runs the arbiters over JSON lines (fault and state; other types are counted as ignored),
/// writing one decision line per change of decision.
void arbitrate_stream(core::ArbiterBank& bank, std::istream& in, std::ostream& out,
                      std::ostream& err, RunSummary& summary,
                      const std::function<void(std::uint64_t lines)>& on_progress = {});

/// `cfguard arbitrate`: returns the process exit code (0 ok, 1 I/O error, 2 bad config).
int run_arbitrate(const CommandOptions& options, std::ostream& err);

}  // namespace cfguard::svc
