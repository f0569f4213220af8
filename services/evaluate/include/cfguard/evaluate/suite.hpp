// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/sim/scenario.hpp"

namespace cfguard::evaluate {

/// What a cell must reach to count as met (all optional).
struct Target {
    std::optional<int> max_triggers;
    std::optional<double> min_trigger_fraction;  // triggers / runs
    std::optional<int> max_false_alarms;
    std::optional<double> max_ttd_mean_s;
    std::optional<double> max_ground_distance_m;
    std::optional<int> max_crashes;
};

/// One row of a suite: a scenario flown `runs` times with different seeds.
struct Cell {
    std::string name;
    std::filesystem::path scenario_path;
    gateway::sim::Scenario scenario;
    std::optional<core::Strategy> strategy;  // overrides the scenario's
    std::string detect;                      // fault kind, or "unbalance"
    bool nominal = true;                     // no injected fault: every fault is a false alarm
    int damaged = 0;                         // unbalance suites: the propeller to be named
    std::vector<std::pair<std::string, double>> thesis;  // the thesis' figures for this row
    Target target;
};

/// Which plot the report draws of each cell's first run.
enum class Plot { kNone, kNis, kPath, kUnbalance };

struct Suite {
    std::string name;
    std::string description;
    Plot plot = Plot::kNone;
    bool unbalance = false;
    std::vector<Cell> cells;
};

struct SuiteResult {
    std::optional<Suite> suite;
    core::ConfigError error;  // pointer into the suite file, or the scenario file's own error
};

/// Parses a suite file (config/suites/, schema config/suite.schema.json) strictly, loading
/// each cell's scenario relative to the suite file. Never throws.
SuiteResult parse_suite(std::string_view text, const std::filesystem::path& directory);
/// Reads and parses a suite file; errors name the file.
SuiteResult load_suite(const std::filesystem::path& file);
/// A suite argument as given on the command line: a path to a file, or a name looked up as
/// `<suites_dir>/<name>.json`.
std::filesystem::path resolve_suite(std::string_view name_or_path,
                                    const std::filesystem::path& suites_dir);

/// Cell-name spelling of a strategy: kalman, acceleration, acceleration-zero, velocity-pwm.
std::string_view strategy_label(core::Strategy s);
std::optional<core::Strategy> parse_strategy_label(std::string_view s);

}  // namespace cfguard::evaluate
