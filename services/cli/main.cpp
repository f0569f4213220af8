// SPDX-License-Identifier: Apache-2.0
// `cfguard`: the umbrella command line. Each subcommand is a thin adapter over core/.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <map>

#include "arbitrate_command.hpp"
#include "detect_command.hpp"
#include "estimate_command.hpp"
#include "import_command.hpp"
#include "security_command.hpp"
#include "truth_command.hpp"
#include "unbalance_command.hpp"
#include "up_command.hpp"

#include <filesystem>
#ifdef CFGUARD_HAVE_LINK
#include "link_command.hpp"
#endif
#ifdef CFGUARD_HAVE_DDS
#include "dds_options.hpp"
#include "dds_tools.hpp"
#include "export_command.hpp"
#include "replay_command.hpp"
#include "whatif_command.hpp"
#endif
#ifdef CFGUARD_HAVE_EVALUATE
#include "evaluate_command.hpp"
#include "tune_command.hpp"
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

/// The directory of this executable: the services are beside it.
std::string bin_dir() {
    std::error_code ec;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::string(".") : self.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
    // stdout carries the commands' data (JSON lines, tables, reports): log lines go to stderr.
    spdlog::set_default_logger(spdlog::stderr_color_mt("cfguard"));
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

    cfguard::svc::ImportOptions import_opts;
    auto* import_cmd = app.add_subcommand(
        "import", "Turn a vehicle's own recordings into the JSON lines cfguard's commands read");
    import_cmd->require_subcommand(1);
    auto* usdlog_cmd = import_cmd->add_subcommand(
        "usdlog",
        "Decode a Crazyflie uSD-card event log (any events: its header names them) into one JSON "
        "line per record, plus the imu and sweep lines cfguard estimate reads "
        "(docs/real-flights.md)");
    usdlog_cmd->add_option("file", import_opts.input_path, "The log file (e.g. log00)")
        ->required()
        ->check(CLI::ExistingFile);
    usdlog_cmd->add_option("--vehicle", import_opts.vehicle,
                           "Vehicle name in the lines (default: the file's name)");
    usdlog_cmd->add_option("--output", import_opts.output_path, "JSON lines file, '-' for stdout")
        ->capture_default_str();
    usdlog_cmd->add_flag("--sensors-only", import_opts.sensors_only,
                         "Write only the normalised imu and sweep lines");

    cfguard::svc::EstimateOptions estimate;
    auto* estimate_cmd = app.add_subcommand(
        "estimate",
        "Run the Crazyflie's on-board EKF (Lighthouse V2 sweeps, outlier filter) over a real "
        "flight's imu and sweep lines (cfguard import usdlog) and write the state and update "
        "lines cfguard detect reads (docs/real-flights.md)");
    estimate_cmd->add_option("--input", estimate.input_path, "Sensor JSON lines, '-' for stdin")
        ->capture_default_str();
    estimate_cmd->add_option("--output", estimate.output_path, "JSON lines, '-' for stdout")
        ->capture_default_str();
    estimate_cmd
        ->add_option("--geometry", estimate.geometry_path,
                     "Lighthouse system configuration (YAML, as the official client saves it)")
        ->required()
        ->check(CLI::ExistingFile);
    estimate_cmd->add_option("--drop", estimate.drop,
                             "START:END in seconds of vehicle time: leave out the sweeps in it "
                             "(a total outage put into a real flight); repeatable");
    estimate_cmd->add_option("--sweep-noise", estimate.noise,
                             "K:FROM: add K sigma_R of Gaussian noise to every sweep angle from "
                             "FROM seconds of vehicle time on (thesis 5.1)");
    estimate_cmd
        ->add_option("--noise-station", estimate.noise_station,
                     "Only this base station's sweeps get the --sweep-noise (a reflection, a "
                     "misaligned station); default every station's")
        ->check(CLI::Range(0, 15));
    estimate_cmd->add_option("--seed", estimate.seed, "Seed of the added noise")
        ->capture_default_str();
    estimate_cmd->add_flag("--drag-observer", estimate.drag_observer,
                           "Run the drag velocity observer (docs/arbiter.md) beside the EKF: state "
                           "lines get vel_corrected, the x-y velocity it corrects to");
    estimate_cmd
        ->add_option("--motion", estimate.motion,
                     "What the EKF is told of the vehicle: flying (only the body-z accelerometer "
                     "drives velocity, as on board with the motors on), carried (the whole "
                     "accelerometer), or auto (carried while the low-passed lateral specific "
                     "force exceeds 1 m/s^2, which rotor drag alone does not reach)")
        ->capture_default_str();
    estimate_cmd->add_flag("!--no-progress", estimate.progress, "No progress on a terminal");

    cfguard::svc::TruthOptions truth;
    auto* truth_cmd = app.add_subcommand(
        "truth",
        "Align a motion-capture track with a real flight: fit the mocap clock's offset and rate "
        "(and, for a track in its own frame, the frame) from the flight's own sweep angles and "
        "write the track in vehicle time as truth lines (pos, vel, rpy; docs/real-flights.md)");
    truth_cmd
        ->add_option("--input", truth.input_path,
                     "Sensor JSON lines (cfguard import usdlog), '-' for stdin")
        ->capture_default_str();
    truth_cmd->add_option("--output", truth.output_path, "Truth JSON lines, '-' for stdout")
        ->capture_default_str();
    truth_cmd
        ->add_option("--geometry", truth.geometry_path,
                     "Lighthouse system configuration (YAML, as the official client saves it)")
        ->required()
        ->check(CLI::ExistingFile);
    truth_cmd
        ->add_option("--mocap", truth.mocap_path,
                     "Motion capture: CSV in the Lighthouse frame with timestamp (s, ms, us or ns, "
                     "told from the sample interval), x, y, z [m], q0..q3 (quaternion x, y, z, w); "
                     "or a NumPy .npy (N x 4: t, x, y, z; NaN where lost) in the mocap's own "
                     "frame, whose rotation and translation are then fitted too")
        ->required()
        ->check(CLI::ExistingFile);
    truth_cmd->add_flag("--residuals", truth.residuals,
                        "Also write a sweep_residual line per sweep: the measured angle minus the "
                        "one predicted from the mocap pose [rad] (for a .npy, per centre sweep: "
                        "the four photodiodes' mean, marked \"centre\": true)");

    cfguard::svc::SecurityInitOptions security_init;
    auto* security_cmd = app.add_subcommand(
        "security", "DDS-Security for a lab: its CA, identities and signed permissions");
    security_cmd->require_subcommand(1);
    auto* security_init_cmd = security_cmd->add_subcommand(
        "init",
        "Make DIR: the lab's CA (OpenSSL, ECDSA P-256), the signed governance (authentication "
        "required; overrides, faults and telemetry encrypted) and per process a certificate, a "
        "key and signed permissions by its role: only the arbiter writes overrides, only "
        "gateways telemetry and acks, detectors faults and health, dashboards operator requests; "
        "every role reads. An existing CA and identities are kept, missing identities added. A "
        "lab file's \"security\": DIR then turns it on for cfguard up and the units");
    security_init_cmd->add_option("dir", security_init.dir, "The security directory")->required();
    security_init_cmd
        ->add_option("--lab", security_init.lab,
                     "Lab file: an identity per service, named as the service (default: one per "
                     "program, and replay); tools is always made, for cfguard echo and watch")
        ->check(CLI::ExistingFile);
    security_init_cmd->add_option("--days", security_init.days, "Validity of the certificates")
        ->capture_default_str()
        ->check(CLI::Range(1, 3650));
    cfguard::svc::UpOptions up;
    auto* up_cmd = app.add_subcommand(
        "up",
        "Start a lab (config/lab-sim.json): the simulator's vehicles if it lists any, the gateway, "
        "detectors and arbiter, each restarted with back-off when it crashes; Ctrl-C stops all");
    up_cmd->add_option("--config", up.config_path, "Lab file (JSON, config/lab.schema.json)")
        ->required()
        ->check(CLI::ExistingFile);
    up_cmd->add_option("--duration", up.duration_s, "Seconds to run (default: until Ctrl-C)")
        ->check(CLI::Range(0.0, 864000.0));
    up_cmd->add_flag("!--no-color", up.color, "No colours in the log prefixes");
    up_cmd->add_option("--exec", up.exec,
                       "Become only this process of the lab, as a systemd unit runs it (no "
                       "restarts, no prefixes): a service's name, or the program of the lab's "
                       "only service that runs it (cfguard-gateway)");
    up_cmd->add_flag("--list", up.list,
                     "Print the lab's environment and each process's command line, start "
                     "nothing");
#ifdef CFGUARD_HAVE_DDS
    cfguard::svc::DiscoveryServerOptions ds;
    auto* ds_cmd = app.add_subcommand(
        "discovery-server",
        "Run a Fast DDS discovery server, so that the services on several machines find each "
        "other without multicast (they then take --discovery-server ADDR:PORT); its QoS file's "
        "transports must reach the listening address");
    ds_cmd->add_option("--listen", ds.listen, "ADDR:PORT the clients reach it on")
        ->capture_default_str();
    ds_cmd->add_option("--id", ds.id, "Server id: its position in the clients' list")
        ->capture_default_str()
        ->check(CLI::Range(0, 255));
    ds_cmd->add_option("--duration", ds.duration_s, "Seconds to run (default: until Ctrl-C)")
        ->check(CLI::Range(0.0, 864000.0));
    ds_cmd->add_option("--qos", ds.dds.qos_file,
                       "QoS profile file (default $FASTRTPS_DEFAULT_PROFILES_FILE or "
                       "config/qos/cfguard.xml)");
    cfguard::svc::EchoOptions echo;
    echo.dds.batch_scheduling = true;  // a subscriber of telemetry, like the services
    auto* echo_cmd = app.add_subcommand(
        "echo",
        "Print each sample of a cfguard topic as one JSON line (state, innovation, imu, "
        "decks, values, link, capability, fault, fleet, unbalance, residual, heartbeat, "
        "override, ack, operator)");
    echo_cmd->add_option("topic", echo.topic, "Topic: short name or cfguard/... name")->required();
    echo_cmd->add_option("--vehicle", echo.vehicle,
                         "Only this vehicle (fleet: the common causes that cover it)");
    echo_cmd->add_option("--count", echo.count, "Stop after N samples");
    echo_cmd->add_option("--duration", echo.duration_s, "Stop after S seconds")
        ->check(CLI::Range(0.0, 864000.0));
    cfguard::svc::add_dds_options(*echo_cmd, echo.dds);
    cfguard::svc::TopicsOptions topics;
    topics.dds.batch_scheduling = true;
    auto* topics_cmd = app.add_subcommand(
        "topics",
        "List the topics seen on the DDS domain with their writers and readers, and for "
        "cfguard's topics the samples per second and the vehicles (listens --duration s)");
    topics_cmd->add_option("--duration", topics.duration_s, "Seconds to listen")
        ->capture_default_str()
        ->check(CLI::Range(0.5, 3600.0));
    topics_cmd->add_flag("--json", topics.json, "One JSON document instead of the table");
    cfguard::svc::add_dds_options(*topics_cmd, topics.dds);
    cfguard::svc::WatchOptions watch;
    watch.dds.batch_scheduling = true;
    auto* watch_cmd = app.add_subcommand(
        "watch",
        "Live status line per vehicle from the DDS topics (flying, ground, landed; no-link when "
        "the gateway lost its radio link, SILENT when the gateway itself fell silent), then a "
        "timeline per vehicle: faults, actions, phases, touchdown, override latencies");
    watch_cmd->add_option("--duration", watch.duration_s, "Seconds to watch (default: Ctrl-C)")
        ->check(CLI::Range(0.0, 864000.0));
    watch_cmd->add_option("--interval", watch.interval_s, "Seconds between status lines")
        ->capture_default_str()
        ->check(CLI::Range(0.1, 3600.0));
    watch_cmd->add_option("--json", watch.json_path, "Also write the summary as JSON here");
    cfguard::svc::add_dds_options(*watch_cmd, watch.dds);
    cfguard::svc::ExportOptions exporting;
    auto* export_cmd = app.add_subcommand(
        "export",
        "Turn a recording of cfguard-recorder into the JSON lines of cfguard detect / arbitrate "
        "/ unbalance (state, update, imu, decks, fault), in vehicle-time order per vehicle");
    export_cmd->add_option("recording", exporting.recording, "Recording file (SQLite)")
        ->required()
        ->check(CLI::ExistingFile);
    export_cmd->add_option("--vehicle", exporting.vehicle, "Only this vehicle");
    export_cmd->add_option("--output", exporting.output, "JSON lines file, '-' for stdout")
        ->capture_default_str();
    export_cmd
        ->add_option("--types", exporting.types,
                     "Line types to write: state,update,imu,decks,var,fault (default: all)")
        ->delimiter(',');
    export_cmd->add_flag("--info", exporting.info,
                         "Print the recording's meta data and samples per topic instead");
    cfguard::svc::ReplayOptions replay;
    auto* replay_cmd = app.add_subcommand(
        "replay",
        "Republish a recording's telemetry on DDS as it was recorded (same samples, same vehicle "
        "times, paced by their arrival at the recorder) for running detectors and arbiter");
    replay_cmd->add_option("recording", replay.recording, "Recording file (SQLite)")
        ->required()
        ->check(CLI::ExistingFile);
    replay_cmd->add_option("--speed", replay.speed, "Times real time; 0: as fast as possible")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 1000.0));
    replay_cmd->add_option("--vehicle", replay.vehicle, "Only this vehicle");
    replay_cmd->add_flag("--all", replay.all_topics,
                         "Also republish the recorded faults, health, overrides and acks");
    replay_cmd->add_option("--wait", replay.wait_s, "Seconds to wait for readers to match")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 600.0));
    cfguard::svc::add_dds_options(*replay_cmd, replay.dds);
    cfguard::svc::WhatifOptions whatif;
    auto* whatif_cmd = app.add_subcommand(
        "whatif",
        "Re-decide a recording offline with another configuration (detectors and arbiter) and "
        "print what would have happened differently: faults and actions gained, lost, moved");
    whatif_cmd->add_option("recording", whatif.recording, "Recording file (SQLite)")
        ->required()
        ->check(CLI::ExistingFile);
    whatif_cmd->add_option("--config", whatif.config_path, "The configuration to try")
        ->required()
        ->check(CLI::ExistingFile);
    whatif_cmd
        ->add_option("--base", whatif.base_path,
                     "The configuration to compare with (default: built-in defaults)")
        ->check(CLI::ExistingFile);
    whatif_cmd->add_option("--vehicle", whatif.vehicle, "Only this vehicle");
    whatif_cmd->add_flag("--json", whatif.json, "Write the changes as JSON");
#endif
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
#ifdef CFGUARD_HAVE_EVALUATE
    cfguard::svc::EvaluateOptions evaluate;
    auto* evaluate_cmd = app.add_subcommand(
        "evaluate",
        "Fly a suite of simulated scenarios (config/suites/) closed-loop with the detectors and "
        "the arbiter, no DDS, and report triggers, false alarms, time to detection and ground "
        "distance per cell beside the thesis' figures (docs/evaluation.md)");
    evaluate_cmd
        ->add_option(
            "--suite", evaluate.suite,
            "Suite name (thesis-5.1, thesis-5.3, thesis-5.4, outage, deck, robustness) or file")
        ->required();
    evaluate_cmd->add_option("--suites-dir", evaluate.suites_dir, "Where suite names are found")
        ->capture_default_str();
    evaluate_cmd
        ->add_option("--config", evaluate.config_path,
                     "Detector and arbiter config (default: built-in, = config/detectors.json)")
        ->check(CLI::ExistingFile);
    evaluate_cmd->add_option("--runs", evaluate.runs, "Runs per cell")
        ->capture_default_str()
        ->check(CLI::Range(1, 100000));
    evaluate_cmd->add_option("--seed", evaluate.seed, "Run i of each cell uses seed + i")
        ->capture_default_str();
    evaluate_cmd->add_option("--jobs", evaluate.jobs, "Worker threads")
        ->capture_default_str()
        ->check(CLI::Range(1, 256));
    evaluate_cmd->add_option("--json", evaluate.json_path,
                             "Write the results as JSON ('-': stdout)");
    evaluate_cmd->add_option("--report", evaluate.report_path,
                             "Write a Markdown report, with SVG plots beside it");
    evaluate_cmd->add_flag("--check", evaluate.check, "Exit 3 when a cell misses its target");
    evaluate_cmd->add_flag("--stock", evaluate.stock,
                           "Watch the vehicles as stock firmware: the sweep channel predicted "
                           "from the logged angles and estimate (100 Hz), outages from the "
                           "stations in use; overrides still flown by the simulated plan");
    evaluate_cmd->add_flag("!--no-progress", evaluate.progress, "No progress on stderr");
    cfguard::svc::TuneCommandOptions tune;
    auto* tune_cmd = app.add_subcommand(
        "tune",
        "Thresholds from nominal flights (simulated, recorded or JSON lines): NIS percentiles per "
        "channel, and the sweep "
        "CUSUM drift and intercept with no false alarm that detect 4/6/8 sigma_R noise soonest, "
        "with their false-alarm run length and delays (docs/evaluation.md)");
    tune_cmd
        ->add_option("--config", tune.config_path,
                     "Base config (default: built-in, = config/detectors.json)")
        ->check(CLI::ExistingFile);
    tune_cmd
        ->add_option("--scenario", tune.scenarios,
                     "Nominal scenario, repeatable, flown in turn (default: the thesis 5.1 "
                     "nominal default and high-speed tracks, from config/scenarios/ under the "
                     "current directory)")
        ->check(CLI::ExistingFile);
    tune_cmd
        ->add_option("--recording", tune.recordings,
                     "A recording of nominal flights (cfguard-recorder), repeatable: each "
                     "vehicle's state and innovations count as one nominal flight")
        ->check(CLI::ExistingFile);
    tune_cmd
        ->add_option("--input", tune.inputs,
                     "Nominal flights as JSON lines of state and update (e.g. cfguard estimate on "
                     "a real flight), repeatable: each vehicle counts as one nominal flight")
        ->check(CLI::ExistingFile);
    tune_cmd->add_option("--flights", tune.flights, "Nominal simulated flights (0: none)")
        ->capture_default_str()
        ->check(CLI::Range(0, 100000));
    tune_cmd->add_option("--seed", tune.seed, "Flight i uses seed + i")->capture_default_str();
    tune_cmd->add_option("--delay-runs", tune.delay_runs, "Noisy hovers per candidate and level")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    tune_cmd->add_option("--target-arl", tune.target_arl0_s, "Wanted seconds per false alarm")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 1e9));
    tune_cmd->add_option("--fragment", tune.fragment_path,
                         "Write the chosen values as a config fragment (JSON)");
    tune_cmd->add_option("--report", tune.report_path, "Write a Markdown report with plots");
    tune_cmd->add_flag("!--no-progress", tune.progress, "No progress on stderr");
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
    if (estimate_cmd->parsed()) {
        return cfguard::svc::run_estimate(estimate, std::cerr);
    }
    if (truth_cmd->parsed()) {
        return cfguard::svc::run_truth(truth, std::cerr);
    }
    if (usdlog_cmd->parsed()) {
        return cfguard::svc::run_import_usdlog(import_opts, std::cerr);
    }
    if (security_init_cmd->parsed()) {
        return cfguard::svc::run_security_init(security_init, std::cout, std::cerr);
    }
    if (up_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return cfguard::svc::run_up(up, bin_dir(), std::cout, std::cerr,
                                    cfguard::svc::stop_requested());
    }
#ifdef CFGUARD_HAVE_DDS
    if (export_cmd->parsed()) {
        return cfguard::svc::run_export(exporting, std::cout, std::cerr);
    }
    if (whatif_cmd->parsed()) {
        return cfguard::svc::run_whatif(whatif, std::cout, std::cerr);
    }
    if (replay_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return cfguard::svc::run_replay(replay, std::cout, std::cerr,
                                        cfguard::svc::stop_requested());
    }
    if (ds_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return cfguard::svc::run_discovery_server(ds, std::cout, std::cerr,
                                                  cfguard::svc::stop_requested());
    }
    if (topics_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return cfguard::svc::run_topics(topics, std::cout, std::cerr,
                                        cfguard::svc::stop_requested());
    }
    if (echo_cmd->parsed() || watch_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return echo_cmd->parsed() ? cfguard::svc::run_echo(echo, std::cout, std::cerr,
                                                           cfguard::svc::stop_requested())
                                  : cfguard::svc::run_watch(watch, std::cout, std::cerr,
                                                            cfguard::svc::stop_requested());
    }
#endif
#ifdef CFGUARD_HAVE_EVALUATE
    if (evaluate_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        for (int i = 0; i < argc; ++i) {
            evaluate.command_line += (i == 0 ? "cfguard" : std::string(" ") + argv[i]);
        }
        return cfguard::svc::run_evaluate(evaluate, std::cout, std::cerr,
                                          cfguard::svc::stop_requested());
    }
    if (tune_cmd->parsed()) {
        for (int i = 0; i < argc; ++i) {
            tune.command_line += (i == 0 ? "cfguard" : std::string(" ") + argv[i]);
        }
        if (tune.scenarios.empty() && tune.flights > 0) {
            tune.scenarios = {"config/scenarios/thesis-5.1-nominal-default.json",
                              "config/scenarios/thesis-5.1-nominal-highspeed.json"};
        }
        return cfguard::svc::run_tune(tune, std::cout, std::cerr);
    }
#endif
#ifdef CFGUARD_HAVE_LINK
    if (link_cmd->parsed()) {
        cfguard::svc::install_stop_handlers();
        return cfguard::svc::run_link(link, std::cout, std::cerr, cfguard::svc::stop_requested());
    }
#endif
    return 1;
}
