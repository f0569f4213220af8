// SPDX-License-Identifier: Apache-2.0
#include "relay_endpoint.hpp"

namespace cfguard::gateway::app {

std::variant<std::unique_ptr<RelayEndpoint>, std::string> RelayEndpoint::open(
    const std::string& vehicle, const std::string& address, std::uint16_t port,
    std::function<void()> wake, const session::Clock& clock) {
    auto bound = link::UdpServer::bind(address, port);
    if (auto* e = std::get_if<std::string>(&bound)) {
        return "relay for " + vehicle + " on " + address + ":" + std::to_string(port) + ": " + *e;
    }
    return std::unique_ptr<RelayEndpoint>(
        new RelayEndpoint(vehicle, std::move(std::get<std::unique_ptr<link::UdpServer>>(bound)),
                          std::move(wake), clock));
}

RelayEndpoint::RelayEndpoint(std::string vehicle, std::unique_ptr<link::UdpServer> server,
                             std::function<void()> wake, const session::Clock& clock)
    : relay_(std::move(vehicle)),
      server_(std::move(server)),
      wake_(std::move(wake)),
      clock_(clock) {
    thread_ = std::thread([this] { receive_loop(); });
}

RelayEndpoint::~RelayEndpoint() {
    stop_.store(true);
    thread_.join();
}

void RelayEndpoint::receive_loop() {
    using namespace std::chrono_literals;
    while (!stop_.load()) {
        auto p = server_->receive(100ms);  // bounded, so that the destructor is seen
        if (!p) {
            continue;
        }
        {
            const std::lock_guard lock(mutex_);
            if (queue_.size() == kQueued) {
                queue_.erase(queue_.begin());
                overflowed_.fetch_add(1);
            }
            queue_.push_back({*p, clock_.now()});
        }
        wake_();
    }
}

std::vector<RelayEndpoint::Arrival> RelayEndpoint::take() {
    std::vector<Arrival> out;
    const std::lock_guard lock(mutex_);
    out.swap(queue_);
    return out;
}

void RelayEndpoint::send(std::vector<crtp::Packet>& to_client) {
    for (const auto& p : to_client) {
        server_->send(p);
    }
    to_client.clear();
}

}  // namespace cfguard::gateway::app
