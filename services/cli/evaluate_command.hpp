// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

namespace cfguard::svc {

struct EvaluateOptions {
    std::string suite;                         // a name in suites_dir, or a file
    std::string suites_dir = "config/suites";  // where names are looked up
    std::string config_path;                   // empty: built-in defaults
    int runs = 50;
    std::uint64_t seed = 1;
    int jobs = 1;
    std::string json_path;    // empty: none; "-": stdout
    std::string report_path;  // Markdown; plots beside it
    bool progress = true;
    bool check = false;        // exit 3 when a cell misses its target
    bool stock = false;        // watch the vehicles as stock firmware (LoopOptions::stock)
    std::string command_line;  // how it was called, for the report
};

/// `cfguard evaluate`: flies a suite's cells closed-loop, prints a table, writes the JSON and
/// the report. Exit 0; 1 when a file cannot be written; 2 for a bad suite or config; 3 with
/// --check when a target is missed; 130 when interrupted.
int run_evaluate(const EvaluateOptions& o, std::ostream& out, std::ostream& err,
                 const std::atomic<bool>& stop);

}  // namespace cfguard::svc
