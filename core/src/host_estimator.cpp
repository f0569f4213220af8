// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/host_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cfguard::core {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

HostEstimator::HostEstimator(const HostEstimatorConfig& config, const Stations& stations)
    : config_(config), stations_(stations), ekf_(Eigen::Vector3d::Zero()) {
    for (auto& s : beam_) {
        s.fill(kNaN);
    }
}

void HostEstimator::advance(std::int64_t t_us, std::vector<EstimateState>& states) {
    if (started_ && (clock_.check(t_us) == VehicleClock::Check::kReboot ||
                     t_us > now_us_ + config_.max_gap_us)) {
        const auto accepted = accepted_;
        const auto rejected = rejected_;
        const auto restarts = restarts_ + 1;
        const auto predictions = predictions_;
        const auto carried = carried_predictions_;
        *this = HostEstimator(config_, stations_);
        accepted_ = accepted;
        rejected_ = rejected;
        restarts_ = restarts;
        predictions_ = predictions;
        carried_predictions_ = carried;
    }
    if (!started_) {
        started_ = true;
        now_us_ = t_us;
        last_predict_us_ = t_us;
        next_predict_us_ = t_us + config_.predict_period_us;
        outlier_.reset(t_us / 1000);
        clock_.accept(t_us);
        return;
    }
    now_us_ = std::max(now_us_, t_us);
    clock_.accept(now_us_);
    while (next_predict_us_ <= now_us_) {
        if (imu_count_ > 0) {
            acc_mean_ = acc_sum_ / imu_count_;
            gyro_mean_ = gyro_sum_ / imu_count_;
        }
        acc_sum_.setZero();
        gyro_sum_.setZero();
        imu_count_ = 0;
        const double dt_s = static_cast<double>(next_predict_us_ - last_predict_us_) * 1e-6;
        ekf_.predict(dt_s, acc_mean_, gyro_mean_, thrust_only(dt_s));
        last_predict_us_ = next_predict_us_;
        states.push_back(snapshot(next_predict_us_));
        next_predict_us_ += config_.predict_period_us;
    }
}

bool HostEstimator::thrust_only(double dt_s) {
    ++predictions_;
    switch (config_.motion) {
        case HostEstimatorConfig::Motion::kFlying:
            return true;
        case HostEstimatorConfig::Motion::kCarried:
            ++carried_predictions_;
            return false;
        case HostEstimatorConfig::Motion::kAuto:
            break;
    }
    const double lateral = std::hypot(acc_mean_.x(), acc_mean_.y());
    lateral_lp_mps2_ += dt_s / (config_.lateral_tau_s + dt_s) * (lateral - lateral_lp_mps2_);
    if (!carried_ && lateral_lp_mps2_ > config_.carried_above_mps2) {
        carried_ = true;
    } else if (carried_ && lateral_lp_mps2_ < config_.flying_below_mps2) {
        carried_ = false;
    }
    carried_predictions_ += carried_ ? 1U : 0U;
    return !carried_;
}

EstimateState HostEstimator::snapshot(std::int64_t t_us) {
    const double z = ekf_.position().z();
    const bool positions = last_sweep_us_ && t_us - *last_sweep_us_ <= config_.positions_fresh_us;
    if (!ground_z_m_ && first_sweep_us_ && positions &&
        t_us - *first_sweep_us_ >= config_.ground_after_us) {
        ground_z_m_ = z;
    }
    if (ground_z_m_ && positions) {
        if (!flying_ && z - *ground_z_m_ > config_.takeoff_height_m) {
            flying_ = true;
        } else if (flying_ && z - *ground_z_m_ < config_.landing_height_m) {
            flying_ = false;
        }
    }
    EstimateState s;
    s.t_us = t_us;
    s.pos_m = ekf_.position();
    s.vel_mps = ekf_.velocity_world();
    s.att = ekf_.attitude();
    s.flying = flying_;
    return s;
}

void HostEstimator::imu(std::int64_t t_us, const Eigen::Vector3d& acc_mps2,
                        const Eigen::Vector3d& gyro_rps, EstimateOutput& out) {
    if (!acc_mps2.allFinite() || !gyro_rps.allFinite()) {
        reject(EstimateReject::kNonFinite);
        return;
    }
    advance(t_us, out.states);
    acc_sum_ += acc_mps2;
    gyro_sum_ += gyro_rps;
    ++imu_count_;
    ++accepted_;
}

void HostEstimator::sweep(std::int64_t t_us, int basestation, int sensor, int sweep,
                          double angle_rad, EstimateOutput& out) {
    if (!std::isfinite(angle_rad)) {
        reject(EstimateReject::kNonFinite);
        return;
    }
    if (sensor < 0 || sensor > 3 || sweep < 0 || sweep > 1) {
        reject(EstimateReject::kBadIndex);
        return;
    }
    if (basestation < 0 || basestation >= kMaxStations ||
        !stations_[static_cast<std::size_t>(basestation)]) {
        reject(EstimateReject::kUnknownStation);
        return;
    }
    advance(t_us, out.states);
    sweep_update(basestation, sensor, sweep, angle_rad, out);
    if (config_.yaw_error) {
        collect_beam(basestation, sensor, sweep, angle_rad, out);
    }
}

void HostEstimator::sweep_update(int basestation, int sensor, int sweep, double angle_rad,
                                 EstimateOutput& out) {
    const BaseStation& bs = *stations_[static_cast<std::size_t>(basestation)];
    const auto& xy = kDeckSensorsXY[static_cast<std::size_t>(sensor)];
    const Eigen::Vector3d point =
        ekf_.position() + ekf_.attitude() * Eigen::Vector3d(xy[0], xy[1], 0);
    const Eigen::Vector3d sr = bs.rot.transpose() * (point - bs.pos_m);
    const auto model = sweep_angle(bs, point, sweep);
    if (!model) {
        reject(EstimateReject::kSingular);
        return;
    }
    const double error = angle_rad - model->angle;
    if (!outlier_.validate(now_us_ / 1000, std::hypot(sr.x(), sr.y()), error)) {
        reject(EstimateReject::kOutlier);
        return;
    }
    OnboardEkf::Vector9 h = OnboardEkf::Vector9::Zero();
    h.segment<3>(0) = model->jacobian;
    const ScalarUpdate u = ekf_.update(error, h, config_.sweep_std_rad);
    ++accepted_;
    first_sweep_us_ = first_sweep_us_.value_or(now_us_);
    last_sweep_us_ = now_us_;
    out.updates.push_back({EstimateUpdate::Channel::kSweep, now_us_, basestation, sensor, sweep,
                           u.innovation, u.variance});
}

void HostEstimator::collect_beam(int basestation, int sensor, int sweep, double angle_rad,
                                 EstimateOutput& out) {
    auto& slot = beam_[static_cast<std::size_t>(sensor)][static_cast<std::size_t>(sweep)];
    if (basestation != beam_station_ || now_us_ - beam_start_us_ > config_.beam_group_us ||
        !std::isnan(slot)) {
        for (auto& s : beam_) {
            s.fill(kNaN);
        }
        beam_station_ = basestation;
        beam_start_us_ = now_us_;
    }
    slot = angle_rad;
    for (const auto& s : beam_) {
        if (std::isnan(s[0]) || std::isnan(s[1])) {
            return;
        }
    }
    const auto error = beam_yaw_error(*stations_[static_cast<std::size_t>(basestation)]);
    for (auto& s : beam_) {
        s.fill(kNaN);
    }
    if (!error) {
        return;
    }
    OnboardEkf::Vector9 h = OnboardEkf::Vector9::Zero();
    h[8] = 1.0;
    const ScalarUpdate u = ekf_.update(*error, h, config_.yaw_std_rad);
    out.updates.push_back(
        {EstimateUpdate::Channel::kHeading, now_us_, basestation, 0, 0, u.innovation, u.variance});
}

std::optional<double> HostEstimator::beam_yaw_error(const BaseStation& bs) const {
    // Reference §10.3: where the four beams meet the deck's plane (through the estimated
    // position, normal to the estimated body z) against where the estimate puts the sensors;
    // the rotation of each diagonal (sensors 0-3 and 1-2) about the normal, averaged.
    const Eigen::Matrix3d r = ekf_.attitude().toRotationMatrix();
    const Eigen::Vector3d n = r.col(2);
    const Eigen::Vector3d& p = ekf_.position();
    std::array<Eigen::Vector3d, 4> hit;
    std::array<Eigen::Vector3d, 4> sensor;
    for (std::size_t i = 0; i < 4; ++i) {
        const auto ray = beam_ray(bs, beam_[i][0], beam_[i][1]);
        if (!ray || std::abs(ray->dot(n)) < 1e-9) {
            return std::nullopt;
        }
        hit[i] = bs.pos_m + ((p - bs.pos_m).dot(n) / ray->dot(n)) * *ray;
        sensor[i] = p + r * Eigen::Vector3d(kDeckSensorsXY[i][0], kDeckSensorsXY[i][1], 0.0);
    }
    constexpr double kMinDiagonalM = 1e-4;  // the firmware's minIntersectionVectorLength
    double sum = 0.0;
    for (const auto& [a, b] : {std::pair{0, 3}, std::pair{1, 2}}) {
        const Eigen::Vector3d measured = hit[b] - hit[a];
        const Eigen::Vector3d predicted = sensor[b] - sensor[a];
        if (measured.norm() < kMinDiagonalM) {
            return std::nullopt;
        }
        sum += std::atan2(n.dot(predicted.cross(measured)), predicted.dot(measured));
    }
    return sum / 2.0;
}

}  // namespace cfguard::core
