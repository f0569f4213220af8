// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>

namespace cfguard::core {

/// What a step of a fault latch changed.
enum class FaultChange { kNone, kActivated, kCleared };

struct RunTestConfig {
    int violations = 2;                     // [-] 1..kMaxViolations alarms that make a fault
    std::int64_t window_us = 150000;        // [us] >= 0, newest minus oldest of those alarms
    std::int64_t clear_after_us = 1000000;  // [us] >= 0, quiet time before a fault clears
};

/// Run test of thesis 4.2 on CUSUM alarms of one channel.
///
///   inactive --(`violations` alarms with newest - oldest <= window)--> active (window empties)
///   active   --(an update >= clear_after after the last alarm)-------> inactive
///
/// Times are vehicle time in microseconds and must not decrease. Not thread safe.
class RunTest {
public:
    static constexpr int kMaxViolations = 32;

    explicit RunTest(const RunTestConfig& config) : config_(config) {}

    /// A CUSUM alarm at t_us.
    FaultChange on_violation(std::int64_t t_us);
    /// Any update of the channel at t_us (after its alarm, if it raised one).
    FaultChange on_update(std::int64_t t_us);
    void reset();

    [[nodiscard]] bool active() const { return active_; }
    [[nodiscard]] int pending() const { return count_; }

private:
    RunTestConfig config_;
    std::array<std::int64_t, kMaxViolations> times_{};
    int head_ = 0;   // index of the oldest stored alarm
    int count_ = 0;  // alarms stored, <= config_.violations
    bool active_ = false;
    std::int64_t last_violation_us_ = 0;
};

}  // namespace cfguard::core
