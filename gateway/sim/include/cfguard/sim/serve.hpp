// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/link/link.hpp"
#include "cfguard/sim/crtp_vehicle.hpp"
#include "cfguard/sim/scenario.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::gateway::sim {

/// Lab-like radio conditions, reproducible: each direction of a vehicle's link passes at most
/// `packets_per_s` packets (0 = unlimited; a Crazyradio PA at 2M manages about 1000 with
/// payloads), loses each packet with probability `loss`, and delivers it `latency_ms` later.
/// At most 200 packets wait (the firmware's TX queue); more are dropped and counted.
struct LinkBudget {
    double packets_per_s = 0.0;
    double loss = 0.0;
    double latency_ms = 0.0;
};

/// One direction of a link under a budget, in vehicle milliseconds. Deterministic for a seed.
class LinkShaper {
public:
    LinkShaper(const LinkBudget& budget, std::uint64_t seed);
    void push(const crtp::Packet& p, double now_ms);
    /// The packets whose time has come, in order, within the rate.
    void release(double now_ms, std::vector<crtp::Packet>& out);
    [[nodiscard]] std::uint64_t lost() const { return lost_; }
    [[nodiscard]] std::uint64_t dropped() const { return dropped_; }
    static constexpr std::size_t kQueueLimit = 200;

private:
    LinkBudget budget_;
    std::mt19937_64 rng_;
    std::uniform_real_distribution<double> uniform_{0.0, 1.0};
    std::deque<std::pair<double, crtp::Packet>> queue_;
    double tokens_ = 1.0;
    double last_ms_ = 0.0;
    std::uint64_t lost_ = 0;
    std::uint64_t dropped_ = 0;
};

struct ServeOptions {
    std::string bind_address = "127.0.0.1";
    std::uint16_t base_port = 19850;  // vehicle n (from 0) on base_port + n, as CrazySim; 0 = any
    CrtpVehicleOptions vehicle;
    LinkBudget budget;
    double speed = 1.0;  // simulated seconds per wall-clock second
};

/// `cfguard-sim serve`: simulated vehicles in real time, each answering CRTP on its own UDP
/// port like a Crazyflie over the official client's UDP link.
class SimServer {
public:
    struct Vehicle {
        std::unique_ptr<Simulator> sim;
        std::unique_ptr<CrtpVehicle> crtp;
        std::unique_ptr<link::UdpServer> socket;
        LinkShaper up;
        LinkShaper down;
    };

    /// Binds every port first: on failure nothing runs and the sentence says which port.
    static std::variant<std::unique_ptr<SimServer>, std::string> open(
        const std::vector<Scenario>& scenarios, const ServeOptions& options);

    /// Runs until `stop` is set or `duration_s` of vehicle time has passed (0 = no limit),
    /// calling `status` about once per simulated second.
    void run(const std::atomic<bool>& stop, double duration_s,
             const std::function<void(const SimServer&)>& status = {});
    /// Advances every vehicle by one 1 kHz tick and moves the packets that are due.
    void step();

    /// Called after the tick in which a vehicle's supervisor changed state (the log of a run:
    /// what the vehicle did with the overrides and setpoints it was sent, tick by tick).
    using TransitionLog = std::function<void(const Vehicle&, SupervisorState from)>;
    void on_transition(TransitionLog log) { transition_log_ = std::move(log); }

    [[nodiscard]] const std::vector<std::unique_ptr<Vehicle>>& vehicles() const {
        return vehicles_;
    }

private:
    explicit SimServer(ServeOptions options) : options_(std::move(options)) {}
    void pump(Vehicle& v);

    ServeOptions options_;
    std::vector<std::unique_ptr<Vehicle>> vehicles_;
    std::vector<crtp::Packet> scratch_;
    TransitionLog transition_log_;
};

}  // namespace cfguard::gateway::sim
