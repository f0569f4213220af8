// SPDX-License-Identifier: Apache-2.0
#include "evaluate_command.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>

#include "cfguard/evaluate/evaluate.hpp"
#include "command_io.hpp"

namespace cfguard::svc {
namespace {

std::string cell_line(const evaluate::CellResult& c) {
    char buf[256];
    const auto opt = [](const std::optional<double>& v) {
        char b[32];
        if (!v) {
            return std::string("-");
        }
        std::snprintf(b, sizeof b, "%.2f", *v);
        return std::string(b);
    };
    std::snprintf(buf, sizeof buf,
                  "%-26s %3d/%-3d triggers  %3d false  ttd %6s s  p90 %6s s  "
                  "ground %6s m (from loss %6s m)  crashes %d%s",
                  c.name.c_str(), c.triggers, c.runs, c.false_alarms, opt(c.ttd_mean_s).c_str(),
                  opt(c.ttd_p90_s).c_str(), opt(c.ground_distance_m).c_str(),
                  opt(c.ground_distance_from_loss_m).c_str(), c.crashes,
                  c.missed.empty() ? "" : "  target missed");
    return buf;
}

}  // namespace

int run_evaluate(const EvaluateOptions& o, std::ostream& out, std::ostream& err,
                 const std::atomic<bool>& stop) {
    auto loaded = load_config(o.config_path);
    if (const auto* e = std::get_if<std::string>(&loaded)) {
        err << "cfguard evaluate: " << *e << "\n";
        return 2;
    }
    const core::Config& config = std::get<core::Config>(loaded);
    const auto file = evaluate::resolve_suite(o.suite, o.suites_dir);
    const evaluate::SuiteResult parsed = evaluate::load_suite(file);
    if (!parsed.suite) {
        err << "cfguard evaluate: " << parsed.error.reason;
        if (!parsed.error.pointer.empty()) {
            err << " (at " << parsed.error.pointer << ")";
        }
        err << "\n";
        return 2;
    }
    const evaluate::Suite& suite = *parsed.suite;

    // Progress: a live line on a terminal, otherwise a line every 10 %.
    const bool tty = isatty(STDERR_FILENO) != 0;
    const auto start = std::chrono::steady_clock::now();
    std::mutex progress_mutex;
    int last_decile = 0;
    evaluate::EvaluationOptions eo;
    eo.runs = o.runs;
    eo.seed = o.seed;
    eo.jobs = o.jobs;
    eo.stock = o.stock;
    eo.stop = &stop;
    if (o.progress) {
        eo.progress = [&](int done, int total) {
            const std::lock_guard lock(progress_mutex);
            const double elapsed =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            const double left = done > 0 ? elapsed / done * (total - done) : 0.0;
            const int decile = done * 10 / total;
            if (!tty && decile == last_decile && done != total) {
                return;
            }
            last_decile = decile;
            char buf[160];
            std::snprintf(buf, sizeof buf, "cfguard evaluate %s: %d/%d runs (%d %%), %.0f s left",
                          suite.name.c_str(), done, total, done * 100 / total, left);
            err << (tty ? "\r" : "") << buf << (tty && done != total ? "" : "\n") << std::flush;
        };
    }
    const evaluate::Evaluation e = evaluate::evaluate(suite, config, eo);
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    bool ok = true;
    if (!o.json_path.empty()) {
        const std::string json = evaluate::to_json(suite, e);
        if (o.json_path == "-") {
            out << json;
        } else {
            ok = write_text_file("evaluate", o.json_path, json, err) && ok;
        }
    }
    if (!o.report_path.empty()) {
        std::vector<std::pair<std::string, std::string>> plots;
        const std::string md =
            evaluate::to_markdown(suite, e, o.command_line, plot_prefix(o.report_path), plots);
        ok = write_text_file("evaluate", o.report_path, md, err) && ok;
        for (const auto& [path, svg] : plots) {
            ok = write_text_file("evaluate", path, svg, err) && ok;
        }
    }
    if (o.json_path != "-") {
        for (const auto& c : e.cells) {
            out << cell_line(c) << "\n";
        }
    }
    out.flush();  // the table before the summary on stderr
    int runs = 0;
    double simulated_s = 0.0;
    for (const auto& c : e.cells) {
        runs += c.runs;
        for (const auto& r : c.run_results) {
            simulated_s += r.end_s;
        }
    }
    char line[200];
    std::snprintf(line, sizeof line,
                  "cfguard evaluate %s%s: %d runs, %.0f s of flight in %.2f s on %d %s (%.0fx "
                  "real time per job)\n",
                  suite.name.c_str(), o.stock ? " (stock firmware)" : "", runs, simulated_s,
                  elapsed, o.jobs, o.jobs == 1 ? "job" : "jobs",
                  elapsed > 0.0 ? simulated_s / (elapsed * o.jobs) : 0.0);
    err << line;
    if (!e.complete) {
        err << "cfguard evaluate: interrupted, the results are incomplete\n";
        return 130;
    }
    if (!ok) {
        return 1;
    }
    int missed = 0;
    for (const auto& c : e.cells) {
        for (const auto& m : c.missed) {
            err << "cfguard evaluate: " << c.name << " missed its target: " << m << "\n";
            ++missed;
        }
    }
    return o.check && missed > 0 ? 3 : 0;
}

}  // namespace cfguard::svc
