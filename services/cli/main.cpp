// SPDX-License-Identifier: Apache-2.0
// `cfguard`: the umbrella command line. Each subcommand is a thin adapter over core/.
#include <CLI/CLI.hpp>
#include <iostream>
#include <map>

#include "detect_command.hpp"

int main(int argc, char** argv) {
    CLI::App app{"cfguard: fault monitoring for Crazyflie fleets"};
    app.set_version_flag("--version", "cfguard " CFGUARD_VERSION);
    app.require_subcommand(1);

    cfguard::svc::DetectOptions detect;
    auto* cmd = app.add_subcommand(
        "detect",
        "Run the residual, outage, deck and user-rule detectors over recorded JSON lines "
        "(format: docs/detect.md) and write one JSON line per event");
    cmd->add_option("--config", detect.config_path,
                    "Detector config (JSON, schema config/detectors.schema.json); "
                    "default: built-in defaults, identical to config/detectors.json")
        ->check(CLI::ExistingFile);
    cmd->add_option("--input", detect.input_path, "Input JSON lines, '-' for stdin")
        ->capture_default_str();
    cmd->add_option("--output", detect.output_path, "Output file, '-' for stdout")
        ->capture_default_str();
    const std::map<std::string, cfguard::svc::OutputFormat> formats{
        {"jsonl", cfguard::svc::OutputFormat::kJsonl},
        {"table", cfguard::svc::OutputFormat::kTable}};
    cmd->add_option("--format", detect.format,
                    "jsonl: one event per line; table: readable fault timeline")
        ->transform(CLI::CheckedTransformer(formats, CLI::ignore_case))
        ->default_str("jsonl");
    cmd->add_flag("!--no-progress", detect.progress, "Do not show progress on a terminal");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        // Usage errors, a missing config file among them, exit 2 like any bad config.
        return rc == 0 ? 0 : 2;
    }
    if (cmd->parsed()) {
        return cfguard::svc::run_detect(detect, std::cerr);
    }
    return 1;
}
