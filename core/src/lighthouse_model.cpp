// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/lighthouse_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cfguard::core {

namespace {
constexpr double kSweepTilt = std::numbers::pi / 6.0;
// Reference §10.2.
constexpr std::int64_t kFrameMs = 1000 / 120;
constexpr std::int64_t kMinWindowMs = -2 * kFrameMs;
constexpr std::int64_t kMaxWindowMs = 5 * kFrameMs;
constexpr std::int64_t kBadStepMs = -kFrameMs;
constexpr std::int64_t kGoodStepMs = kFrameMs / 2;
constexpr double kMaxErrorM = 0.05;
}  // namespace

BaseStation looking_at(const Eigen::Vector3d& pos, const Eigen::Vector3d& target) {
    const Eigen::Vector3d x = (target - pos).normalized();
    const Eigen::Vector3d y = Eigen::Vector3d::UnitZ().cross(x).normalized();
    const Eigen::Vector3d z = x.cross(y);
    BaseStation bs{pos, Eigen::Matrix3d::Zero()};
    bs.rot.col(0) = x;
    bs.rot.col(1) = y;
    bs.rot.col(2) = z;
    return bs;
}

std::optional<SweepModel> sweep_angle(const BaseStation& bs, const Eigen::Vector3d& point,
                                      int sweep) {
    const Eigen::Vector3d sr = bs.rot.transpose() * (point - bs.pos_m);
    const double x = sr.x();
    const double y = sr.y();
    const double z = sr.z();
    const double r = std::hypot(x, y);
    const double t = sweep == 0 ? -kSweepTilt : kSweepTilt;
    const double tan_t = std::tan(t);
    const double radicand = r * r - (z * tan_t) * (z * tan_t);
    if (x <= 0.0 || radicand <= 1e-4) {
        return std::nullopt;
    }
    const SweepCalibration& c = bs.calib[sweep == 0 ? 0 : 1];
    const double ax = std::atan2(y, x);
    const double angle = ax + std::asin(std::clamp(z * std::tan(t - c.tilt) / r, -1.0, 1.0)) -
                         (c.phase - c.gibmag * std::cos(ax + c.gibphase));
    const double q = tan_t / std::sqrt(radicand);
    const Eigen::Vector3d g_rotor((-y - x * z * q) / (r * r), (x - y * z * q) / (r * r), q);
    return SweepModel{angle, bs.rot * g_rotor};
}

std::optional<Eigen::Vector3d> beam_ray(const BaseStation& bs, double sweep0_rad,
                                        double sweep1_rad) {
    // For tilts of -t and +t the asin terms cancel in the sum: the mean is the azimuth of the
    // ideal model, and a start for the calibrated one.
    double az = 0.5 * (sweep0_rad + sweep1_rad);
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    constexpr int kIterations = 3;  // the gib term is ~5 mrad: each pass shrinks its error ~200x
    for (int i = 0; i < kIterations; ++i) {
        std::array<Eigen::Vector3d, 2> n;
        for (int k = 0; k < 2; ++k) {
            const SweepCalibration& c = bs.calib[static_cast<std::size_t>(k)];
            const double measured = k == 0 ? sweep0_rad : sweep1_rad;
            const double ideal = measured + c.phase - c.gibmag * std::cos(az + c.gibphase);
            const double t = (k == 0 ? -kSweepTilt : kSweepTilt) - c.tilt;
            n[static_cast<std::size_t>(k)] =
                Eigen::Vector3d(std::sin(ideal), -std::cos(ideal), -std::tan(t));
        }
        d = n[0].cross(n[1]);
        if (d.norm() < 1e-9) {
            return std::nullopt;
        }
        if (d.x() < 0.0) {
            d = -d;  // the beam leaves the station forwards
        }
        az = std::atan2(d.y(), d.x());
    }
    return bs.rot * d.normalized();
}

bool LighthouseOutlierFilter::validate(std::int64_t now_ms, double r_m, double angle_error_rad) {
    const bool good = std::abs(r_m * angle_error_rad) < kMaxErrorM;
    window_ms_ = good ? std::min(window_ms_ + kGoodStepMs, kMaxWindowMs)
                      : std::max(window_ms_ + kBadStepMs, kMinWindowMs);
    const bool closed = now_ms < opening_time_ms_;
    opening_time_ms_ = now_ms + window_ms_;
    return closed ? good : true;
}

void LighthouseOutlierFilter::reset(std::int64_t now_ms) {
    window_ms_ = kMinWindowMs;
    opening_time_ms_ = now_ms;
}

}  // namespace cfguard::core
