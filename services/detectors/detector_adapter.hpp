// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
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

/// The samples rejected between two counters: how many, and "n reason, m reason".
struct Rejections {
    std::uint64_t count = 0;
    std::string reasons;
};
Rejections rejected_between(const core::SampleCounters& before, const core::SampleCounters& now);

/// The warning a detector service logs each report period: how many of the samples since the
/// previous counters it rejected, and why; nothing when it rejected none. Samples going back in
/// time in numbers are also what a detector that fell behind its telemetry sees (docs/dds.md).
std::optional<std::string> rejection_report(const core::SampleCounters& before,
                                            const core::SampleCounters& now, double seconds);

/// One vehicle's telemetry in vehicle-time order without delaying the fault path. The
/// innovation updates (the run test's input) are processed as they arrive; state and deck
/// samples, which the gateway publishes up to a batch ahead of the updates of the same instant
/// (a batch carries ~20 ms), wait until the updates have passed their time, until the updates
/// have gone quiet for `quiet` (an outage), or at most `hold` of host time (a vehicle without
/// the innovation stream: then the deck service, which reads no updates, holds nothing).
template <class T>
class StreamMerge {
public:
    using Clock = std::chrono::steady_clock;
    explicit StreamMerge(std::chrono::milliseconds hold,
                         std::chrono::milliseconds quiet = std::chrono::milliseconds(150))
        : hold_(hold), quiet_(quiet) {}

    /// A state or deck sample: to `f` at once when the updates have passed its time, else held.
    template <class F>
    void push_held(std::int64_t t_us, T item, Clock::time_point arrived, F&& f) {
        if (t_us <= updates_t_us_) {
            f(item);
            return;
        }
        auto at = held_.end();
        while (at != held_.begin() && std::prev(at)->t_us > t_us) {
            --at;
        }
        held_.insert(at, Held{t_us, arrived, std::move(item)});
    }
    /// Before an update at t_us: the held samples up to t_us, in order.
    template <class F>
    void before_update(std::int64_t t_us, F&& f, Clock::time_point arrived = Clock::now()) {
        last_update_arrived_ = arrived;
        updates_t_us_ = std::max(updates_t_us_, t_us);
        while (!held_.empty() && held_.front().t_us <= t_us) {
            Held h = std::move(held_.front());
            held_.pop_front();
            f(h.item);
        }
    }
    /// Held samples whose hold has run out, or all of them when the updates are quiet.
    template <class F>
    void expire(Clock::time_point now, F&& f) {
        // Before the first update nothing says the stream is quiet: the first batch may still
        // be on its way, so states wait for it (at most the hold).
        const bool quiet = last_update_arrived_ && now - *last_update_arrived_ >= quiet_;
        while (!held_.empty() && (quiet || held_.front().arrived + hold_ <= now)) {
            Held h = std::move(held_.front());
            held_.pop_front();
            f(h.item);
        }
    }
    [[nodiscard]] std::size_t held() const { return held_.size(); }

private:
    struct Held {
        std::int64_t t_us;
        Clock::time_point arrived;
        T item;
    };
    std::chrono::milliseconds hold_;
    std::chrono::milliseconds quiet_;
    std::optional<Clock::time_point> last_update_arrived_;
    std::int64_t updates_t_us_ = std::numeric_limits<std::int64_t>::min();
    std::deque<Held> held_;
};

/// A detector service on the DDS messages, without a participant (the node has it): samples in,
/// fault events out.
class DetectorAdapter {
public:
    DetectorAdapter(DetectorService which, const core::DetectorConfig& config, std::string source);

    void on_state(const msg::State& s, const dds::SampleMeta& meta,
                  std::vector<msg::FaultEvent>& out);
    void on_innovations(const msg::InnovationBatch& b, const dds::SampleMeta& meta,
                        std::vector<msg::FaultEvent>& out);
    /// One update of a batch (`vehicle`, `received_ns` from the batch).
    void on_update(const std::string& vehicle, const msg::Innovation& u, std::uint64_t received_ns,
                   const dds::SampleMeta& meta, std::vector<msg::FaultEvent>& out);
    /// The watched log variables: the user rules' and, on stock firmware, the decks' own.
    void on_values(const msg::NamedValues& v, const dds::SampleMeta& meta,
                   std::vector<msg::FaultEvent>& out);
    void on_decks(const msg::Decks& d, const dds::SampleMeta& meta,
                  std::vector<msg::FaultEvent>& out);

    [[nodiscard]] const core::DetectorEngine& engine() const { return engine_; }
    [[nodiscard]] std::vector<std::string> vehicles() const;
    /// Each vehicle's residual channels now (cfguard/health/residual), in vehicle order; none
    /// for a service that runs no residual detector.
    [[nodiscard]] std::vector<msg::ResidualHealth> residual_health() const;

private:
    void publish(const std::vector<core::DetectionEvent>& events, std::uint64_t received_ns,
                 const dds::SampleMeta& meta, std::vector<msg::FaultEvent>& out);

    core::DetectorEngine engine_;
    std::string source_;
    std::map<std::string, std::uint64_t> seq_;
    std::vector<core::DetectionEvent> scratch_;
};

}  // namespace cfguard::svc
