// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/sim/scenario.hpp"

namespace cfguard::evaluate {

/// What to watch in one closed-loop flight.
struct LoopOptions {
    /// The fault kind whose first event at or after the fault onset is the detection
    /// (run_test, scalar_freq, ow, user), or "unbalance" for the health estimator's verdict.
    std::string detect = "run_test";
    /// With the unbalance estimator in the loop (500 Hz IMU): slower, only where asked.
    bool unbalance = false;
    /// Keep a trace of the flight for plots (10 Hz truth and estimate, every sweep NIS).
    bool trace = false;
    /// The flight ends this long after touchdown (or at the scenario's duration).
    double after_touchdown_s = 0.5;
    /// As a stock vehicle is watched (no innovation stream): the sweep channel predicted from
    /// the logged angles and estimate at 100 Hz (core::HostResidualStream, as the gateway
    /// does), the outage from the stations in use (bsActive) cross-checked by the logged angles
    /// moving, the decks from the boot count and the Flow deck's range.zrange at 10 Hz, no
    /// velocity correction. The
    /// arbiter's overrides are still executed by the simulated supervisor's plan, not streamed
    /// as the gateway streams them to stock firmware: detection is what this mode compares.
    bool stock = false;
};

struct TracePoint {
    double t_s;
    std::array<double, 3> true_pos_m;
    std::array<double, 3> est_pos_m;
    std::array<double, 4> unbalance_mg_mm;  // zero without the estimator
};

struct NisPoint {
    double t_s;
    float nis;
};

/// What happened in one flight, in vehicle time [s since boot].
struct RunResult {
    std::uint64_t seed = 0;
    double end_s = 0.0;
    std::optional<double> onset_s;        // the first injected fault began
    std::optional<double> detected_s;     // first `detect` fault at or after the onset
    std::optional<double> detect_kind_s;  // first `detect` fault at any time
    std::optional<double> first_fault_s;
    std::string first_fault_kind;      // any fault kind, e.g. to explain a false alarm
    bool false_alarm = false;          // a fault before the onset (any fault in a nominal run)
    std::optional<double> override_s;  // the simulated supervisor accepted an override
    std::string override_action;
    std::string override_reason;
    std::optional<double> landed_s;
    std::optional<double> touchdown_mps;  // vertical speed at the first touchdown
    bool crashed = false;
    std::optional<double> ground_distance_m;            // override to touchdown, horizontal (truth)
    std::optional<double> ground_distance_from_loss_m;  // positions' loss to touchdown (truth)
    std::optional<double> levelout_end_s;               // the supervisor left its levelout state
    double v_true_levelout_mps = 0.0;                   // |v| at that moment, truth
    double v_est_levelout_mps = 0.0;                    // ... and the on-board estimate
    std::array<double, 3> v_true_override_mps{};        // velocity when the override began, truth
    std::array<double, 3> v_est_override_mps{};         // ... and the on-board estimate
    int unbalance_damaged = 0;                          // the estimator's verdict at the end
    std::array<double, 4> unbalance_mg_mm{};
    std::vector<TracePoint> trace;
    std::vector<NisPoint> sweep_nis;
};

/// One simulated flight with cfguard in the loop, in one thread and without DDS: the
/// simulator's telemetry goes sample by sample (state 100 Hz, every EKF scalar update or, in
/// stock mode, the predicted ones, decks 2 Hz, IMU 500 Hz when the estimator runs) into the
/// detector engine, its fault events into
/// the arbiter, and each decision of the arbiter with an action of levelout or more (with its
/// Algorithm-4 plan) to the simulated supervisor at the next tick, as the gateway would send it.
/// Scripted overrides of the scenario are left out: the arbiter decides. Deterministic for a
/// scenario, seed and config.
RunResult run_closed_loop(const gateway::sim::Scenario& scenario, std::uint64_t seed,
                          const core::Config& config, const LoopOptions& options);

}  // namespace cfguard::evaluate
