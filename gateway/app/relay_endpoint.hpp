// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "cfguard/link/link.hpp"
#include "cfguard/session/clock.hpp"
#include "cfguard/session/relay.hpp"

namespace cfguard::gateway::app {

/// A vehicle's relay on the network: the UDP endpoint a client (cflib's udp:// driver)
/// connects to, a thread that waits on it and wakes the gateway's ticker per packet, and the
/// relay's routing (session::Relay), which only the thread stepping the vehicle touches.
class RelayEndpoint {
public:
    struct Arrival {
        crtp::Packet packet;
        session::Clock::time_point at;  // on the clock the endpoint was opened with
    };
    /// Packets kept for the vehicle's next step; beyond it the oldest are dropped (counted).
    static constexpr std::size_t kQueued = 1024;

    /// Binds ADDRESS:PORT; on failure a sentence saying why. `clock`: the one the vehicle's
    /// bridge steps the relay with (it must outlive the endpoint).
    static std::variant<std::unique_ptr<RelayEndpoint>, std::string> open(
        const std::string& vehicle, const std::string& address, std::uint16_t port,
        std::function<void()> wake, const session::Clock& clock = session::machine_clock());
    ~RelayEndpoint();
    RelayEndpoint(const RelayEndpoint&) = delete;
    RelayEndpoint& operator=(const RelayEndpoint&) = delete;

    [[nodiscard]] std::uint16_t port() const { return server_->port(); }
    session::Relay& relay() { return relay_; }
    /// What the client sent since the last call.
    std::vector<Arrival> take();
    /// Sends the relay's packets for the client.
    void send(std::vector<crtp::Packet>& to_client);
    /// Packets dropped because the queue was full (the vehicle's steps stalled).
    [[nodiscard]] std::uint64_t overflowed() const { return overflowed_.load(); }

private:
    RelayEndpoint(std::string vehicle, std::unique_ptr<link::UdpServer> server,
                  std::function<void()> wake, const session::Clock& clock);
    void receive_loop();

    session::Relay relay_;
    std::unique_ptr<link::UdpServer> server_;
    std::function<void()> wake_;
    const session::Clock& clock_;
    std::mutex mutex_;
    std::vector<Arrival> queue_;  // under mutex_
    std::atomic<std::uint64_t> overflowed_{0};
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

}  // namespace cfguard::gateway::app
