// SPDX-License-Identifier: Apache-2.0
#include "cfguard/evaluate/evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <thread>

#include "cfguard/core/statistics.hpp"
#include "cfguard/evaluate/plot.hpp"

namespace cfguard::evaluate {
namespace {

using ojson = nlohmann::ordered_json;

std::optional<double> mean(const std::vector<double>& v) {
    if (v.empty()) {
        return std::nullopt;
    }
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

std::optional<double> percentile(std::vector<double> v, double p) {
    if (v.empty()) {
        return std::nullopt;
    }
    std::sort(v.begin(), v.end());
    return core::nearest_rank(v, p);
}

std::string fixed(double v, int digits = 2) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

std::string fixed(const std::optional<double>& v, int digits = 2) {
    return v ? fixed(*v, digits) : "–";
}

ojson number_or_null(const std::optional<double>& v) { return v ? ojson(*v) : ojson(nullptr); }

void check_targets(const Cell& cell, CellResult& c) {
    const Target& t = cell.target;
    if (t.max_triggers && c.triggers > *t.max_triggers) {
        c.missed.push_back(std::to_string(c.triggers) + " triggers > " +
                           std::to_string(*t.max_triggers));
    }
    if (t.min_trigger_fraction &&
        static_cast<double>(c.triggers) < *t.min_trigger_fraction * c.runs - 1e-9) {
        c.missed.push_back(std::to_string(c.triggers) + "/" + std::to_string(c.runs) +
                           " triggers < " + fixed(*t.min_trigger_fraction * 100.0, 0) + " %");
    }
    if (t.max_false_alarms && c.false_alarms > *t.max_false_alarms) {
        c.missed.push_back(std::to_string(c.false_alarms) + " false alarms > " +
                           std::to_string(*t.max_false_alarms));
    }
    if (t.max_crashes && c.crashes > *t.max_crashes) {
        c.missed.push_back(std::to_string(c.crashes) + " crashes > " +
                           std::to_string(*t.max_crashes));
    }
    if (t.max_ttd_mean_s && (!c.ttd_mean_s || *c.ttd_mean_s > *t.max_ttd_mean_s)) {
        c.missed.push_back("mean time to detection " + fixed(c.ttd_mean_s) + " s > " +
                           fixed(*t.max_ttd_mean_s) + " s");
    }
    if (t.max_ground_distance_m &&
        (!c.ground_distance_m || *c.ground_distance_m > *t.max_ground_distance_m)) {
        c.missed.push_back("ground distance " + fixed(c.ground_distance_m) + " m > " +
                           fixed(*t.max_ground_distance_m) + " m");
    }
}

}  // namespace

core::Config cell_config(const core::Config& config, const Cell& cell) {
    core::Config c = config;
    const core::Strategy chosen = cell.strategy.value_or(config.arbiter.strategy.strategy);
    // The vehicle's constants come from the scenario; the rest of the strategy from the config.
    c.arbiter.strategy.base_thrust = cell.scenario.strategy.base_thrust;
    c.arbiter.strategy.descent_timeout_us = cell.scenario.strategy.descent_timeout_us;
    c.arbiter.strategy.strategy = chosen;
    return c;
}

CellResult summarise(const Cell& cell, std::vector<RunResult> runs) {
    CellResult c;
    c.name = cell.name;
    c.runs = static_cast<int>(runs.size());
    std::vector<double> ttd;
    std::vector<double> distance;
    std::vector<double> from_loss;
    std::vector<double> v_true;
    std::vector<double> v_est;
    const bool health = cell.detect == "unbalance";
    for (const RunResult& r : runs) {
        bool trigger = false;
        bool false_alarm = false;
        if (health) {
            trigger =
                cell.damaged != 0 ? r.unbalance_damaged == cell.damaged : r.unbalance_damaged != 0;
            false_alarm = r.unbalance_damaged != 0 && r.unbalance_damaged != cell.damaged;
        } else if (cell.nominal) {
            trigger = r.detect_kind_s.has_value();
            false_alarm = r.first_fault_s.has_value();
        } else {
            trigger = r.detected_s.has_value();
            false_alarm = r.false_alarm;
        }
        c.triggers += trigger ? 1 : 0;
        c.false_alarms += false_alarm ? 1 : 0;
        if (trigger && !cell.nominal && r.detected_s && r.onset_s) {
            ttd.push_back(*r.detected_s - *r.onset_s);
        }
        c.overrides += r.override_s ? 1 : 0;
        c.landed += r.landed_s ? 1 : 0;
        c.crashes += r.crashed ? 1 : 0;
        if (r.ground_distance_m) {
            distance.push_back(*r.ground_distance_m);
        }
        if (r.ground_distance_from_loss_m) {
            from_loss.push_back(*r.ground_distance_from_loss_m);
        }
        if (r.levelout_end_s) {
            v_true.push_back(r.v_true_levelout_mps);
            v_est.push_back(r.v_est_levelout_mps);
        }
    }
    c.ttd_mean_s = mean(ttd);
    c.ttd_p90_s = percentile(ttd, 90.0);
    c.ground_distance_m = mean(distance);
    c.ground_distance_from_loss_m = mean(from_loss);
    c.v_true_levelout_mps = mean(v_true);
    c.v_est_levelout_mps = mean(v_est);
    check_targets(cell, c);
    c.run_results = std::move(runs);
    return c;
}

Evaluation evaluate(const Suite& suite, const core::Config& config,
                    const EvaluationOptions& options) {
    const int runs = std::max(options.runs, 0);
    const int total = runs * static_cast<int>(suite.cells.size());
    std::vector<core::Config> configs;
    for (const Cell& cell : suite.cells) {
        configs.push_back(cell_config(config, cell));
    }
    std::vector<std::vector<RunResult>> results(
        suite.cells.size(), std::vector<RunResult>(static_cast<std::size_t>(runs)));
    std::vector<std::vector<bool>> done_flags(suite.cells.size(),
                                              std::vector<bool>(static_cast<std::size_t>(runs)));
    std::atomic<int> next{0};
    std::atomic<int> done{0};
    std::mutex mutex;
    const auto worker = [&] {
        for (;;) {
            if (options.stop != nullptr && options.stop->load()) {
                return;
            }
            const int task = next.fetch_add(1);
            if (task >= total) {
                return;
            }
            const auto cell_index = static_cast<std::size_t>(task / runs);
            const int run = task % runs;
            const Cell& cell = suite.cells[cell_index];
            LoopOptions loop;
            loop.detect = cell.detect;
            loop.unbalance = suite.unbalance;
            loop.trace = run == 0 && suite.plot != Plot::kNone;
            loop.stock = options.stock;
            gateway::sim::Scenario scenario = cell.scenario;
            scenario.strategy = configs[cell_index].arbiter.strategy;
            RunResult r = run_closed_loop(scenario, options.seed + static_cast<std::uint64_t>(run),
                                          configs[cell_index], loop);
            const int finished = done.fetch_add(1) + 1;
            {
                const std::lock_guard lock(mutex);
                results[cell_index][static_cast<std::size_t>(run)] = std::move(r);
                done_flags[cell_index][static_cast<std::size_t>(run)] = true;
            }
            if (options.progress) {
                options.progress(finished, total);
            }
        }
    };
    const int jobs = std::clamp(options.jobs, 1, std::max(total, 1));
    {
        std::vector<std::jthread> threads;
        for (int i = 1; i < jobs; ++i) {
            threads.emplace_back(worker);
        }
        worker();
    }

    Evaluation e;
    e.suite = suite.name;
    e.runs_per_cell = runs;
    e.seed = options.seed;
    e.stock = options.stock;
    e.complete = done.load() == total;
    for (std::size_t i = 0; i < suite.cells.size(); ++i) {
        std::vector<RunResult> finished;
        for (std::size_t k = 0; k < results[i].size(); ++k) {
            if (done_flags[i][k]) {
                finished.push_back(std::move(results[i][k]));
            }
        }
        e.cells.push_back(summarise(suite.cells[i], std::move(finished)));
    }
    return e;
}

std::string to_json(const Suite& suite, const Evaluation& e) {
    ojson doc;
    doc["suite"] = e.suite;
    doc["runs_per_cell"] = e.runs_per_cell;
    doc["seed"] = e.seed;
    doc["stock"] = e.stock;
    doc["complete"] = e.complete;
    double simulated = 0.0;
    for (const CellResult& c : e.cells) {
        for (const RunResult& r : c.run_results) {
            simulated += r.end_s;
        }
    }
    doc["simulated_s"] = simulated;
    ojson cells = ojson::array();
    for (std::size_t i = 0; i < e.cells.size(); ++i) {
        const CellResult& c = e.cells[i];
        const Cell& cell = suite.cells[i];
        ojson j;
        j["name"] = c.name;
        j["runs"] = c.runs;
        j["triggers"] = c.triggers;
        j["false_alarms"] = c.false_alarms;
        j["ttd_mean_s"] = number_or_null(c.ttd_mean_s);
        j["ttd_p90_s"] = number_or_null(c.ttd_p90_s);
        j["ground_distance_m"] = number_or_null(c.ground_distance_m);
        j["ground_distance_from_loss_m"] = number_or_null(c.ground_distance_from_loss_m);
        j["crashes"] = c.crashes;
        j["overrides"] = c.overrides;
        j["landed"] = c.landed;
        j["v_true_levelout_mps"] = number_or_null(c.v_true_levelout_mps);
        j["v_est_levelout_mps"] = number_or_null(c.v_est_levelout_mps);
        ojson thesis = ojson::object();
        for (const auto& [key, value] : cell.thesis) {
            thesis[key] = value;
        }
        j["thesis"] = thesis;
        j["targets_met"] = c.missed.empty();
        j["missed"] = c.missed;
        ojson per_run = ojson::array();
        for (const RunResult& r : c.run_results) {
            ojson k;
            k["seed"] = r.seed;
            k["end_s"] = r.end_s;
            k["onset_s"] = number_or_null(r.onset_s);
            k["detected_s"] = number_or_null(r.detected_s);
            k["first_fault_s"] = number_or_null(r.first_fault_s);
            k["first_fault_kind"] = r.first_fault_kind;
            k["override_s"] = number_or_null(r.override_s);
            k["override"] = r.override_action;
            k["landed_s"] = number_or_null(r.landed_s);
            k["touchdown_mps"] = number_or_null(r.touchdown_mps);
            k["crashed"] = r.crashed;
            if (r.override_s) {
                k["v_true_override_mps"] = r.v_true_override_mps;
                k["v_est_override_mps"] = r.v_est_override_mps;
            }
            k["ground_distance_m"] = number_or_null(r.ground_distance_m);
            k["ground_distance_from_loss_m"] = number_or_null(r.ground_distance_from_loss_m);
            if (suite.unbalance) {
                k["damaged"] = r.unbalance_damaged;
                k["unbalance_mg_mm"] = r.unbalance_mg_mm;
            }
            per_run.push_back(std::move(k));
        }
        j["per_run"] = std::move(per_run);
        cells.push_back(std::move(j));
    }
    doc["cells"] = std::move(cells);
    return doc.dump(2) + "\n";
}

std::string to_markdown(const Suite& suite, const Evaluation& e, const std::string& command,
                        const std::string& plot_prefix,
                        std::vector<std::pair<std::string, std::string>>& plots) {
    std::string md = "# cfguard evaluate: " + suite.name + "\n\n";
    if (!suite.description.empty()) {
        md += suite.description + "\n\n";
    }
    md += "`" + command + "`: " + std::to_string(e.runs_per_cell) + " runs per cell, seeds " +
          std::to_string(e.seed) + "…" +
          std::to_string(e.seed + static_cast<std::uint64_t>(std::max(e.runs_per_cell, 1)) - 1) +
          (e.complete ? "" : " (**interrupted: incomplete**)") + ".\n\n";
    if (e.stock) {
        md +=
            "Watched as **stock firmware**: the sweep channel predicted on the ground from the "
            "logged angles of photodiode 0 and the logged estimate at 100 Hz, outages from the "
            "stations in use (`lighthouse.bsActive`); the overrides are flown by the simulated "
            "supervisor's plan, not streamed as the gateway streams them to stock firmware.\n\n";
    }
    md +=
        "| cell | runs | triggers | false alarms | TTD mean [s] | TTD p90 [s] | ground distance "
        "from the override [m] | … from the positions' loss [m] | v̄_d est. / true [m/s] | "
        "crashes | thesis | target |\n";
    md += "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < e.cells.size(); ++i) {
        const CellResult& c = e.cells[i];
        const Cell& cell = suite.cells[i];
        std::string thesis;
        for (const auto& [key, value] : cell.thesis) {
            const bool whole = value == std::floor(value) && std::abs(value) < 1e9;
            thesis += (thesis.empty() ? "" : ", ") + key + " " + fixed(value, whole ? 0 : 2);
        }
        std::string target = "–";
        const Target& t = cell.target;
        if (t.max_triggers || t.min_trigger_fraction || t.max_false_alarms || t.max_ttd_mean_s ||
            t.max_ground_distance_m || t.max_crashes) {
            target = "met";
            if (!c.missed.empty()) {
                target = "**missed**:";
                for (const auto& m : c.missed) {
                    target += " " + m + ";";
                }
            }
        }
        std::string v = "–";
        if (c.v_est_levelout_mps && c.v_true_levelout_mps) {
            v = fixed(c.v_est_levelout_mps) + " / " + fixed(c.v_true_levelout_mps);
        }
        md += "| " + c.name + " | " + std::to_string(c.runs) + " | " + std::to_string(c.triggers) +
              " | " + std::to_string(c.false_alarms) + " | " + fixed(c.ttd_mean_s) + " | " +
              fixed(c.ttd_p90_s) + " | " + fixed(c.ground_distance_m) + " | " +
              fixed(c.ground_distance_from_loss_m) + " | " + v + " | " + std::to_string(c.crashes) +
              " | " + (thesis.empty() ? "–" : thesis) + " | " + target + " |\n";
    }
    md += "\nTriggers: runs whose `" +
          (suite.cells.empty() ? std::string("detect") : suite.cells.front().detect) +
          "` decision came at or after the fault onset (in a nominal cell: at all); false alarms: "
          "runs with any fault before the onset (nominal: at all); times to detection from the "
          "onset, over triggered runs; ground distance from the override to touchdown "
          "(truth, horizontal).\n";
    if (!plot_prefix.empty() && suite.plot != Plot::kNone) {
        md += "\n## First run of each cell\n\n";
        for (std::size_t i = 0; i < e.cells.size(); ++i) {
            const CellResult& c = e.cells[i];
            if (c.run_results.empty()) {
                continue;
            }
            const std::string file = plot_prefix + c.name + ".svg";
            plots.emplace_back(file, plot_run(suite.plot, c.name, c.run_results.front()));
            const auto slash = file.find_last_of('/');
            const std::string link = slash == std::string::npos ? file : file.substr(slash + 1);
            md += "![" + c.name + "](" + link + ")\n";
        }
    }
    return md;
}

}  // namespace cfguard::evaluate
