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
    /// Run only this process of the lab, in place of cfguard up (a systemd unit's ExecStart):
    /// a service's name, or the program of the lab's only service that runs it.
    std::string exec;
    /// Print each process with its command line and environment, start nothing.
    bool list = false;
};

/// `cfguard up`: starts the lab's processes, prefixes their output, restarts crashed ones with
/// back-off, and stops everything on SIGINT/SIGTERM (or after the duration). Exit code 0 after
/// a clean stop, 1 when a process could not be started, 2 for a bad lab file (or an `exec`
/// that names no process of it).
int run_up(const UpOptions& options, const std::string& bin_dir, std::ostream& out,
           std::ostream& err, const std::atomic<bool>& stop);

}  // namespace cfguard::svc
