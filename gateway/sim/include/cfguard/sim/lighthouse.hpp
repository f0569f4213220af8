// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>

#include "cfguard/sim/ekf.hpp"

namespace cfguard::gateway::sim {

/// A Lighthouse V2 base station: where its rotor is and how it is turned (rotor frame: x out of
/// the station, y left, z up).
struct BaseStation {
    Eigen::Vector3d pos_m;
    Eigen::Matrix3d rot;  // rotor frame -> world
};

/// A station at `pos` looking at `target` (its rotor x axis through the target, z as up as
/// possible).
BaseStation looking_at(const Eigen::Vector3d& pos, const Eigen::Vector3d& target);

/// The four photodiodes of the Lighthouse deck in the body frame (reference §10.1).
inline constexpr std::array<std::array<double, 2>, 4> kDeckSensorsXY{
    {{-0.015, 0.0075}, {-0.015, -0.0075}, {0.015, 0.0075}, {0.015, -0.0075}}};

/// The LH2 sweep angle of a point in the world for sweep 0 (t = -30 deg) or 1 (+30 deg), and
/// its Jacobian in position (reference §10.1, no calibration terms). nullopt where the model is
/// singular (radicand <= 1e-4 or behind the rotor axis).
struct SweepModel {
    double angle;
    Eigen::Vector3d jacobian;  // d angle / d world position
};
std::optional<SweepModel> sweep_angle(const BaseStation& bs, const Eigen::Vector3d& point,
                                      int sweep);

/// The Lighthouse outlier filter of reference §10.2, in vehicle time. Not thread safe.
class LighthouseOutlierFilter {
public:
    /// true when the sample is accepted. r_m: horizontal distance to the rotor (rotor frame).
    bool validate(std::int64_t now_ms, double r_m, double angle_error_rad);
    void reset(std::int64_t now_ms);

private:
    std::int64_t opening_time_ms_ = 0;
    std::int64_t window_ms_ = -16;
};

}  // namespace cfguard::gateway::sim
