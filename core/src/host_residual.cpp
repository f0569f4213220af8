// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/host_residual.hpp"

#include <cmath>
#include <numbers>
#include <utility>

namespace cfguard::core {

std::optional<HostInnovation> host_sweep_innovation(const BaseStation& bs,
                                                    const LoggedEstimate& estimate,
                                                    const Eigen::Vector3d& sensor_body_m, int sweep,
                                                    double measured_rad, AngleAge age,
                                                    const HostResidualConfig& config) {
    const Eigen::Vector3d point =
        estimate.pos_m - estimate.vel_mps * age.mean_s + estimate.att * sensor_body_m;
    if (!point.allFinite() || !std::isfinite(measured_rad) || !estimate.var_pos_m2.allFinite()) {
        return std::nullopt;
    }
    const auto model = sweep_angle(bs, point, sweep);
    if (!model) {
        return std::nullopt;
    }
    const Eigen::Vector3d& j = model->jacobian;
    const double along = j.dot(estimate.vel_mps);
    const double variance = j.cwiseAbs2().dot(estimate.var_pos_m2.cwiseMax(0.0)) +
                            config.sigma_r_rad * config.sigma_r_rad +
                            along * along * age.spread_s * age.spread_s / 12.0;
    // The angle wraps at +-pi like the firmware's; an innovation is never more than half a turn.
    return HostInnovation{std::remainder(measured_rad - model->angle, 2.0 * std::numbers::pi),
                          variance};
}

HostResidualStream::HostResidualStream(std::array<std::optional<BaseStation>, 2> stations,
                                       HostResidualStreamConfig config)
    : stations_(std::move(stations)), config_(config) {}

void HostResidualStream::on_sample(std::int64_t t_us,
                                   const std::array<double, kLoggedAngles>& raw_rad,
                                   const LoggedEstimate& estimate,
                                   std::vector<HostSweepUpdate>& out) {
    const Eigen::Vector3d sensor0(kDeckSensorsXY[0][0], kDeckSensorsXY[0][1], 0.0);
    const AngleAge age{config_.log_period_s / 2.0, config_.log_period_s};
    for (std::size_t slot = 0; slot < kLoggedAngles; ++slot) {
        const double value = raw_rad[slot];
        const bool fresh = primed_[slot] && value != last_[slot];
        primed_[slot] = std::isfinite(value);
        last_[slot] = value;
        const auto& bs = stations_[slot / 2];
        if (!fresh || !bs) {
            continue;
        }
        const int sweep = static_cast<int>(slot % 2);
        const auto r =
            host_sweep_innovation(*bs, estimate, sensor0, sweep, value, age, config_.residual);
        if (!r) {
            continue;
        }
        // The filter's test, as on board: the angle's error as a distance at the rotor's range.
        const Eigen::Vector3d sr = bs->rot.transpose() * (estimate.pos_m - bs->pos_m);
        const double range = std::hypot(sr.x(), sr.y());
        if (!outlier_.validate(t_us / 1000, range, r->innovation)) {
            continue;
        }
        out.push_back({static_cast<int>(slot / 2), sweep, *r});
    }
}

}  // namespace cfguard::core
