// SPDX-License-Identifier: Apache-2.0
#pragma once

// What every cfguard program shares, DDS or not: the stop flag its signals set and its
// configuration file. The DDS services' start-up on top of it is service.hpp.

#include <atomic>
#include <chrono>
#include <optional>
#include <string>
#include <variant>

#include "cfguard/core/config_json.hpp"

namespace cfguard::svc {

/// SIGINT and SIGTERM set the flag; programs stop their loops and shut down in order.
void install_stop_handlers();
const std::atomic<bool>& stop_requested();
/// Sets the flag as the signals do.
void request_stop();

/// The exit code of a program stopped because it stalled (service.hpp, stop_on_stall):
/// EX_TEMPFAIL, so that its supervisor (cfguard up, systemd) starts it again.
inline constexpr int kExitStalled = 75;
/// Sets the flag for a stall: exit_code() then says so.
void request_stop_stalled();
/// What a program's main returns: kExitStalled once a stall stopped it, else `rc`.
int exit_code(int rc);

/// A gap in a process's own time: it stood still (stopped, frozen, starved) for longer than
/// `limit`. Time is passed in, one call per tick of a thread that does nothing else.
class StallWatch {
public:
    using Clock = std::chrono::steady_clock;
    explicit StallWatch(Clock::duration limit) : limit_(limit) {}
    /// The time since the previous tick when it exceeds the limit, else none.
    std::optional<Clock::duration> tick(Clock::time_point now);

private:
    Clock::duration limit_;
    std::optional<Clock::time_point> last_;
};

/// Reads and validates a config file (empty path: defaults); on failure the message names the
/// file, the JSON pointer and the reason.
std::variant<core::Config, std::string> load_config(const std::string& path);

}  // namespace cfguard::svc
