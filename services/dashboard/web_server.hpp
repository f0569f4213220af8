// SPDX-License-Identifier: Apache-2.0
#pragma once

// The dashboard's HTTP and WebSocket server (Boost.Beast), on one thread of its own: the page's
// files, the live updates at /ws, the snapshot at /api/snapshot and operator requests at
// /api/operator; on a port of its own, the Foxglove WebSocket protocol. It reads the hub; it
// never blocks the DDS side (hub.hpp).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <variant>

#include "hub.hpp"
#include "reply.hpp"

namespace cfguard::dash {

struct WebServerOptions {
    std::string bind = "127.0.0.1";
    int port = 8080;       // 0: any free port (port() tells which)
    std::string web_root;  // the built page: served are exactly the files found there at start
    std::size_t max_pages = 64;  // WebSocket clients at once; one more is refused (503)
    std::int64_t flush_interval_ns = 50'000'000;  // [ns] > 0: a page's bulk writer tick
    /// The Foxglove WebSocket protocol on its own port (foxglove.hpp); -1: off, 0: any free port.
    int foxglove_port = -1;
    /// POST /api/operator, the body as sent (its Content-Type checked to be JSON).
    std::function<Reply(const std::string& body)> on_operator;
};

class WebServer {
public:
    /// Listens at once; the reason when the address cannot be bound or the web root not read.
    static std::variant<std::unique_ptr<WebServer>, std::string> start(Hub& hub,
                                                                       WebServerOptions options);
    ~WebServer();  // stops the thread, closes every connection
    WebServer(const WebServer&) = delete;
    WebServer& operator=(const WebServer&) = delete;

    [[nodiscard]] int port() const;
    [[nodiscard]] int foxglove_port() const;  // -1 when off
    [[nodiscard]] std::size_t files() const;

    struct Impl;

private:
    explicit WebServer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace cfguard::dash
