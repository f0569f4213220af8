// SPDX-License-Identifier: Apache-2.0
// `cfguard-sim run`: one simulated Crazyflie, headless, as fast as the CPU allows.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "cfguard/sim/serve.hpp"
#include "cfguard/sim/simulator.hpp"
#include "runtime.hpp"

namespace {

std::optional<cfguard::gateway::sim::Scenario> load_scenario(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream text;
    text << f.rdbuf();
    const auto parsed = cfguard::gateway::sim::parse_scenario(text.str());
    if (!parsed.scenario) {
        std::cerr << "cfguard-sim: scenario error: " << path << ": "
                  << (parsed.error.pointer.empty() ? "" : parsed.error.pointer + ": ")
                  << parsed.error.reason << '\n';
    }
    return parsed.scenario;
}

/// A room's base station failing for every vehicle at once: "STATION@SECONDS".
std::optional<cfguard::gateway::sim::FaultInjection> parse_station_down(const std::string& text) {
    const auto at = text.find('@');
    if (at != 1 || (text[0] != '0' && text[0] != '1')) {
        return std::nullopt;
    }
    double seconds = -1.0;
    std::size_t used = 0;
    try {
        seconds = std::stod(text.substr(2), &used);
    } catch (const std::exception&) {
        return std::nullopt;
    }
    if (used != text.size() - 2 || !std::isfinite(seconds) || seconds < 0.0) {
        return std::nullopt;
    }
    cfguard::gateway::sim::FaultInjection f;
    f.type = cfguard::gateway::sim::FaultInjection::Type::kPartialOutage;
    f.basestation = text[0] - '0';
    f.at_s = seconds;
    return f;
}

int serve(const std::vector<std::string>& paths, const cfguard::gateway::sim::ServeOptions& options,
          const std::vector<cfguard::gateway::sim::FaultInjection>& room_faults,
          double duration_s) {
    namespace sim = cfguard::gateway::sim;
    std::vector<sim::Scenario> scenarios;
    for (const auto& path : paths) {
        auto s = load_scenario(path);
        if (!s) {
            return 2;
        }
        s->faults.insert(s->faults.end(), room_faults.begin(), room_faults.end());
        scenarios.push_back(*s);
    }
    for (const auto& f : room_faults) {
        std::cerr << "cfguard-sim: base station " << f.basestation
                  << " goes down for every vehicle at " << f.at_s << " s\n";
    }
    auto opened = sim::SimServer::open(scenarios, options);
    if (const auto* why = std::get_if<std::string>(&opened)) {
        std::cerr << "cfguard-sim: " << *why << '\n';
        return 1;
    }
    auto& server = *std::get<std::unique_ptr<sim::SimServer>>(opened);
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
        std::cerr << "cfguard-sim: " << scenarios[i].vehicle << " on udp://" << options.bind_address
                  << ':' << server.vehicles()[i]->socket->port() << " (protocol "
                  << options.vehicle.protocol_version << ")\n";
    }
    server.on_transition([](const sim::SimServer::Vehicle& v, sim::SupervisorState from) {
        const auto name = [](sim::SupervisorState s) {
            return sim::kSupervisorStateNames[static_cast<std::size_t>(s)];
        };
        std::ostringstream at;
        at << std::fixed << std::setprecision(3) << static_cast<double>(v.sim->t_us()) / 1e6;
        std::cerr << "cfguard-sim: " << v.sim->scenario().vehicle << ": t=" << at.str()
                  << " s supervisor " << name(from) << " -> " << name(v.sim->supervisor_state())
                  << '\n';
    });
    cfguard::svc::install_stop_handlers();
    server.run(cfguard::svc::stop_requested(), duration_s, [](const sim::SimServer& s) {
        for (const auto& v : s.vehicles()) {
            const auto& st = v->crtp->stats();
            std::cerr
                << "cfguard-sim: t=" << v->sim->t_us() / 1000000 << "s "
                << v->sim->scenario().vehicle << ' '
                << sim::kSupervisorStateNames[static_cast<std::size_t>(v->sim->supervisor_state())]
                << (v->crtp->connected() ? " connected" : " idle") << " rx=" << st.received
                << " log=" << st.log_packets << " innov=" << st.innovation_packets
                << " overrides=" << st.overrides << " refused=" << st.refused << '\n';
        }
    });
    for (const auto& v : server.vehicles()) {
        std::cout << sim::summary_to_json(v->sim->summary()) << '\n';
    }
    return 0;
}

}  // namespace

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
                    "Emergency strategy for overrides: kalman, acceleration, acceleration-zero "
                    "or velocity-pwm (default: the scenario's)")
        ->check(
            CLI::IsMember({"kalman", "acceleration", "acceleration-zero", "velocity-pwm", "pwm"}));
    auto* serve_cmd = app.add_subcommand(
        "serve",
        "Run scenarios in real time, each vehicle answering CRTP like a Crazyflie on its own UDP "
        "port (base port + n), for cfguard's gateway and the official client (udp://HOST:PORT)");
    std::vector<std::string> serve_paths;
    cfguard::gateway::sim::ServeOptions serve_options;
    double serve_duration = 0.0;
    serve_cmd->add_option("--scenario", serve_paths, "Scenario file (JSON), once per vehicle")
        ->required()
        ->check(CLI::ExistingFile);
    serve_cmd
        ->add_option("--port", serve_options.base_port,
                     "UDP port of the first vehicle (the others follow it; 0 = free ports)")
        ->capture_default_str()
        ->check(CLI::Range(0, 65535));
    serve_cmd
        ->add_option("--bind", serve_options.bind_address,
                     "Address to bind (keep 127.0.0.1 unless the lab network is meant)")
        ->capture_default_str();
    serve_cmd
        ->add_option("--protocol", serve_options.vehicle.protocol_version,
                     "CRTP protocol version to report (8..12)")
        ->capture_default_str()
        ->check(CLI::Range(8, 12));
    bool stock = false;
    serve_cmd->add_flag("--stock", stock,
                        "Stock firmware: no cfguard supervisor extension (no app-channel "
                        "overrides, no innovation stream)");
    std::vector<std::string> station_down;
    serve_cmd->add_option("--station-down", station_down,
                          "STATION@SECONDS: base station 0 or 1 of the room fails for every "
                          "vehicle at once, at that time of each vehicle's scenario (repeatable)");
    serve_cmd->add_option("--duration", serve_duration, "Seconds to serve (default: until Ctrl-C)")
        ->check(CLI::Range(0.0, 86400.0));
    serve_cmd->add_option("--speed", serve_options.speed, "Simulated seconds per real second")
        ->capture_default_str()
        ->check(CLI::Range(0.01, 100.0));
    serve_cmd
        ->add_option("--rate-limit", serve_options.budget.packets_per_s,
                     "Packets per second each way per vehicle (0 = unlimited)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 100000.0));
    serve_cmd
        ->add_option("--loss", serve_options.budget.loss,
                     "Probability that a packet is lost, each way")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 1.0));
    serve_cmd
        ->add_option("--latency-ms", serve_options.budget.latency_ms, "Added one-way latency [ms]")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 10000.0));
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }

    if (serve_cmd->parsed()) {
        serve_options.vehicle.extension = !stock;
        std::vector<cfguard::gateway::sim::FaultInjection> room_faults;
        for (const auto& text : station_down) {
            const auto f = parse_station_down(text);
            if (!f) {
                std::cerr << "cfguard-sim serve: --station-down '" << text
                          << "' is not STATION@SECONDS (station 0 or 1, seconds >= 0, e.g. 1@20)\n";
                return 2;
            }
            room_faults.push_back(*f);
        }
        return serve(serve_paths, serve_options, room_faults, serve_duration);
    }
    const auto loaded = load_scenario(scenario_path);
    if (!loaded) {
        return 2;
    }
    cfguard::gateway::sim::Scenario scenario = *loaded;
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
        scenario.strategy.strategy = *cfguard::gateway::sim::parse_strategy(strategy);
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
