// SPDX-License-Identifier: Apache-2.0
#include "gateway_node.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <map>
#include <thread>

#include "cfguard/dds/dds.hpp"
#include "service.hpp"
#include "vehicle_bridge.hpp"

namespace cfguard::gateway::app {

int run_gateway_node(int argc, char** argv) {
    CLI::App cli{
        "cfguard-gateway: connects to Crazyflies (udp://HOST:PORT, e.g. cfguard-sim serve or the "
        "firmware's SITL; radio://DONGLE/CHANNEL/RATE/ADDRESS through a Crazyradio), publishes "
        "their telemetry on DDS, executes the arbiter's overrides, and relays the lab's own "
        "clients to them (--relay)"};
    std::vector<std::string> uris;
    cli.add_option("--uri", uris,
                   "Vehicle link, NAME=URI or URI (then named cf1, cf2, ... in order); radio URIs "
                   "as cfclient writes them (docs/protocol.md); repeatable")
        ->required();
    dds::ParticipantOptions dds_options;
    dds_options.service = "cfguard-gateway";
    cfguard::svc::add_dds_options(cli, dds_options);
    std::vector<std::string> relays;
    cli.add_option("--relay", relays,
                   "A CRTP relay for the lab's own clients: NAME=PORT, where cflib and cfclient "
                   "connect to udp://ADDRESS:PORT as to the vehicle NAME (TOCs from the "
                   "gateway's copy, their setpoints held back while an override runs); "
                   "repeatable");
    std::string relay_address = "127.0.0.1";
    cli.add_option("--relay-address", relay_address,
                   "Address the relays listen on; another than loopback lets other machines "
                   "fly the vehicles")
        ->capture_default_str();
    std::string toc_cache;
    cli.add_option("--toc-cache", toc_cache, "TOC cache directory (default: none)");
    int tick_ms = 10;
    cli.add_option("--tick-ms", tick_ms,
                   "Connected vehicles are served together this often: telemetry waits at most "
                   "this long, overrides go out at once; at most 20 so that stock-firmware "
                   "setpoints stream at 50 Hz")
        ->capture_default_str()
        ->check(CLI::Range(1, 20));
    std::string config_path;
    cli.add_option("--config", config_path,
                   "Config file (config/detectors.json format); the gateway uses its "
                   "arbiter.velocity_observer, the velocity correction of a running plan while "
                   "positions are lost (default: built-in defaults, on)")
        ->check(CLI::ExistingFile);
    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = cli.exit(e);
        return rc == 0 ? 0 : 2;
    }
    std::vector<std::pair<std::string, std::string>> vehicles;
    for (std::size_t i = 0; i < uris.size(); ++i) {
        const auto eq = uris[i].find('=');
        const bool named = eq != std::string::npos && uris[i].find("://") > eq;
        std::string name = named ? uris[i].substr(0, eq) : "cf" + std::to_string(i + 1);
        std::string uri = named ? uris[i].substr(eq + 1) : uris[i];
        if (name.empty() || name.size() > 11) {
            spdlog::critical("cfguard-gateway: vehicle name '{}' must be 1..11 characters", name);
            return 2;
        }
        if (auto parsed = cfguard::gateway::link::parse_uri(uri);
            std::holds_alternative<std::string>(parsed)) {
            spdlog::critical("cfguard-gateway: {}: {}", uri, std::get<std::string>(parsed));
            return 2;
        }
        for (const auto& [other, _] : vehicles) {
            if (other == name) {
                spdlog::critical("cfguard-gateway: vehicle {} named twice", name);
                return 2;
            }
        }
        vehicles.emplace_back(std::move(name), std::move(uri));
    }

    std::map<std::string, std::uint16_t> relay_ports;
    for (const auto& r : relays) {
        const auto eq = r.find('=');
        const std::string name = r.substr(0, eq);
        int port = 0;
        try {
            std::size_t used = 0;
            port = eq == std::string::npos ? -1 : std::stoi(r.substr(eq + 1), &used);
            if (eq != std::string::npos && used != r.size() - eq - 1) {
                port = -1;
            }
        } catch (const std::exception&) {
            port = -1;
        }
        if (port < 1 || port > 65535) {
            spdlog::critical("cfguard-gateway: --relay {}: expected NAME=PORT with PORT 1..65535",
                             r);
            return 2;
        }
        if (std::none_of(vehicles.begin(), vehicles.end(),
                         [&](const auto& v) { return v.first == name; })) {
            spdlog::critical("cfguard-gateway: --relay {}: no vehicle {} (--uri NAME=URI)", r,
                             name);
            return 2;
        }
        if (!relay_ports.emplace(name, static_cast<std::uint16_t>(port)).second) {
            spdlog::critical("cfguard-gateway: --relay {}: vehicle {} has a relay already", r,
                             name);
            return 2;
        }
    }

    auto config = cfguard::svc::load_config(config_path);
    if (auto* e = std::get_if<std::string>(&config)) {
        spdlog::critical("cfguard-gateway: {}", *e);
        return 2;
    }
    const cfguard::core::DragObserverConfig velocity =
        std::get<cfguard::core::Config>(config).velocity_observer;
    // The user rules' variables ride along, by name, for cfguard-deck.
    std::vector<std::string> rule_variables;
    for (const auto& r : std::get<cfguard::core::Config>(config).detect.user_rules) {
        if (std::find(rule_variables.begin(), rule_variables.end(), r.variable) ==
            rule_variables.end()) {
            rule_variables.push_back(r.variable);
        }
    }

    auto created = dds::Participant::create(dds_options);
    if (auto* e = std::get_if<std::string>(&created)) {
        spdlog::critical("cfguard-gateway: {}", *e);
        return 2;
    }
    auto participant = std::move(std::get<std::unique_ptr<dds::Participant>>(created));
    cfguard::svc::stop_on_stall(*participant, "cfguard-gateway");
    bool ok = true;
    auto state = cfguard::svc::require(
        participant->writer<cfguard::msg::State>(dds::topic::kState, "state_writer"), ok);
    auto innovation = cfguard::svc::require(participant->writer<cfguard::msg::InnovationBatch>(
                                                dds::topic::kInnovation, "innovation_writer"),
                                            ok);
    auto imu = cfguard::svc::require(
        participant->writer<cfguard::msg::ImuBatch>(dds::topic::kImu, "imu_writer"), ok);
    auto decks = cfguard::svc::require(
        participant->writer<cfguard::msg::Decks>(dds::topic::kDecks, "decks_writer"), ok);
    auto values = cfguard::svc::require(
        participant->writer<cfguard::msg::NamedValues>(dds::topic::kValues, "values_writer"), ok);
    auto link = cfguard::svc::require(
        participant->writer<cfguard::msg::LinkStatus>(dds::topic::kLink, "link_writer"), ok);
    auto capability = cfguard::svc::require(
        participant->writer<cfguard::msg::Capability>(dds::topic::kCapability, "capability_writer"),
        ok);
    auto ack = cfguard::svc::require(
        participant->writer<cfguard::msg::OverrideAck>(dds::topic::kAck, "ack_writer"), ok);
    if (!ok) {
        return 2;
    }
    cfguard::gateway::session::SessionOptions session_options;
    if (!toc_cache.empty()) {
        session_options.toc_cache = toc_cache;
    }
    const Writers writers{publish_to(*state),      publish_to(*innovation), publish_to(*imu),
                          publish_to(*decks),      publish_to(*values),     publish_to(*link),
                          publish_to(*capability), publish_to(*ack)};
    Ticker ticker{std::chrono::milliseconds(tick_ms)};
    std::map<std::string, std::unique_ptr<VehicleBridge>> bridges;
    for (const auto& [name, uri] : vehicles) {
        std::unique_ptr<RelayEndpoint> relay;
        if (const auto port = relay_ports.find(name); port != relay_ports.end()) {
            relay = cfguard::svc::require(RelayEndpoint::open(name, relay_address, port->second,
                                                              [&ticker] { ticker.wake(); }),
                                          ok);
            if (!ok) {
                return 2;
            }
        }
        bridges[name] = std::make_unique<VehicleBridge>(name, uri, session_options, writers, ticker,
                                                        velocity, rule_variables, std::move(relay));
    }
    auto overrides = cfguard::svc::require(
        participant->reader<cfguard::msg::OverrideCommand>(
            dds::topic::kOverride, "override_reader",
            [&bridges](cfguard::msg::OverrideCommand&& c, const dds::SampleMeta&) {
                const auto found = bridges.find(c.vehicle().c_str());
                if (found != bridges.end()) {
                    found->second->enqueue(c);
                }
            }),
        ok);
    if (!ok) {
        return 2;
    }
    cfguard::svc::install_stop_handlers();
    const auto& stop = cfguard::svc::stop_requested();
    std::vector<std::thread> threads;
    threads.emplace_back([&ticker, &stop] { ticker.run(stop); });
    for (auto& [name, bridge] : bridges) {
        threads.emplace_back([&b = *bridge, &stop] { b.run(stop); });
    }
    for (auto& t : threads) {
        t.join();
    }
    // Ordered shutdown: readers and writers before the participant.
    overrides.reset();
    state.reset();
    innovation.reset();
    imu.reset();
    decks.reset();
    link.reset();
    ack.reset();
    spdlog::info("cfguard-gateway: stopped");
    return 0;
}

}  // namespace cfguard::gateway::app
