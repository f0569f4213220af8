// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/core/biquad.hpp"
#include "cfguard/core/cusum.hpp"
#include "cfguard/core/run_test.hpp"

namespace cfguard::core {

/// Adaptive threshold of thesis (4.3): h = slope * ||v||_lp + intercept.
struct ThresholdConfig {
    double slope = 6.0;       // k [NIS per m/s] >= 0
    double intercept = 30.0;  // m [NIS] > 0

    bool operator==(const ThresholdConfig&) const = default;
};

struct ResidualChannelConfig {
    std::string name;  // channel name as in the innovation stream, e.g. "sweep"
    CusumRlsConfig cusum;
    ThresholdConfig threshold;
    int violations = 2;               // run test [-] 1..32
    std::int64_t window_us = 150000;  // run test [us] >= 0
    /// Evidence, not behaviour: the average run length to a false alarm of this channel's
    /// values as `cfguard tune` measured it [s] (flight time over false alarms, or the flight
    /// time when there were none: a lower bound). Fault events of the channel carry it.
    std::optional<double> arl0_s;

    bool operator==(const ResidualChannelConfig&) const = default;
};

/// The ARL0 evidence of a residual channel, by name (empty when the channel has none).
struct ResidualConfig;
std::optional<double> arl0_of(const ResidualConfig& c, std::string_view channel);

struct ResidualConfig {
    double cutoff_hz = 0.3;  // speed low-pass cut-off [Hz], 0 < cutoff < sample/2 (thesis 4.2)
    double sample_hz = 100;  // state-sample rate the filter is designed for [Hz] (EKF predict)
    std::int64_t clear_after_us = 1000000;  // [us] >= 0
    std::vector<ResidualChannelConfig> channels;
    /// The channel whose updates are also run one station at a time (docs/fleet.md): its
    /// CUSUM-RLS and run test, with its configuration and threshold, on the NIS of each base
    /// station's updates alone, raising station_noise on that station (bsN). Empty: none; a
    /// name not among `channels`: none either.
    std::string station_channel = "sweep";

    bool operator==(const ResidualConfig&) const = default;
};

/// What one update of a residual channel produced.
struct ResidualStep {
    double nis;
    double g;  // CUSUM statistic compared with h (before its reset on an alarm)
    double h;
    bool violation;
    FaultChange change;
};

/// NIS -> CUSUM-RLS -> run test for one channel of one vehicle (the per-update hot path).
class ResidualChannel {
public:
    ResidualChannel(const ResidualChannelConfig& config, std::int64_t clear_after_us)
        : cusum_(config.cusum), run_test_({config.violations, config.window_us, clear_after_us}) {}

    /// nis must be finite and >= 0; threshold is h at this instant.
    ResidualStep update(std::int64_t t_us, double nis, double threshold) {
        const CusumStep step = cusum_.update(nis, threshold);
        FaultChange change = FaultChange::kNone;
        if (step.alarm) {
            change = run_test_.on_violation(t_us);
        }
        if (change == FaultChange::kNone) {
            change = run_test_.on_update(t_us);
        }
        return {nis, step.g, threshold, step.alarm, change};
    }
    void reset() {
        cusum_.reset();
        run_test_.reset();
    }
    [[nodiscard]] bool active() const { return run_test_.active(); }
    [[nodiscard]] const CusumRls& cusum() const { return cusum_; }

private:
    CusumRls cusum_;
    RunTest run_test_;
};

/// The residual detector of one vehicle (thesis 4.1-4.2): one low-passed speed shared by all
/// channels, one ResidualChannel per configured channel. Not thread safe.
class ResidualDetector {
public:
    explicit ResidualDetector(const ResidualConfig& config);

    /// A state sample: one low-pass step on the speed ||v|| (m/s).
    void on_state(double speed_mps) { speed_lp_.update(speed_mps); }
    /// Index of a configured channel, nullopt when the channel is not monitored.
    [[nodiscard]] std::optional<std::size_t> channel_index(std::string_view name) const;
    ResidualStep on_update(std::int64_t t_us, std::size_t channel, double nis);
    void reset();

    /// ||v||_lp, 0 before the first state sample.
    [[nodiscard]] double filtered_speed() const { return speed_lp_.value(); }
    [[nodiscard]] double threshold(std::size_t channel) const;
    [[nodiscard]] const ResidualChannel& channel(std::size_t i) const { return channels_[i]; }
    [[nodiscard]] std::size_t channel_count() const { return channels_.size(); }

private:
    ResidualConfig config_;
    Biquad speed_lp_;
    std::vector<ResidualChannel> channels_;
};

}  // namespace cfguard::core
