// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "cfguard/core/lighthouse_model.hpp"

namespace cfguard::core {

/// What the stock firmware logs of its estimate (stateEstimate.*, kalman.varP*): enough to
/// predict a sweep angle on the ground where the vehicle does not stream its innovations.
struct LoggedEstimate {
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();
    Eigen::Quaterniond att = Eigen::Quaterniond::Identity();  // body -> world
    Eigen::Vector3d var_pos_m2 = Eigen::Vector3d::Zero();     // the diagonal of P's position
};

/// How long before the estimate's time the angle was measured: uniformly anywhere in
/// [mean - spread/2, mean + spread/2]. A logged angle that changed since the previous log
/// sample is at most one log period old: mean T/2, spread T. With both times known: spread 0.
struct AngleAge {
    double mean_s = 0.0;    // [s], may be negative (measured after the estimate)
    double spread_s = 0.0;  // [s] >= 0
};

struct HostResidualConfig {
    double sigma_r_rad = kLh2SweepStdRad;  // [rad] > 0: the firmware's lighthouse.sweepStd2
};

struct HostInnovation {
    double innovation;  // [rad] measured - predicted
    double variance;    // [rad^2] J P J' + sigma_R^2 + the age's share
};

/// The innovation of one logged LH2 sweep angle (raw, as the deck measured it) of the
/// photodiode at `sensor_body_m` (body frame) against the logged estimate moved back by the
/// angle's age at its own velocity. Its variance is the estimate's position variance through
/// the sweep's Jacobian, sigma_R^2, and the variance of the uniform age's displacement
/// (J v)^2 spread^2 / 12. What it lacks against the vehicle's own innovation: the attitude's
/// and the cross-covariances' share (P is logged only as its diagonal), and where the estimate
/// already took this angle in, it is the a-posteriori residual, smaller than the innovation.
/// nullopt where the model is singular (sweep_angle) or the inputs are not finite.
std::optional<HostInnovation> host_sweep_innovation(const BaseStation& bs,
                                                    const LoggedEstimate& estimate,
                                                    const Eigen::Vector3d& sensor_body_m, int sweep,
                                                    double measured_rad, AngleAge age,
                                                    const HostResidualConfig& config = {});

/// The angles stock firmware logs (lighthouse_core.c): photodiode 0's raw LH2 sweeps of
/// stations 0 and 1, `rawAngle0xlh2`, `rawAngle0ylh2`, `rawAngle1xlh2`, `rawAngle1ylh2` ("x"
/// the first sweep). Slot = 2 * station + sweep.
inline constexpr std::size_t kLoggedAngles = 4;

/// Which of stations 0 and 1 had a logged angle change since the previous sample, as bits (slot
/// 2 * station + sweep, as kLoggedAngles): the evidence that the deck still delivers frames,
/// for the stock outage path (StateSample::stations_fresh). The first sample changes all.
class LoggedAngleFreshness {
public:
    std::uint16_t on_sample(const std::array<double, kLoggedAngles>& raw_rad) {
        std::uint16_t fresh = 0;
        for (std::size_t i = 0; i < kLoggedAngles; ++i) {
            if (raw_rad[i] != last_[i]) {
                fresh = static_cast<std::uint16_t>(fresh | (1u << (i / 2)));
                last_[i] = raw_rad[i];
            }
        }
        return fresh;
    }

private:
    std::array<double, kLoggedAngles> last_{};
};

struct HostResidualStreamConfig {
    HostResidualConfig residual;
    double log_period_s = 0.010;  // [s] > 0: the period of the block the angles come in
};

/// One predicted update of the sweep channel, as the on-board filter's would be reported.
struct HostSweepUpdate {
    int basestation;
    int sweep;
    HostInnovation residual;
};

/// The host residual of a stock vehicle, one log sample at a time. The firmware logs the
/// latest angle whether or not a new one came, so an angle counts only when it changed since
/// the previous sample (it is then at most one log period old: AngleAge{T/2, T}); a slot's
/// first value only primes it. The firmware's outlier filter (reference §10.2) runs on the
/// predictions as it does on board, and only what it accepts is reported. Stations without a
/// geometry are skipped. Time passed in; not thread safe.
class HostResidualStream {
public:
    HostResidualStream(std::array<std::optional<BaseStation>, 2> stations,
                       HostResidualStreamConfig config = {});

    /// Appends the updates of this sample's fresh angles (raw_rad by slot) to `out`.
    void on_sample(std::int64_t t_us, const std::array<double, kLoggedAngles>& raw_rad,
                   const LoggedEstimate& estimate, std::vector<HostSweepUpdate>& out);

private:
    std::array<std::optional<BaseStation>, 2> stations_;
    HostResidualStreamConfig config_;
    std::array<double, kLoggedAngles> last_{};
    std::array<bool, kLoggedAngles> primed_{};
    LighthouseOutlierFilter outlier_;
};

}  // namespace cfguard::core
