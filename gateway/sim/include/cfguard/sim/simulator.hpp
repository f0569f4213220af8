// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "cfguard/sim/controller.hpp"
#include "cfguard/sim/imu.hpp"
#include "cfguard/sim/quadrotor.hpp"
#include "cfguard/sim/scenario.hpp"

namespace cfguard::gateway::sim {

struct SimSummary {
    std::string vehicle;
    double flight_s = 0.0;              // time airborne
    std::optional<double> landed_at_s;  // first touchdown after having flown
    bool crashed = false;               // touchdown faster than 1 m/s, or tilted over 90 deg
};

/// One simulated Crazyflie: physics and motors at 1 kHz, the IMU at 1 kHz, the firmware's
/// cascaded PID controller, the scenario's trajectory and fault injections. The controller is
/// fed the true position, velocity and attitude (the on-board EKF is not modelled yet) and the
/// filtered gyro. Writes `cfguard detect`/`arbitrate`/`unbalance` input lines: state at 100 Hz,
/// imu at 500 Hz (the accelerometer before the firmware's 30 Hz low-pass, as cfguard's IMU
/// stream carries it; docs/unbalance.md says why), decks at 2 Hz, and truth.csv rows at 100 Hz.
/// Deterministic for a scenario and seed. Not thread safe.
class Simulator {
public:
    static constexpr std::int64_t kTickUs = 1000;

    Simulator(const Scenario& scenario, std::uint64_t seed);

    /// One 1 kHz tick; lines go to the streams when given.
    void step(std::ostream* telemetry, std::ostream* truth);
    /// Runs to the scenario's duration (or duration_s) and returns the summary.
    SimSummary run(std::ostream& telemetry, std::ostream& truth,
                   std::optional<double> duration_s = std::nullopt);

    [[nodiscard]] std::int64_t t_us() const { return t_us_; }
    [[nodiscard]] const Quadrotor& quadrotor() const { return quad_; }
    [[nodiscard]] const SimSummary& summary() const { return summary_; }

    static void write_truth_header(std::ostream& truth);

private:
    void apply_faults(double t_s);
    void write_lines(std::ostream* telemetry, std::ostream* truth);

    Scenario scenario_;
    Quadrotor quad_;
    Imu imu_;
    CascadedController controller_;
    std::int64_t t_us_ = 0;
    std::uint64_t tick_ = 0;
    int decks_;
    std::vector<bool> fault_applied_;
    std::string active_faults_ = "none";
    bool has_flown_ = false;
    double last_vz_ = 0.0;
    SimSummary summary_;
};

/// The one-line JSON summary `cfguard-sim run` prints.
std::string summary_to_json(const SimSummary& s);

}  // namespace cfguard::gateway::sim
