// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/clock.hpp"

namespace cfguard::gateway::session {

namespace {
class MachineClock final : public Clock {
public:
    [[nodiscard]] time_point now() const override { return std::chrono::steady_clock::now(); }
    [[nodiscard]] std::uint64_t stamp_ns() const override {
        return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              std::chrono::system_clock::now().time_since_epoch())
                                              .count());
    }
};
}  // namespace

const Clock& machine_clock() {
    static const MachineClock clock;
    return clock;
}

}  // namespace cfguard::gateway::session
