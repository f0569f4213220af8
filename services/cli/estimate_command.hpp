// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "cfguard/core/drag_observer.hpp"
#include "cfguard/core/host_estimator.hpp"
#include "command_io.hpp"

namespace cfguard::svc {

/// A stretch of vehicle time [us], start inclusive, end exclusive.
struct TimeWindow {
    std::int64_t start_us = 0;
    std::int64_t end_us = 0;
};

/// Sweep noise added to the measured angles from an instant on, as thesis 5.1 injects it:
/// k sigma_R of white Gaussian noise on top of what the angles already carry.
struct SweepNoise {
    double k = 0.0;  // [sigma_R]
    std::int64_t from_us = 0;
    std::uint64_t seed = 1;
    int station = -1;  // the base station whose sweeps get it (0..15); -1: every station's
};

struct EstimateOptions : CommandOptions {
    std::string geometry_path;
    std::vector<std::string> drop;  // "START:END" [s of vehicle time]
    std::string noise;              // "K:FROM" [sigma_R, s of vehicle time]
    int noise_station = -1;         // only this base station's sweeps get the noise; -1: all
    std::uint64_t seed = 1;
    bool drag_observer = false;
    std::string motion = "auto";  // auto | flying | carried (HostEstimatorConfig::Motion)
};

/// What one estimate run does to its input.
struct EstimateSetup {
    core::HostEstimatorConfig config;
    core::HostEstimator::Stations stations;
    std::vector<TimeWindow> drop;
    std::optional<SweepNoise> noise;
    /// The drag velocity observer of docs/arbiter.md beside each estimator: state lines then
    /// carry `vel_corrected`, the x-y velocity with the observer's estimate error taken off
    /// (equal to `vel` while positions flow), once its fit is trusted.
    std::optional<core::DragObserverConfig> drag;
};

/// "START:END" in seconds into a window; nullopt (and `error`) when malformed or END <= START.
std::optional<TimeWindow> parse_window(const std::string& text, std::string& error);
/// "auto", "flying" or "carried" into the estimator's motion; nullopt (and `error`) otherwise.
std::optional<core::HostEstimatorConfig::Motion> parse_motion(const std::string& text,
                                                              std::string& error);
/// "K:FROM" into sweep noise; nullopt (and `error`) when malformed, K < 0 or FROM < 0.
std::optional<SweepNoise> parse_noise(const std::string& text, std::uint64_t seed,
                                      std::string& error);

/// What an estimate run did beyond the shared counters.
struct EstimateCounts {
    std::uint64_t imu = 0;
    std::uint64_t sweeps = 0;
    std::uint64_t dropped = 0;  // sweeps inside a --drop window
    std::uint64_t noised = 0;   // sweeps with added noise
    std::uint64_t states = 0;
    std::uint64_t updates = 0;
    std::array<std::uint64_t, core::kEstimateRejectNames.size()> rejected{};
    std::size_t vehicles = 0;
    std::uint64_t restarts = 0;  // clocks that went back over 1 s or ahead over 10 s
    /// Per vehicle, the drag observer's fit at the end (when --drag-observer and trusted).
    std::vector<std::pair<std::string, core::DragVelocityObserver::Calibration>> drag_fits;
    /// Per vehicle, predictions made and those made as carried (whole accelerometer).
    struct Motion {
        std::string vehicle;
        std::uint64_t predictions = 0;
        std::uint64_t carried = 0;
    };
    std::vector<Motion> motion;
};

/// Runs one host estimator per vehicle over imu and sweep lines (other types are counted as
/// ignored), writing state lines at the prediction rate and an update line per accepted sweep.
EstimateCounts estimate_stream(const EstimateSetup& setup, std::istream& in, std::ostream& out,
                               std::ostream& err, RunSummary& summary,
                               const std::function<void(std::uint64_t)>& on_progress = {});

/// `cfguard estimate`: 0 done, 1 input or output unreadable/unwritable, 2 bad geometry or
/// command line.
int run_estimate(const EstimateOptions& options, std::ostream& err);

}  // namespace cfguard::svc
