// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>

namespace cfguard::gateway::session {

/// The time the gateway's session and bridge read: `now()` for intervals and timeouts (the
/// steady clock), `stamp_ns()` for the stamps its samples carry (ns since the Unix epoch, what
/// dds::now_ns() gives the other services). In service the machine's clocks; a test passes a
/// clock it steps, so that a 300 ms timeout is 300 ms of its time and not of the machine's.
class Clock {
public:
    using time_point = std::chrono::steady_clock::time_point;
    virtual ~Clock() = default;
    [[nodiscard]] virtual time_point now() const = 0;
    [[nodiscard]] virtual std::uint64_t stamp_ns() const = 0;
};

/// The machine's clocks (one object, shared by every session).
const Clock& machine_clock();

}  // namespace cfguard::gateway::session
