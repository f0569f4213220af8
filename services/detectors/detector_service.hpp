// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <queue>
#include <string>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/core/detector_engine.hpp"
#include "cfguard/dds/dds.hpp"

namespace cfguard::svc {

/// Which detectors of the engine a service runs (one executable each).
enum class DetectorService { kResidual, kOutage, kDeck };

/// The engine configured for one service: the residual service keeps only the residual
/// channels, the outage service only the tick monitor, the deck service the one-wire check and
/// the user rules.
core::DetectorConfig config_for(DetectorService which, const core::DetectorConfig& all);

/// Telemetry arrives on three topics whose samples can overtake each other by a batch (an
/// innovation batch carries up to ~20 ms of updates). Samples are held `hold` of host time and
/// released in vehicle-time order, so the engine sees one time-ordered stream per vehicle.
template <class T>
class TimeOrder {
public:
    explicit TimeOrder(std::chrono::milliseconds hold) : hold_(hold) {}
    void push(std::int64_t t_us, T item, std::chrono::steady_clock::time_point arrived) {
        heap_.push({t_us, seq_++, arrived, std::move(item)});
    }
    /// Items whose hold has passed, oldest vehicle time first.
    template <class F>
    void release(std::chrono::steady_clock::time_point now, F&& f) {
        while (!heap_.empty() && heap_.top().arrived + hold_ <= now) {
            Held h = heap_.top();
            heap_.pop();
            f(h.item);
        }
    }
    [[nodiscard]] std::size_t size() const { return heap_.size(); }

private:
    struct Held {
        std::int64_t t_us;
        std::uint64_t seq;
        std::chrono::steady_clock::time_point arrived;
        T item;
        bool operator>(const Held& o) const { return t_us != o.t_us ? t_us > o.t_us : seq > o.seq; }
    };
    std::chrono::milliseconds hold_;
    std::uint64_t seq_ = 0;
    std::priority_queue<Held, std::vector<Held>, std::greater<>> heap_;
};

/// The processing of a detector service without DDS: DDS samples in, fault events out.
class DetectorCore {
public:
    DetectorCore(DetectorService which, const core::DetectorConfig& config, std::string source);

    void on_state(const msg::State& s, const dds::SampleMeta& meta,
                  std::vector<msg::FaultEvent>& out);
    void on_innovations(const msg::InnovationBatch& b, const dds::SampleMeta& meta,
                        std::vector<msg::FaultEvent>& out);
    void on_decks(const msg::Decks& d, const dds::SampleMeta& meta,
                  std::vector<msg::FaultEvent>& out);

    [[nodiscard]] const core::DetectorEngine& engine() const { return engine_; }
    [[nodiscard]] std::vector<std::string> vehicles() const;

private:
    void publish(const std::vector<core::DetectionEvent>& events, std::uint64_t received_ns,
                 const dds::SampleMeta& meta, std::vector<msg::FaultEvent>& out);

    core::DetectorEngine engine_;
    std::string source_;
    std::map<std::string, std::uint64_t> seq_;
    std::vector<core::DetectionEvent> scratch_;
};

/// `cfguard-residual`, `cfguard-outage`, `cfguard-deck`: returns the exit code.
int run_detector_service(DetectorService which, int argc, char** argv);

}  // namespace cfguard::svc
