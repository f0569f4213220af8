// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/core/host_estimator.hpp"

namespace cfguard::core {

/// One motion-capture sample on the mocap's own clock, in the Lighthouse frame.
struct MocapPose {
    double t_s = 0.0;
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond att = Eigen::Quaterniond::Identity();  // body -> world
};

/// A motion-capture track: poses at increasing times, looked up by interpolation (linear in
/// position, slerp in attitude). A stretch between two samples further apart than `max_gap_s`
/// (the mocap lost the body) has no pose.
class MocapTrack {
public:
    /// Non-finite samples are left out; the rest is sorted by time (duplicates dropped).
    explicit MocapTrack(std::vector<MocapPose> poses, double max_gap_s = 0.05);

    [[nodiscard]] std::optional<MocapPose> at(double t_s) const;
    /// Velocity [m/s, world] by the central difference over +-half_window_s.
    [[nodiscard]] std::optional<Eigen::Vector3d> velocity(double t_s,
                                                          double half_window_s = 0.01) const;
    [[nodiscard]] bool empty() const { return poses_.empty(); }
    [[nodiscard]] double start_s() const { return poses_.front().t_s; }
    [[nodiscard]] double end_s() const { return poses_.back().t_s; }
    [[nodiscard]] const std::vector<MocapPose>& poses() const { return poses_; }

private:
    std::vector<MocapPose> poses_;
    double max_gap_s_;
};

/// One raw LH2 sweep angle as the vehicle logged it (the `sweep` line of cfguard import).
struct SweepObservation {
    std::int64_t t_us = 0;  // vehicle time
    int basestation = 0;
    int sensor = 0;  // 0..3
    int sweep = 0;   // 0..1
    double angle_rad = 0.0;
};

/// The mocap clock against the vehicle's: t_mocap = offset_s + rate * (t_vehicle - centre_s).
/// centre_s is the middle of the vehicle's sweeps, so that offset and rate are fitted nearly
/// independently of each other.
struct ClockMap {
    double centre_s = 0.0;  // [s of vehicle time]
    double offset_s = 0.0;  // [s of mocap time] where the vehicle's centre_s falls
    double rate = 1.0;      // [mocap s per vehicle s]

    [[nodiscard]] double to_mocap(double t_vehicle_s) const {
        return offset_s + rate * (t_vehicle_s - centre_s);
    }
    [[nodiscard]] double to_vehicle(double t_mocap_s) const {
        return centre_s + (t_mocap_s - offset_s) / rate;
    }
};

struct ClockFitConfig {
    double max_rate_error = 0.03;        // [-] 0..0.2: |rate - 1| searched
    double coarse_offset_step_s = 0.05;  // [s] > 0: the coarse grid's offset step
    std::size_t coarse_samples = 600;    // [-] >= 10: sweeps the coarse grid judges (evenly spread)
    double clip_rad = 0.02;              // [rad] > 0: a residual counts at most clip^2
    double final_offset_step_s = 1e-5;   // [s] > 0: the refinement stops below this step
};

/// How well one clock map explains the sweeps.
struct ClockFit {
    ClockMap map;
    std::size_t residuals = 0;             // sweeps with a mocap pose and a defined model
    double median_abs_residual_rad = 0.0;  // over those
    double p90_abs_residual_rad = 0.0;
};

/// The sweep angle predicted for one observation from the pose at the vehicle time it maps
/// to: the photodiode where the pose puts it (the deck frame taken as the mocap body frame),
/// through the station's LH2 model with its calibration. nullopt without a pose, a station
/// or a defined model.
std::optional<double> predicted_angle(const SweepObservation& o,
                                      const HostEstimator::Stations& stations,
                                      const MocapTrack& track, const ClockMap& map);

/// Fits the mocap clock to the vehicle's from the data alone: the offset and rate that make
/// the sweep angles predicted from the mocap poses agree best with the measured ones (least
/// clipped squares: a coarse grid over every offset that overlaps the track and every rate
/// within max_rate_error on a spread subset, then a pattern search on all sweeps). nullopt
/// when no map puts a single sweep on the track.
std::optional<ClockFit> fit_mocap_clock(const std::vector<SweepObservation>& sweeps,
                                        const HostEstimator::Stations& stations,
                                        const MocapTrack& track, const ClockFitConfig& config);

/// The residual statistics of a given map (what fit_mocap_clock reports for its own).
ClockFit judge_clock(const std::vector<SweepObservation>& sweeps,
                     const HostEstimator::Stations& stations, const MocapTrack& track,
                     const ClockMap& map);

/// A motion capture's own frame into the Lighthouse frame: p = rotation * p_mocap + translation.
struct RigidMap {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();

    [[nodiscard]] Eigen::Vector3d apply(const Eigen::Vector3d& p) const {
        return rotation * p + translation;
    }
};

/// The proper rigid map (no reflection) that takes `from` onto `to` pair by pair in least
/// squares (Kabsch). nullopt for fewer than 3 pairs, spans of different sizes, or points all
/// on one line (the rotation about it is then undefined).
std::optional<RigidMap> fit_rigid(std::span<const Eigen::Vector3d> from,
                                  std::span<const Eigen::Vector3d> to);

/// One station's sweep of the deck's centre: the mean angle of the four photodiodes in one
/// frame. The photodiodes sit symmetrically about the centre, 1.5 cm out, so the mean is the
/// centre's angle to within the model's curvature over that spread (well under 0.1 mrad at a
/// metre): what a track of positions without attitude can be compared with.
struct CentreSweep {
    std::int64_t t_us = 0;  // vehicle time, the four photodiodes' mean
    int basestation = 0;
    int sweep = 0;
    double angle_rad = 0.0;
};

/// The centre sweeps of a flight: each station's sweep seen by all four photodiodes within
/// 2 ms (a frame the deck decoded); frames missing a photodiode are left out. Time order.
std::vector<CentreSweep> centre_sweeps(const std::vector<SweepObservation>& sweeps);

/// Where two stations' beams through the deck's centre pass closest (the mean of their
/// closest points), at instants where both stations have both sweeps within 10 ms: the
/// vehicle's position from the angles alone, estimator-free. Beams that miss each other by
/// over 5 cm (an outlier, a reflection) give no fix.
struct CentreFix {
    double t_s = 0.0;  // vehicle time
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
};
std::vector<CentreFix> triangulate_centres(const std::vector<CentreSweep>& sweeps,
                                           const HostEstimator::Stations& stations);

/// A mocap of positions only, in its own frame: its clock and frame fitted together.
struct FrameFit {
    ClockMap map;
    RigidMap frame;
    std::size_t fixes = 0;                 // triangulated positions the coarse fit used
    std::size_t residuals = 0;             // centre sweeps with a mocap position and a model
    double median_abs_residual_rad = 0.0;  // |centre angle - predicted| over those
    double p90_abs_residual_rad = 0.0;
};

/// The centre sweep's angle predicted from the mocap position at the vehicle time it maps
/// to, taken into the Lighthouse frame. nullopt without a position, a station or a model.
std::optional<double> predicted_centre_angle(const CentreSweep& o,
                                             const HostEstimator::Stations& stations,
                                             const MocapTrack& track, const ClockMap& map,
                                             const RigidMap& frame);

/// Fits a positions-only mocap's clock and frame from the data alone. Coarse: the flight's
/// positions triangulated from its angles, against the track at every offset and rate of a
/// grid as fit_mocap_clock's, each with its best rigid map (clipped at 0.1 m). Fine: a pattern
/// search of offset, rate, rotation and translation on every centre sweep, least clipped
/// squares of the angles. The track's attitudes are not used. A reason instead where the
/// data cannot fix a frame: fewer than 10 fixes, a flight that does not spread over 0.1 m RMS
/// in a second direction (standing still, or along one line, leaves a rotation free), or no
/// map that puts a sweep on the track.
std::variant<FrameFit, std::string> fit_mocap_frame(const std::vector<SweepObservation>& sweeps,
                                                    const HostEstimator::Stations& stations,
                                                    const MocapTrack& track,
                                                    const ClockFitConfig& config);

}  // namespace cfguard::core
