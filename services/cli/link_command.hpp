// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace cfguard::svc {

struct LinkOptions {
    std::string uri;
    std::vector<std::string> log;  // variables to stream ("group.name")
    std::uint32_t period_ms = 100;
    std::vector<std::string> params;       // NAME to read, NAME=VALUE to write
    bool list = false;                     // print both TOCs
    bool innovations = false;              // stream the extension's innovation batches
    double duration_s = 0.0;               // 0: until Ctrl-C
    std::optional<std::string> toc_cache;  // default: $XDG_CACHE_HOME/cfguard/toc
    bool no_cache = false;
};

/// `cfguard link`: connects like the official client and prints what was asked for, one JSON
/// line per log sample or innovation batch on `out`. Exit code: 0 ok, 1 link or vehicle
/// error, 2 bad arguments (unknown variable or param, a value that does not parse).
int run_link(const LinkOptions& options, std::ostream& out, std::ostream& err,
             const std::atomic<bool>& stop);

}  // namespace cfguard::svc
