// SPDX-License-Identifier: Apache-2.0
#include "runtime.hpp"

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

namespace cfguard::svc {

namespace {
std::atomic<bool> g_stop{false};
std::atomic<bool> g_stalled{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }
}  // namespace

void install_stop_handlers() {
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
}

const std::atomic<bool>& stop_requested() { return g_stop; }
void request_stop() { g_stop.store(true); }
void request_stop_stalled() {
    g_stalled.store(true);
    g_stop.store(true);
}
int exit_code(int rc) { return g_stalled.load() ? kExitStalled : rc; }

std::optional<StallWatch::Clock::duration> StallWatch::tick(Clock::time_point now) {
    const auto last = std::exchange(last_, now);
    if (last && now - *last > limit_) {
        return now - *last;
    }
    return std::nullopt;
}

std::variant<core::Config, std::string> load_config(const std::string& path) {
    if (path.empty()) {
        return core::default_config();
    }
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        return "config error: " + path + ": cannot read: " + std::strerror(errno);
    }
    std::ostringstream text;
    text << f.rdbuf();
    auto result = core::parse_config(text.str());
    if (!result.config) {
        const auto& e = result.error;
        return "config error: " + path + ": " + (e.pointer.empty() ? "" : e.pointer + ": ") +
               e.reason;
    }
    return std::move(*result.config);
}

}  // namespace cfguard::svc
