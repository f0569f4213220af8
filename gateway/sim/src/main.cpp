// SPDX-License-Identifier: Apache-2.0
// `cfguard-sim run`: one simulated Crazyflie, headless, as fast as the CPU allows.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cfguard/sim/simulator.hpp"

int main(int argc, char** argv) {
    CLI::App app{"cfguard-sim: a simulated Crazyflie 2.1 for cfguard"};
    app.require_subcommand(1);
    std::string scenario_path;
    std::string out_dir;
    std::optional<std::uint64_t> seed;
    std::optional<double> duration;
    auto* run = app.add_subcommand(
        "run",
        "Fly a scenario (config/scenarios/) and write DIR/telemetry.jsonl (input of cfguard "
        "detect/arbitrate/unbalance), DIR/truth.csv and a JSON summary on stdout");
    run->add_option("--scenario", scenario_path, "Scenario file (JSON)")
        ->required()
        ->check(CLI::ExistingFile);
    run->add_option("--seed", seed, "Random seed (default: the scenario's)");
    run->add_option("--duration", duration, "Seconds to simulate (default: the scenario's)")
        ->check(CLI::Range(0.001, 86400.0));
    run->add_option("--out", out_dir, "Output directory (created if missing)")->required();
    std::optional<double> override_at;
    std::string override_action = "descent";
    std::string override_reason = "scalar_freq";
    run->add_option("--override-at", override_at,
                    "Inject a scripted override at this vehicle time [s] (what an arbiter sent)")
        ->check(CLI::Range(0.0, 86400.0));
    run->add_option("--override-action", override_action, "Its action")
        ->check(CLI::IsMember({"levelout", "levelout_then_descent", "descent", "freefall"}))
        ->capture_default_str();
    run->add_option("--override-reason", override_reason,
                    "Its reason: the fault kind, which picks the Algorithm-4 setpoints")
        ->capture_default_str();
    std::string strategy;
    run->add_option("--strategy", strategy,
                    "Emergency strategy for overrides: kalman or velocity-pwm (default: the "
                    "scenario's; the acceleration strategies are not simulated yet)")
        ->check(CLI::IsMember({"kalman", "velocity-pwm", "pwm"}));
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }

    std::ifstream f(scenario_path, std::ios::binary);
    std::ostringstream text;
    text << f.rdbuf();
    const auto parsed = cfguard::gateway::sim::parse_scenario(text.str());
    if (!parsed.scenario) {
        std::cerr << "cfguard-sim: scenario error: " << scenario_path << ": "
                  << (parsed.error.pointer.empty() ? "" : parsed.error.pointer + ": ")
                  << parsed.error.reason << '\n';
        return 2;
    }
    cfguard::gateway::sim::Scenario scenario = *parsed.scenario;
    if (override_at) {
        cfguard::gateway::sim::FaultInjection injected;
        injected.type = cfguard::gateway::sim::FaultInjection::Type::kOverride;
        injected.at_s = *override_at;
        injected.reason = override_reason;
        for (std::size_t i = 0; i < cfguard::core::kActionNames.size(); ++i) {
            if (cfguard::core::kActionNames[i] == override_action) {
                injected.action = static_cast<cfguard::core::Action>(i);
            }
        }
        scenario.faults.push_back(injected);
    }
    if (!strategy.empty()) {
        scenario.strategy.strategy =
            strategy == "kalman" ? cfguard::core::Strategy::kKalman : cfguard::core::Strategy::kPwm;
    }
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    std::ofstream telemetry(std::filesystem::path(out_dir) / "telemetry.jsonl",
                            std::ios::binary | std::ios::trunc);
    std::ofstream truth(std::filesystem::path(out_dir) / "truth.csv",
                        std::ios::binary | std::ios::trunc);
    if (ec || !telemetry || !truth) {
        std::cerr << "cfguard-sim: cannot write to " << out_dir << ": "
                  << (ec ? ec.message() : std::strerror(errno)) << '\n';
        return 1;
    }
    cfguard::gateway::sim::Simulator sim(scenario, seed.value_or(scenario.seed));
    cfguard::gateway::sim::Simulator::write_truth_header(truth);
    const auto summary = sim.run(telemetry, truth, duration);
    telemetry.flush();
    truth.flush();
    if (!telemetry || !truth) {
        std::cerr << "cfguard-sim: error while writing to " << out_dir << '\n';
        return 1;
    }
    std::cout << cfguard::gateway::sim::summary_to_json(summary) << '\n';
    return 0;
}
