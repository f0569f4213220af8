// SPDX-License-Identifier: Apache-2.0
// `cfguard`: the umbrella command line. Each subcommand is a thin adapter over core/.
#include <CLI/CLI.hpp>
#include <iostream>
#include <map>

#include "arbitrate_command.hpp"
#include "detect_command.hpp"
#include "unbalance_command.hpp"
#ifdef CFGUARD_HAVE_LINK
#include <atomic>
#include <csignal>

#include "link_command.hpp"
#endif

namespace {

void add_common(CLI::App* cmd, cfguard::svc::CommandOptions& o) {
    cmd->add_option("--config", o.config_path,
                    "Config file (JSON, schema config/detectors.schema.json); "
                    "default: built-in defaults, identical to config/detectors.json")
        ->check(CLI::ExistingFile);
    cmd->add_option("--input", o.input_path, "Input JSON lines, '-' for stdin")
        ->capture_default_str();
    cmd->add_option("--output", o.output_path, "Output JSON lines, '-' for stdout")
        ->capture_default_str();
    cmd->add_flag("!--no-progress", o.progress, "Do not show progress on a terminal");
}

#ifdef CFGUARD_HAVE_LINK
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
#endif

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"cfguard: fault monitoring for Crazyflie fleets"};
    app.set_version_flag("--version", "cfguard " CFGUARD_VERSION);
    app.require_subcommand(1);

    cfguard::svc::DetectOptions detect;
    auto* detect_cmd = app.add_subcommand(
        "detect",
        "Run the residual, outage, deck and user-rule detectors over recorded JSON lines "
        "(docs/detect.md) and write one JSON line per event");
    add_common(detect_cmd, detect);
    const std::map<std::string, cfguard::svc::OutputFormat> formats{
        {"jsonl", cfguard::svc::OutputFormat::kJsonl},
        {"table", cfguard::svc::OutputFormat::kTable}};
    detect_cmd
        ->add_option("--format", detect.format,
                     "jsonl: one event per line; table: readable fault timeline")
        ->transform(CLI::CheckedTransformer(formats, CLI::ignore_case))
        ->default_str("jsonl");

    cfguard::svc::CommandOptions arbitrate;
    auto* arbitrate_cmd = app.add_subcommand(
        "arbitrate",
        "Turn fault and state lines into severity-ordered actions, phases and Algorithm-4 "
        "setpoints, one JSON line per change of decision (docs/arbiter.md)");
    add_common(arbitrate_cmd, arbitrate);

    cfguard::svc::UnbalanceOptions unbalance;
    auto* unbalance_cmd = app.add_subcommand(
        "unbalance",
        "Estimate each propeller's unbalance from IMU and PWM lines and name the damaged one "
        "(docs/unbalance.md); one JSON object per vehicle at the end");
    add_common(unbalance_cmd, unbalance);
    unbalance_cmd
        ->add_option("--every-ms", unbalance.every_ms,
                     "Also write an estimate every N ms of vehicle time")
        ->check(CLI::Range(1, 86400000));

#ifdef CFGUARD_HAVE_LINK
    cfguard::svc::LinkOptions link;
    auto* link_cmd = app.add_subcommand(
        "link",
        "Connect to one vehicle as the official client does (udp://HOST:PORT, e.g. cfguard-sim "
        "serve), print its identity, read or write params, stream log variables as JSON lines");
    link_cmd->add_option("uri", link.uri, "Link URI: udp://HOST:PORT")->required();
    link_cmd->add_option("--log", link.log, "Variables to stream, e.g. stateEstimate.x,pm.vbat")
        ->delimiter(',');
    link_cmd->add_option("--period-ms", link.period_ms, "Log period [ms]")
        ->capture_default_str()
        ->check(CLI::Range(1, 65535));
    link_cmd->add_option("--param", link.params, "NAME to read or NAME=VALUE to write; repeatable");
    link_cmd->add_flag("--list", link.list, "Print the log and param TOCs");
    link_cmd->add_flag("--innovations", link.innovations,
                       "Stream the EKF innovations (cfguard supervisor extension)");
    link_cmd->add_option("--duration", link.duration_s, "Seconds to stream (default: until Ctrl-C)")
        ->check(CLI::Range(0.0, 86400.0));
    link_cmd->add_option("--toc-cache", link.toc_cache,
                         "TOC cache directory (default: $XDG_CACHE_HOME/cfguard/toc or "
                         "~/.cache/cfguard/toc)");
    link_cmd->add_flag("--no-cache", link.no_cache, "Always download the TOCs");
#endif
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        // Usage errors, a missing config file among them, exit 2 like any bad config.
        return rc == 0 ? 0 : 2;
    }
    if (detect_cmd->parsed()) {
        return cfguard::svc::run_detect(detect, std::cerr);
    }
    if (arbitrate_cmd->parsed()) {
        return cfguard::svc::run_arbitrate(arbitrate, std::cerr);
    }
    if (unbalance_cmd->parsed()) {
        return cfguard::svc::run_unbalance(unbalance, std::cerr);
    }
#ifdef CFGUARD_HAVE_LINK
    if (link_cmd->parsed()) {
        std::signal(SIGINT, on_signal);
        std::signal(SIGTERM, on_signal);
        return cfguard::svc::run_link(link, std::cout, std::cerr, g_stop);
    }
#endif
    return 1;
}
