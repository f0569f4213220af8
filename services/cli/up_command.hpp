// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

#include "lab_file.hpp"

namespace cfguard::svc {

struct UpOptions {
    std::string config_path;
    double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
    bool color = true;
};

/// `cfguard up`: starts the lab's processes, prefixes their output, restarts crashed ones with
/// back-off, and stops everything on SIGINT/SIGTERM (or after the duration). Exit code 0 after
/// a clean stop, 1 when a process could not be started, 2 for a bad lab file.
int run_up(const UpOptions& options, const std::string& bin_dir, std::ostream& out,
           std::ostream& err, const std::atomic<bool>& stop);

}  // namespace cfguard::svc
