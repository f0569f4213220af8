// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/drag_observer.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace cfguard::core {

namespace {

constexpr double kMaxStepS = 0.1;  // a longer gap restarts a filter instead of bridging it

Eigen::Matrix3d rotation(const std::array<double, 3>& rpy) {
    return (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

bool finite(const std::array<double, 3>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

/// The first-order low-pass weight of a step of dt, or 1 (restart) on a gap or a first sample.
double blend(std::optional<std::int64_t> last, std::int64_t t_us, double tau_s) {
    if (!last || t_us < *last) {
        return 1.0;
    }
    const double dt = static_cast<double>(t_us - *last) / 1e6;
    if (dt > kMaxStepS) {
        return 1.0;
    }
    return tau_s > 0.0 ? 1.0 - std::exp(-dt / tau_s) : 1.0;
}

}  // namespace

DragVelocityObserver::DragVelocityObserver(const DragObserverConfig& config) : config_(config) {}

void DragVelocityObserver::on_position_update(std::int64_t t_us) {
    if (!last_position_us_ || t_us > *last_position_us_) {
        last_position_us_ = t_us;
    }
}

void DragVelocityObserver::on_accelerometer(std::int64_t t_us,
                                            const std::array<double, 3>& acc_body_mps2) {
    if (!finite(acc_body_mps2) || (last_acc_us_ && t_us < *last_acc_us_)) {
        return;  // garbage or out of order: the filter keeps what it had
    }
    const double k = blend(last_acc_us_, t_us, config_.filter_tau_s);
    for (int i = 0; i < 2; ++i) {
        acc_lp_[i] += k * (acc_body_mps2[i] - acc_lp_[i]);
    }
    last_acc_us_ = t_us;
}

bool DragVelocityObserver::positioned() const {
    if (!last_position_us_ || !last_state_us_) {
        return false;
    }
    const double age = static_cast<double>(*last_state_us_ - *last_position_us_) / 1e6;
    return age <= config_.fresh_position_s;
}

void DragVelocityObserver::on_state(std::int64_t t_us, const std::array<double, 3>& vel_world_mps,
                                    const std::array<double, 3>& rpy_rad) {
    if (!finite(vel_world_mps) || !finite(rpy_rad) || (last_state_us_ && t_us < *last_state_us_)) {
        return;
    }
    const Eigen::Vector3d body =
        rotation(rpy_rad).transpose() *
        Eigen::Vector3d(vel_world_mps[0], vel_world_mps[1], vel_world_mps[2]);
    const std::optional<std::int64_t> previous = last_state_us_;
    const double k = vel_started_ ? blend(previous, t_us, config_.filter_tau_s) : 1.0;
    for (int i = 0; i < 2; ++i) {
        vel_body_lp_[i] += k * (body[i] - vel_body_lp_[i]);
    }
    vel_started_ = true;
    last_state_us_ = t_us;
    vel_world_ = vel_world_mps;
    rpy_ = rpy_rad;
    vel_body_z_ = body.z();
    const double dt = previous ? static_cast<double>(t_us - *previous) / 1e6 : 0.0;
    track_error(dt);
    // The accelerometer's filter must be running too, or the pair is not a sample.
    if (!positioned() || !last_acc_us_ || std::llabs(t_us - *last_acc_us_) > 100000) {
        return;
    }
    const double keep =
        config_.memory_s > 0.0 ? std::exp(-std::max(dt, 0.0) / config_.memory_s) : 1.0;
    for (int i = 0; i < 2; ++i) {
        Sums& s = sums_[i];
        const double x = vel_body_lp_[i];
        const double y = acc_lp_[i];
        s.n = s.n * keep + 1.0;
        s.x = s.x * keep + x;
        s.y = s.y * keep + y;
        s.xx = s.xx * keep + x * x;
        s.xy = s.xy * keep + x * y;
    }
}

void DragVelocityObserver::track_error(double dt) {
    if (positioned()) {
        error_ = {};  // the estimate is held to the positions: no error to correct
        tracking_ = true;
        return;
    }
    const auto v = velocity_world_xy();
    if (!v) {
        tracking_ = false;  // an outage that began before the fit was trusted: no baseline
        return;
    }
    if (!tracking_ || !(dt > 0.0) || dt > kMaxStepS) {
        return;  // a gap in the state samples: not integrated over, the error held
    }
    const double w = 2.0 * std::numbers::pi * config_.error_bandwidth_hz;
    for (int i = 0; i < 2; ++i) {
        Tracker& e = error_[i];
        const double measured = vel_world_[i] - (*v)[i];
        const double residual = measured - e.error;
        e.error += (e.rate + 2.0 * w * residual) * dt;
        e.rate += w * w * residual * dt;
    }
}

std::optional<DragVelocityObserver::AxisFit> DragVelocityObserver::fit(const Sums& s) const {
    if (s.n < config_.min_samples) {
        return std::nullopt;
    }
    const double mean_x = s.x / s.n;
    const double mean_y = s.y / s.n;
    const double var_x = s.xx / s.n - mean_x * mean_x;
    if (!(var_x >= config_.min_speed_std_mps * config_.min_speed_std_mps)) {
        return std::nullopt;  // hovering: nothing to fit a slope to
    }
    const double slope = (s.xy / s.n - mean_x * mean_y) / var_x;
    const double c = -slope;
    if (!(c >= config_.min_drag_per_s && c <= config_.max_drag_per_s)) {
        return std::nullopt;
    }
    return AxisFit{c, mean_y - slope * mean_x};
}

std::optional<DragVelocityObserver::Calibration> DragVelocityObserver::calibration() const {
    if (!config_.enabled) {
        return std::nullopt;
    }
    Calibration c;
    for (int i = 0; i < 2; ++i) {
        const auto a = fit(sums_[i]);
        if (!a) {
            return std::nullopt;
        }
        c.axes[i] = *a;
    }
    c.samples = std::min(sums_[0].n, sums_[1].n);
    return c;
}

std::optional<std::array<double, 2>> DragVelocityObserver::velocity_world_xy() const {
    const auto c = calibration();
    if (!c || !last_state_us_ || !last_acc_us_) {
        return std::nullopt;
    }
    Eigen::Vector3d body;
    for (int i = 0; i < 2; ++i) {
        body[i] = (c->axes[i].bias_mps2 - acc_lp_[i]) / c->axes[i].drag_per_s;
    }
    body.z() = vel_body_z_;
    const Eigen::Vector3d world = rotation(rpy_) * body;
    return std::array<double, 2>{world.x(), world.y()};
}

std::optional<std::array<double, 2>> DragVelocityObserver::estimate_error_xy() const {
    if (!calibration() || !tracking_) {
        return std::nullopt;
    }
    return std::array<double, 2>{error_[0].error, error_[1].error};
}

namespace {

bool velocity_xy(const Setpoints& s) {
    const auto& x = s.get(Axis::kX);
    const auto& y = s.get(Axis::kY);
    return x && y && x->mode == AxisMode::kVelocity && y->mode == AxisMode::kVelocity;
}

/// A descent that holds the vehicle level on a z velocity (not on raw thrust, where the tilt
/// of a velocity hold would cost lift the thrust does not make up).
bool holds_level_on_z_velocity(const Setpoints& s) {
    const auto& r = s.get(Axis::kRoll);
    const auto& p = s.get(Axis::kPitch);
    const auto& z = s.get(Axis::kZ);
    return r && p && r->mode == AxisMode::kAbs && p->mode == AxisMode::kAbs && r->value == 0.0 &&
           p->value == 0.0 && !s.get(Axis::kX) && !s.get(Axis::kY) && z &&
           z->mode == AxisMode::kVelocity;
}

void add(Setpoints& s, const std::array<double, 2>& error_xy) {
    const std::array<Axis, 2> axes{Axis::kX, Axis::kY};
    for (std::size_t i = 0; i < axes.size(); ++i) {
        auto& a = s.axes[static_cast<std::size_t>(axes[i])];
        if (a && a->mode == AxisMode::kVelocity) {
            a->value += error_xy[i];
        }
    }
}

}  // namespace

EmergencyPlan velocity_corrected(const EmergencyPlan& plan, const std::array<double, 2>& error_xy) {
    EmergencyPlan out = plan;
    if (velocity_xy(plan.levelout) && holds_level_on_z_velocity(plan.descent)) {
        out.descent.axes[static_cast<std::size_t>(Axis::kRoll)].reset();
        out.descent.axes[static_cast<std::size_t>(Axis::kPitch)].reset();
        out.descent.set(Axis::kX, AxisMode::kVelocity, 0.0);
        out.descent.set(Axis::kY, AxisMode::kVelocity, 0.0);
    }
    add(out.levelout, error_xy);
    add(out.descent, error_xy);
    return out;
}

PlanCorrector::PlanCorrector(const EmergencyPlan& plan, int restore_sends)
    : plan_(plan), setpoints_(plan), restore_sends_(restore_sends) {}

PlanCorrector::Send PlanCorrector::step(const DragVelocityObserver& observer) {
    if (observer.positioned()) {
        correcting_ = false;
        if (restores_left_ == 0) {
            return Send::kNothing;
        }
        --restores_left_;
        setpoints_ = plan_;
        return Send::kRestored;
    }
    const auto error = observer.estimate_error_xy();
    if (!error) {
        return Send::kNothing;  // no trusted fit (the vehicle only hovered), or disabled
    }
    setpoints_ = velocity_corrected(plan_, *error);
    restores_left_ = restore_sends_;
    correcting_ = true;
    return Send::kCorrected;
}

}  // namespace cfguard::core
