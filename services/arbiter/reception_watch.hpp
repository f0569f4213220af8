// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace cfguard::svc {

/// A detector that lives (its heartbeat comes) but no longer hears a vehicle whose telemetry
/// flows: a collapsed or stalled reader, a lost match (docs/dds.md, "A detector that stops
/// hearing"). Judged for the detectors that read the state topic, which the arbiter reads too:
/// a pair (service, vehicle) is deaf when the service's heartbeats counted no sample of the
/// vehicle for `window` while the arbiter received its states all along. Pure: time is passed
/// in; one thread at a time (the arbiter's lock).
class ReceptionWatch {
public:
    using Clock = std::chrono::steady_clock;
    struct Change {
        std::string service;
        std::string vehicle;
        bool deaf;  // true: it stopped hearing; false: it hears again
    };
    /// 0.7 s: 70 state samples at 100 Hz unheard; with the 100 ms heartbeat, reported within
    /// 1 s of the last sample taken.
    explicit ReceptionWatch(std::chrono::milliseconds window = std::chrono::milliseconds(700))
        : window_(window) {}

    /// A state sample of `vehicle` reached the arbiter.
    void telemetry(const std::string& vehicle, Clock::time_point now) { flowing_[vehicle] = now; }

    /// A heartbeat of a state-reading detector: what it received per vehicle since its last.
    std::vector<Change> heartbeat(
        const std::string& service,
        const std::vector<std::pair<std::string, std::uint32_t>>& received, Clock::time_point now) {
        std::vector<Change> out;
        for (const auto& [vehicle, n] : received) {
            auto [it, inserted] = heard_.try_emplace({service, vehicle}, now);
            if (n > 0) {
                it->second = now;
                if (deaf_.erase({service, vehicle}) > 0) {
                    out.push_back({service, vehicle, false});
                }
            }
        }
        return out;
    }

    /// The pairs that went deaf by `now`, each once until it hears again.
    std::vector<Change> check(Clock::time_point now) {
        std::vector<Change> out;
        for (const auto& [key, heard] : heard_) {
            const auto flowing = flowing_.find(key.second);
            const bool telemetry_flows = flowing != flowing_.end() &&
                                         now - flowing->second < window_ / 2 &&
                                         flowing->second > heard;
            if (telemetry_flows && now - heard > window_ && deaf_.insert(key).second) {
                out.push_back({key.first, key.second, true});
            }
        }
        return out;
    }
    /// A service gone (its liveliness lost) or restarted: judged afresh from its next heartbeat.
    void forget(const std::string& service) {
        std::erase_if(heard_, [&](const auto& e) { return e.first.first == service; });
        std::erase_if(deaf_, [&](const auto& k) { return k.first == service; });
    }

private:
    std::chrono::milliseconds window_;
    std::map<std::string, Clock::time_point> flowing_;  // vehicle → last state at the arbiter
    std::map<std::pair<std::string, std::string>, Clock::time_point> heard_;  // last heard
    std::set<std::pair<std::string, std::string>> deaf_;
};

}  // namespace cfguard::svc
