// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "cfguard/core/crazyflie_model.hpp"
#include "cfguard/core/lighthouse_model.hpp"
#include "cfguard/core/onboard_ekf.hpp"
#include "cfguard/core/vehicle_clock.hpp"

namespace cfguard::core {

struct HostEstimatorConfig {
    /// What the EKF is told of the vehicle: flying (only the body-z accelerometer drives the
    /// velocity, as on board while the motors run) or carried (the whole accelerometer, as on
    /// board with the motors off). A log holds no motor state; kAuto decides from the
    /// accelerometer: thrust alone leaves a flying vehicle no lateral specific force beyond its
    /// rotor drag (under 1 m/s^2 at a Crazyflie's speeds), a hand that carries it does.
    enum class Motion { kAuto, kFlying, kCarried };
    Motion motion = Motion::kAuto;
    double carried_above_mps2 = 1.0;  // [m/s^2] > flying_below: low-passed lateral force, carried
    double flying_below_mps2 = 0.5;   // [m/s^2] >= 0: below it, flying again
    double lateral_tau_s = 0.5;       // [s] > 0: the lateral force's low-pass time constant
    std::int64_t predict_period_us = 10000;  // [us] 1000..100000: the firmware predicts at 100 Hz
    double sweep_std_rad = kLh2SweepStdRad;  // [rad] > 0, R of a sweep update (sigma_R)
    bool yaw_error = true;                   // the heading update from the beams (reference §10.3)
    double yaw_std_rad = kYawErrorStdRad;    // [rad] > 0
    std::int64_t beam_group_us = 4000;       // [us] > 0: one base station's 8 angles lie within
    double takeoff_height_m = 0.10;          // [m] > landing_height_m: above the ground, flying
    double landing_height_m = 0.05;          // [m] >= 0: below it, with positions, on the ground
    std::int64_t positions_fresh_us = 200000;  // [us] > 0: a sweep this recent = positions
    std::int64_t ground_after_us = 1000000;    // [us] >= 0: the ground height is the estimate's
                                               // this long after the first accepted sweep
    std::int64_t max_gap_us = 10000000;        // [us] > 0: further ahead, the log is broken
};

/// The estimate at one prediction: what `cfguard detect` reads as a state line.
struct EstimateState {
    std::int64_t t_us = 0;
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();        // world frame
    Eigen::Quaterniond att = Eigen::Quaterniond::Identity();  // body -> world
    bool flying = false;
};

/// One accepted scalar update: innovation eps and its variance s = H P H' + R.
struct EstimateUpdate {
    enum class Channel { kSweep, kHeading };
    Channel channel = Channel::kSweep;
    std::int64_t t_us = 0;
    int basestation = 0;
    int sensor = 0;  // sweep only
    int sweep = 0;   // sweep only
    double innovation = 0.0;
    double variance = 0.0;
};

/// What one input produced, in time order: the predictions that fell due before it, then its
/// updates.
struct EstimateOutput {
    std::vector<EstimateState> states;
    std::vector<EstimateUpdate> updates;
    void clear() {
        states.clear();
        updates.clear();
    }
};

/// Why an input did not reach the filter.
enum class EstimateReject {
    kNonFinite,
    kUnknownStation,  // no geometry for its base station
    kBadIndex,        // sensor not 0..3 or sweep not 0..1
    kOutlier,         // the Lighthouse outlier filter refused it
    kSingular,        // the sweep model is singular there (reference §10.1)
};
inline constexpr std::array<std::string_view, 5> kEstimateRejectNames{
    "non_finite", "unknown_station", "bad_index", "outlier", "singular"};

/// The Crazyflie's on-board estimator run on the ground over a real flight's IMU and sweep
/// angles, as the firmware's own emulator of it runs (estimator_kalman_emulator.py): IMU
/// samples are averaged and the EKF predicts every `predict_period_us` of vehicle time on the
/// mean (the last mean again where no sample came); a sweep angle is taken at once through
/// the outlier filter (reference §10). Once a base station has given all four sensors both
/// sweeps, the yaw error of its beams enters as the firmware's estimateYaw makes it
/// (reference §10.3; `yaw_error`): the sweep update's H holds position only, so without it
/// yaw would follow the gyro alone. Where that emulator tells the EKF the vehicle flies
/// throughout, this tells it what the vehicle's supervisor would have (`motion`). `flying` in the
/// output is the estimate's own: above the ground height by takeoff_height_m, back below
/// landing_height_m with positions; without positions it keeps its value, so an outage in flight
/// stays in flight.
///
/// Time is vehicle time in us; input a little out of order (the log's events interleave) is
/// taken as arriving now. Time that goes back far enough to be a reboot (core::VehicleClock,
/// the rule of every per-vehicle consumer) or jumps ahead by more than max_gap_us (a broken
/// log) restarts the estimator from the
/// firmware's initial state, as a reboot would, and is counted; nothing is predicted across
/// the jump. Not thread safe.
class HostEstimator {
public:
    static constexpr int kMaxStations = 16;
    using Stations = std::array<std::optional<BaseStation>, kMaxStations>;

    HostEstimator(const HostEstimatorConfig& config, const Stations& stations);

    /// An IMU sample (specific force [m/s^2], rate [rad/s]).
    void imu(std::int64_t t_us, const Eigen::Vector3d& acc_mps2, const Eigen::Vector3d& gyro_rps,
             EstimateOutput& out);
    /// A raw LH2 sweep angle [rad].
    void sweep(std::int64_t t_us, int basestation, int sensor, int sweep, double angle_rad,
               EstimateOutput& out);

    [[nodiscard]] const OnboardEkf& ekf() const { return ekf_; }
    [[nodiscard]] std::uint64_t accepted() const { return accepted_; }
    [[nodiscard]] std::uint64_t rejected(EstimateReject r) const {
        return rejected_[static_cast<std::size_t>(r)];
    }
    [[nodiscard]] std::uint64_t restarts() const { return restarts_; }
    /// Predictions made with the whole accelerometer (Motion::kCarried, or kAuto deciding so).
    [[nodiscard]] std::uint64_t carried_predictions() const { return carried_predictions_; }
    [[nodiscard]] std::uint64_t predictions() const { return predictions_; }

private:
    /// Runs the predictions due up to t_us (after a restart where time jumped).
    void advance(std::int64_t t_us, std::vector<EstimateState>& states);
    void sweep_update(int basestation, int sensor, int sweep, double angle_rad,
                      EstimateOutput& out);
    /// Collects one station's angles; at the eighth, the yaw update.
    void collect_beam(int basestation, int sensor, int sweep, double angle_rad,
                      EstimateOutput& out);
    std::optional<double> beam_yaw_error(const BaseStation& bs) const;
    void reject(EstimateReject r) { ++rejected_[static_cast<std::size_t>(r)]; }
    /// Whether this prediction takes the body-z accelerometer only (config_.motion).
    bool thrust_only(double dt_s);
    EstimateState snapshot(std::int64_t t_us);

    HostEstimatorConfig config_;
    Stations stations_;
    OnboardEkf ekf_;
    LighthouseOutlierFilter outlier_;
    bool started_ = false;
    VehicleClock clock_;  // holds the newest input time
    std::int64_t now_us_ = 0;
    std::int64_t next_predict_us_ = 0;
    std::int64_t last_predict_us_ = 0;
    Eigen::Vector3d acc_sum_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyro_sum_ = Eigen::Vector3d::Zero();
    int imu_count_ = 0;
    Eigen::Vector3d acc_mean_{0.0, 0.0, kGravityMps2};
    Eigen::Vector3d gyro_mean_ = Eigen::Vector3d::Zero();
    // The angles of the base station being received: [sensor][sweep], NaN where none yet.
    int beam_station_ = -1;
    std::int64_t beam_start_us_ = 0;
    std::array<std::array<double, 2>, 4> beam_{};
    std::optional<std::int64_t> first_sweep_us_;
    std::optional<std::int64_t> last_sweep_us_;
    std::optional<double> ground_z_m_;
    bool flying_ = false;
    std::uint64_t accepted_ = 0;
    std::array<std::uint64_t, kEstimateRejectNames.size()> rejected_{};
    std::uint64_t restarts_ = 0;
    double lateral_lp_mps2_ = 0.0;
    bool carried_ = false;
    std::uint64_t carried_predictions_ = 0;
    std::uint64_t predictions_ = 0;
};

}  // namespace cfguard::core
