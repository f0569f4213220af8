// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cfguard::dds {

/// Which vehicles of a keyed topic went silent: no sample arrived for longer than `deadline`,
/// judged on this process's clock at arrival (docs/dds.md, "Silence"). Replaces Fast DDS 2.9's
/// reader deadline, which names the wrong instance when a sample and the deadline timer meet.
/// Pure: time is passed in; one thread at a time (the reader guards it).
class Freshness {
public:
    using Clock = std::chrono::steady_clock;
    explicit Freshness(std::chrono::milliseconds deadline) : deadline_(deadline) {}

    /// A sample of `vehicle` arrived at `now`: how long it had been silent, when it was.
    std::optional<std::chrono::milliseconds> seen(const std::string& vehicle,
                                                  Clock::time_point now) {
        auto [it, inserted] = vehicles_.try_emplace(vehicle, State{now, false});
        const State before = it->second;
        it->second = State{now, false};
        if (inserted || !before.silent) {
            return std::nullopt;
        }
        return std::chrono::duration_cast<std::chrono::milliseconds>(now - before.last);
    }
    /// The vehicles whose last sample is older than the deadline at `now`, each once per
    /// silence. A vehicle never heard of is never silent.
    std::vector<std::string> expired(Clock::time_point now) {
        std::vector<std::string> out;
        for (auto& [vehicle, s] : vehicles_) {
            if (!s.silent && now - s.last > deadline_) {
                s.silent = true;
                out.push_back(vehicle);
            }
        }
        return out;
    }
    [[nodiscard]] std::chrono::milliseconds deadline() const { return deadline_; }

private:
    struct State {
        Clock::time_point last;
        bool silent;
    };
    std::chrono::milliseconds deadline_;
    std::map<std::string, State> vehicles_;
};

}  // namespace cfguard::dds
