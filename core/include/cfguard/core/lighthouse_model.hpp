// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>

namespace cfguard::core {

/// The factory calibration of one LH2 sweep (the OOTX data the station broadcasts). The
/// firmware's LH2 model uses phase, tilt and the gib terms; curve and ogee it leaves unused
/// (reference §10.1), and so does this model.
struct SweepCalibration {
    double phase = 0.0;     // [rad]
    double tilt = 0.0;      // [rad] added to the sweep plane's nominal -30 / +30 deg
    double gibmag = 0.0;    // [rad]
    double gibphase = 0.0;  // [rad]
};

/// A Lighthouse V2 base station: where its rotor is and how it is turned (rotor frame: x out of
/// the station, y left, z up), and its calibration per sweep (zero: an ideal station).
struct BaseStation {
    Eigen::Vector3d pos_m;
    Eigen::Matrix3d rot;  // rotor frame -> world
    std::array<SweepCalibration, 2> calib{};
};

/// A station at `pos` looking at `target` (its rotor x axis through the target, z as up as
/// possible).
BaseStation looking_at(const Eigen::Vector3d& pos, const Eigen::Vector3d& target);

/// sigma_R of LH2 sweep angles, `lighthouse.sweepStd2` (reference §9.3, thesis 5.1).
inline constexpr double kLh2SweepStdRad = 0.001;
/// The yaw error measurement's std, fixed in the firmware's estimateYaw (reference §10.3).
inline constexpr double kYawErrorStdRad = 0.01;

/// The four photodiodes of the Lighthouse deck in the body frame (reference §10.1).
inline constexpr std::array<std::array<double, 2>, 4> kDeckSensorsXY{
    {{-0.015, 0.0075}, {-0.015, -0.0075}, {0.015, 0.0075}, {0.015, -0.0075}}};

/// The LH2 sweep angle of a point in the world for sweep 0 (t = -30 deg) or 1 (+30 deg) as the
/// station measures it, calibration included, and its Jacobian in position as the firmware
/// takes it (of the ideal model, reference §10.1). nullopt where the model is singular
/// (radicand <= 1e-4 or behind the rotor axis).
struct SweepModel {
    double angle;
    Eigen::Vector3d jacobian;  // d angle / d world position
};
std::optional<SweepModel> sweep_angle(const BaseStation& bs, const Eigen::Vector3d& point,
                                      int sweep);

/// The beam through a photodiode, from the station's two LH2 sweep angles of it (raw, as
/// measured): the line where the two calibrated sweep planes meet, as a unit vector in the
/// world from the rotor. Where the firmware turns the angles into LH1-style ones and
/// intersects those planes (lighthouseGeometryGetRay), this intersects the LH2 planes
/// x sin(a) - y cos(a) - z tan(t) = 0 directly; the calibration is inverted by fixed-point
/// iteration on the azimuth. nullopt where the planes are parallel.
std::optional<Eigen::Vector3d> beam_ray(const BaseStation& bs, double sweep0_rad,
                                        double sweep1_rad);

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

}  // namespace cfguard::core
