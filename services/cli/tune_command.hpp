// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace cfguard::svc {

struct TuneCommandOptions {
    std::string config_path;              // base config; empty: built-in defaults
    std::vector<std::string> scenarios;   // nominal scenarios, flown in turn
    std::vector<std::string> recordings;  // nominal recordings (cfguard-recorder), per vehicle
    std::vector<std::string> inputs;      // nominal JSON lines (state, update), per vehicle
    int flights = 20;
    std::uint64_t seed = 1;
    int delay_runs = 5;
    double target_arl0_s = 3600.0;
    std::string fragment_path;  // config fragment to write
    std::string report_path;    // Markdown report, plots beside it
    bool progress = true;
    std::string command_line;
};

/// `cfguard tune`: nominal simulated flights, recordings and JSON lines -> NIS statistics per
/// channel, the sweep CUSUM candidates' false alarms and delays, the choice, a config fragment and
/// a report. Exit 0; 1 when a file cannot be written; 2 for a bad config or scenario.
int run_tune(const TuneCommandOptions& o, std::ostream& out, std::ostream& err);

}  // namespace cfguard::svc
