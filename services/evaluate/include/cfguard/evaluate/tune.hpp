// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/sim/scenario.hpp"

namespace cfguard::evaluate {

/// One nominal flight's detector input, owned: states and scalar updates in vehicle-time order.
struct NominalStream {
    struct State {
        std::int64_t t_us;
        std::array<double, 3> vel;
        std::array<double, 3> pos;
        bool flying;
    };
    struct Update {
        std::int64_t t_us;
        std::string channel;
        double innovation;
        double variance;
        std::optional<double> nis;
    };
    std::string source;  // scenario and seed, or a recording and vehicle
    std::vector<std::variant<State, Update>> samples;
    double duration_s = 0.0;  // time flown (flying states)
};

/// A nominal flight of the simulator: its states at 100 Hz and every EKF scalar update.
NominalStream simulate_nominal(const gateway::sim::Scenario& scenario, std::uint64_t seed);

/// The NIS of one channel over all nominal flights (thesis 4.2, Table 5.4, Fig. 4.9).
struct ChannelNis {
    std::string channel;
    std::size_t samples = 0;
    double mean = 0.0;
    std::array<double, 4> percentiles{};  // 97, 98, 98.5, 99th (nearest rank)
    double above_chi2_99 = 0.0;           // share above 6.63, the chi-square(1) 99th percentile
    std::vector<std::pair<double, double>> ecdf;  // (NIS, share at or below), 200 quantiles
    std::vector<std::pair<double, double>> kde;   // (log10 NIS, density of log10 NIS)
};
inline constexpr std::array<double, 4> kPercentiles{97.0, 98.0, 98.5, 99.0};

/// One candidate of the sweep channel's CUSUM-RLS drift and threshold intercept.
struct Candidate {
    double drift = 0.0;
    double intercept = 0.0;
    int false_alarms = 0;           // run-test faults on the nominal flights
    double nominal_s = 0.0;         // flight time they cover
    std::optional<double> arl0_s;   // nominal_s / false_alarms; empty: none seen (> nominal_s)
    std::array<int, 3> detected{};  // runs detected at 4, 6, 8 sigma_R
    std::array<std::optional<double>, 3> delay_s{};  // mean detection delay at 4, 6, 8 sigma_R
};
inline constexpr std::array<double, 3> kNoiseLevels{4.0, 6.0, 8.0};

struct TuneOptions {
    std::vector<double> drifts{1.0, 2.0, 4.0};
    std::vector<double> intercepts{5.0, 8.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0};
    int delay_runs = 5;  // noisy hover flights per candidate and level
    std::uint64_t seed = 1;
    double target_arl0_s = 3600.0;  // wanted mean time between false alarms
    std::function<void(int, int)> progress;
};

struct TuneResult {
    std::vector<ChannelNis> channels;
    std::vector<Candidate> candidates;
    std::optional<std::size_t> chosen;  // index into candidates
    double nominal_s = 0.0;
    bool target_shown = false;  // the nominal flights are long enough to show the target ARL0
};

/// Per-channel NIS statistics of the nominal flights, every candidate's false alarms on them
/// and its detection delay on simulated hovers with 4, 6 and 8 sigma_R sweep noise, and the
/// choice: among the candidates without a false alarm, the quickest at 4 sigma_R, then at
/// 6 sigma_R, then the largest intercept. Deterministic for its inputs.
TuneResult tune(const core::Config& base, const std::vector<NominalStream>& nominal,
                const TuneOptions& options);

/// The config fragment of the chosen candidate (the residual section, both channels), with
/// its evidence in "$comment"; parse_config() reads it.
std::string fragment_json(const core::Config& base, const TuneResult& r);
std::string tune_markdown(const TuneResult& r, const std::string& command,
                          const std::string& plot_prefix,
                          std::vector<std::pair<std::string, std::string>>& plots);

}  // namespace cfguard::evaluate
