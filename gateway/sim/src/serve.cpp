// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/serve.hpp"

#include <chrono>
#include <thread>

namespace cfguard::gateway::sim {

namespace {
constexpr double kBurstPackets = 10.0;  // what a rate-limited link may pass at once
}

LinkShaper::LinkShaper(const LinkBudget& budget, std::uint64_t seed)
    : budget_(budget), rng_(seed) {}

void LinkShaper::push(const crtp::Packet& p, double now_ms) {
    if (budget_.loss > 0.0 && uniform_(rng_) < budget_.loss) {
        ++lost_;
        return;
    }
    if (queue_.size() >= kQueueLimit) {
        ++dropped_;
        return;
    }
    queue_.emplace_back(now_ms + budget_.latency_ms, p);
}

void LinkShaper::release(double now_ms, std::vector<crtp::Packet>& out) {
    if (budget_.packets_per_s > 0.0) {
        tokens_ =
            std::min(kBurstPackets, tokens_ + (now_ms - last_ms_) * budget_.packets_per_s / 1000.0);
    }
    last_ms_ = now_ms;
    while (!queue_.empty() && queue_.front().first <= now_ms) {
        if (budget_.packets_per_s > 0.0) {
            if (tokens_ < 1.0) {
                return;  // the rest waits for the radio
            }
            tokens_ -= 1.0;
        }
        out.push_back(queue_.front().second);
        queue_.pop_front();
    }
}

std::variant<std::unique_ptr<SimServer>, std::string> SimServer::open(
    const std::vector<Scenario>& scenarios, const ServeOptions& options) {
    std::unique_ptr<SimServer> server(new SimServer(options));
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
        // Base port 0: every vehicle on a free port of its own (tests).
        const auto port = options.base_port == 0
                              ? std::uint16_t{0}
                              : static_cast<std::uint16_t>(options.base_port + i);
        auto bound = link::UdpServer::bind(options.bind_address, port);
        if (auto* why = std::get_if<std::string>(&bound)) {
            return "vehicle " + scenarios[i].vehicle + ": " + *why;
        }
        auto sim = std::make_unique<Simulator>(scenarios[i], scenarios[i].seed);
        auto crtp = std::make_unique<CrtpVehicle>(*sim, options.vehicle);
        const std::uint64_t seed = scenarios[i].seed * 2654435761u + i;
        server->vehicles_.push_back(std::make_unique<Vehicle>(
            Vehicle{std::move(sim), std::move(crtp),
                    std::move(std::get<std::unique_ptr<link::UdpServer>>(bound)),
                    LinkShaper(options.budget, seed), LinkShaper(options.budget, seed + 1)}));
    }
    return server;
}

void SimServer::pump(Vehicle& v) {
    const double now = static_cast<double>(v.sim->t_us()) / 1000.0;
    while (auto p = v.socket->receive(std::chrono::milliseconds(0))) {
        v.up.push(*p, now);
    }
    scratch_.clear();
    v.up.release(now, scratch_);
    std::vector<crtp::Packet> replies;
    for (const auto& p : scratch_) {
        v.crtp->receive(p, replies);
    }
    for (const auto& p : replies) {
        v.down.push(p, now);
    }
    scratch_.clear();
    v.down.release(now, scratch_);
    for (const auto& p : scratch_) {
        v.socket->send(p);
    }
}

void SimServer::step() {
    std::vector<crtp::Packet> out;
    for (auto& v : vehicles_) {
        const SupervisorState before = v->sim->supervisor_state();
        v->sim->step(nullptr, nullptr);
        if (transition_log_ && v->sim->supervisor_state() != before) {
            transition_log_(*v, before);
        }
        out.clear();
        v->crtp->tick(out);
        const double now = static_cast<double>(v->sim->t_us()) / 1000.0;
        for (const auto& p : out) {
            v->down.push(p, now);
        }
        pump(*v);
    }
}

void SimServer::run(const std::atomic<bool>& stop, double duration_s,
                    const std::function<void(const SimServer&)>& status) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    std::int64_t stepped_us = 0;
    std::int64_t next_status_us = 1000000;
    const auto limit_us = static_cast<std::int64_t>(duration_s * 1e6);
    while (!stop.load() && (limit_us <= 0 || stepped_us < limit_us)) {
        const auto wall_us =
            std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start).count();
        const auto target_us =
            static_cast<std::int64_t>(static_cast<double>(wall_us) * options_.speed);
        // Catch up with the wall clock (at most 50 ms at once, so a stall does not freeze I/O).
        for (int n = 0; stepped_us < target_us && n < 50; ++n) {
            step();
            stepped_us += Simulator::kTickUs;
        }
        if (status && stepped_us >= next_status_us) {
            status(*this);
            next_status_us += 1000000;
        }
        for (auto& v : vehicles_) {
            pump(*v);
        }
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
}

}  // namespace cfguard::gateway::sim
