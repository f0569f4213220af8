// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cfguard/evaluate/closed_loop.hpp"
#include "cfguard/evaluate/suite.hpp"

namespace cfguard::evaluate {

/// The columns of thesis Tables 5.1 and 5.3 for one cell, over its runs.
///
/// A trigger is a run whose `detect` fault (or, for unbalance, the named propeller) came at or
/// after the fault onset; in a nominal cell, a run where it came at all. A false alarm is a run
/// with any fault before the onset (any fault at all in a nominal cell; for unbalance, a
/// verdict naming another propeller than the cell's). Times to detection are over the
/// triggered runs; ground distance and levelout velocities over the runs that had them.
struct CellResult {
    std::string name;
    int runs = 0;
    int triggers = 0;
    int false_alarms = 0;
    int overrides = 0;
    int landed = 0;
    int crashes = 0;
    std::optional<double> ttd_mean_s;
    std::optional<double> ttd_p90_s;
    std::optional<double> ground_distance_m;            // from the override to touchdown
    std::optional<double> ground_distance_from_loss_m;  // from the positions' loss (outage)
    std::optional<double> v_true_levelout_mps;
    std::optional<double> v_est_levelout_mps;
    std::vector<std::string> missed;  // the targets this cell missed, as sentences
    std::vector<RunResult> run_results;
};

struct EvaluationOptions {
    int runs = 50;
    std::uint64_t seed = 1;  // run i of every cell flies with seed + i
    int jobs = 1;
    /// Called after each finished run with (done, total), from the worker threads.
    std::function<void(int, int)> progress;
    /// Set to stop early (SIGINT): remaining runs are skipped and the result is incomplete.
    const std::atomic<bool>* stop = nullptr;
    bool stock = false;  // LoopOptions::stock for every run
};

struct Evaluation {
    std::string suite;
    int runs_per_cell = 0;
    std::uint64_t seed = 0;
    bool stock = false;
    bool complete = true;
    std::vector<CellResult> cells;
};

/// The config a cell flies with: the arbiter's strategy constants are the simulated vehicle's
/// (its scenario: base thrust, descent timeout), the strategy the cell's when it names one.
core::Config cell_config(const core::Config& config, const Cell& cell);

/// Flies every cell `runs` times on `jobs` threads. Same suite, config, runs and seed give the
/// same result for any number of jobs.
Evaluation evaluate(const Suite& suite, const core::Config& config,
                    const EvaluationOptions& options);

/// Folds a cell's runs into its columns and checks its targets (pure; used by evaluate()).
CellResult summarise(const Cell& cell, std::vector<RunResult> runs);

/// `{"suite":…, "runs_per_cell":…, "seed":…, "cells":[{"name":…, "runs":…, "triggers":…,
/// "false_alarms":…, "ttd_mean_s":…, "ttd_p90_s":…, "ground_distance_m":…, "crashes":…, …}]}`
std::string to_json(const Suite& suite, const Evaluation& e);
/// The Markdown report: one table with the thesis' figures beside ours, the targets, and a
/// plot per cell when `plot_prefix` is set (SVG files `<plot_prefix><cell>.svg`, linked by
/// their file name). Returns the report; `plots` receives (file name, SVG text) pairs.
std::string to_markdown(const Suite& suite, const Evaluation& e, const std::string& command,
                        const std::string& plot_prefix,
                        std::vector<std::pair<std::string, std::string>>& plots);

}  // namespace cfguard::evaluate
