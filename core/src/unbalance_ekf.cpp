// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/unbalance_ekf.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace cfguard::core {

namespace {
constexpr double kStateLimit = 20.0;  // e^{2*20} ~ 2e17: far from overflow, far beyond physics
constexpr double kMgMmPerKgM = 1e9;
// A gap in the IMU stream longer than this many periods restarts the high-pass filters, whose
// state would otherwise turn the gap into a step.
constexpr std::int64_t kGapPeriods = 10;

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
}  // namespace

UnbalanceEkf::UnbalanceEkf(const UnbalanceConfig& config)
    : config_(config),
      delta0_(config.delta0_mg_mm / kMgMmPerKgM / (config.mass_kg * config.kf)),
      dt_s_(1.0 / config.rate_hz),
      period_us_(std::max<std::int64_t>(1, std::llround(1e6 / config.rate_hz))),
      hp_x_(FilterKind::kHighPass, config.highpass_hz, config.rate_hz),
      hp_y_(FilterKind::kHighPass, config.highpass_hz, config.rate_hz) {
    Vector qd;
    qd.setConstant(config.q_delta * config.q_delta);
    qd[kPropellers] = config.q_noise * config.q_noise;
    q_ = (qd * dt_s_).asDiagonal();
    reset();
}

void UnbalanceEkf::reset() {
    x_.setZero();
    Vector p0;
    p0.setConstant(config_.p0_delta);
    p0[kPropellers] = config_.p0_noise;
    p_ = p0.asDiagonal();
    hp_x_.reset();
    hp_y_.reset();
    started_ = false;
    steps_ = 0;
}

bool UnbalanceEkf::update(std::int64_t t_us, const std::array<double, 3>& acc_mps2,
                          const std::array<double, kPropellers>& pwm) {
    if (started_ && t_us < next_tick_us_) {
        return false;
    }
    if (!std::isfinite(acc_mps2[0]) || !std::isfinite(acc_mps2[1]) ||
        !std::all_of(pwm.begin(), pwm.end(), [](double d) { return std::isfinite(d); })) {
        ++skipped_;
        return false;
    }
    if (!started_ || t_us - next_tick_us_ > kGapPeriods * period_us_) {
        hp_x_.reset();
        hp_y_.reset();
        next_tick_us_ = t_us;
        started_ = true;
    }
    next_tick_us_ += period_us_;
    const double ax = hp_x_.update(acc_mps2[0]);
    const double ay = hp_y_.update(acc_mps2[1]);
    std::array<double, kPropellers> f{};
    for (int i = 0; i < kPropellers; ++i) {
        f[i] = pwm_to_thrust_n(std::clamp(pwm[i], 0.0, 65535.0));
    }
    step(ax * ax + ay * ay, f);
    return true;
}

void UnbalanceEkf::step(double y, const std::array<double, kPropellers>& force_n) {
    if (!std::isfinite(y)) {
        ++skipped_;
        return;
    }
    p_ += q_;  // (4.26): the states are a random walk

    const double sd0 = config_.sigma_d0_mps2;
    Eigen::Matrix<double, 1, kPropellers + 1> h;
    double predicted = 0.0;
    for (int i = 0; i < kPropellers; ++i) {
        const double term = force_n[i] * force_n[i] * std::exp(2.0 * x_[i]) * delta0_ * delta0_;
        predicted += term;
        h[i] = 2.0 * term;  // (4.24)
    }
    const double noise_term = std::exp(2.0 * x_[kPropellers]) * sd0 * sd0;
    predicted += 2.0 * noise_term;      // (4.23)
    h[kPropellers] = 4.0 * noise_term;  // (4.25)

    const double r = config_.r_rel * config_.r_rel * predicted * predicted;
    const double s = (h * p_ * h.transpose())(0, 0) + r;
    if (!(s > 0.0) || !std::isfinite(s)) {
        ++skipped_;
        return;
    }
    const Vector k = p_ * h.transpose() / s;
    x_ += k * (y - predicted);
    x_ = x_.cwiseMax(-kStateLimit).cwiseMin(kStateLimit);
    const Matrix ikh = Matrix::Identity() - k * h;
    p_ = ikh * p_ * ikh.transpose() + k * r * k.transpose();  // Joseph form
    p_ = 0.5 * (p_ + p_.transpose());
    ++steps_;
}

UnbalanceEstimate UnbalanceEkf::estimate() const {
    UnbalanceEstimate e;
    e.steps = steps_;
    for (int i = 0; i < kPropellers; ++i) {
        e.unbalance_mg_mm[i] = std::exp(x_[i]) * config_.delta0_mg_mm;  // (4.21) decoded
    }
    e.noise_std_mps2 = std::exp(x_[kPropellers]) * config_.sigma_d0_mps2;  // (4.22)

    std::array<int, kPropellers> order{0, 1, 2, 3};
    std::sort(order.begin(), order.end(), [this](int a, int b) { return x_[a] > x_[b]; });
    const int top = order[0];
    const int second = order[1];
    // The top propeller is named when its m*r exceeds the flag and stands flag_ratio above the
    // second; with the Gaussian posterior on x, each condition holds with probability Phi(z).
    const double var_diff = p_(top, top) + p_(second, second) - 2.0 * p_(top, second);
    const double z_ratio = (x_[top] - x_[second] - std::log(config_.flag_ratio)) /
                           std::sqrt(std::max(var_diff, 1e-12));
    const double z_mag = (x_[top] - std::log(config_.flag_mg_mm / config_.delta0_mg_mm)) /
                         std::sqrt(std::max(p_(top, top), 1e-12));
    const double p_named = normal_cdf(std::min(z_ratio, z_mag));
    if (z_ratio >= 0.0 && z_mag >= 0.0) {
        e.damaged = top + 1;
        e.confidence = p_named;
    } else {
        e.damaged = 0;
        e.confidence = 1.0 - p_named;
    }
    return e;
}

}  // namespace cfguard::core

namespace cfguard::core {

struct UnbalanceBank::Vehicle {
    Vehicle(std::string vehicle_id, const UnbalanceConfig& c) : id(std::move(vehicle_id)), ekf(c) {}
    std::string id;
    VehicleClock clock;
    UnbalanceEkf ekf;
    std::int64_t next_report_us = 0;
    bool reported = false;
};

UnbalanceBank::UnbalanceBank(UnbalanceConfig config, std::int64_t report_every_us)
    : config_(config), report_every_us_(report_every_us) {}
UnbalanceBank::~UnbalanceBank() = default;

bool UnbalanceBank::process(std::int64_t t_us, std::string_view vehicle,
                            const std::array<double, 3>& acc,
                            const std::array<double, kPropellers>& pwm, std::vector<Report>& out) {
    const auto finite = [](double v) { return std::isfinite(v); };
    if (!std::all_of(acc.begin(), acc.end(), finite) ||
        !std::all_of(pwm.begin(), pwm.end(), finite)) {
        return counters_.reject(RejectReason::kNonFinite);
    }
    if (!std::all_of(pwm.begin(), pwm.end(), [](double d) { return d >= 0.0 && d <= 65535.0; })) {
        return counters_.reject(RejectReason::kOutOfRange);
    }
    Vehicle& v = vehicles_.get(vehicle, config_);
    const auto check = admit_time(v.clock, t_us, counters_);
    if (check == VehicleClock::Check::kBackwards) {
        return false;
    }
    if (check == VehicleClock::Check::kReboot) {
        v.ekf.reset();
        v.reported = false;
    }
    v.clock.accept(t_us);
    ++counters_.accepted;
    v.ekf.update(t_us, acc, pwm);
    if (report_every_us_ > 0) {
        if (!v.reported) {
            v.next_report_us = t_us + report_every_us_;
            v.reported = true;
        } else if (t_us >= v.next_report_us) {
            out.push_back({t_us, v.id, v.ekf.estimate()});
            v.next_report_us += report_every_us_;
            if (v.next_report_us <= t_us) {  // a gap in the data: report from now on
                v.next_report_us = t_us + report_every_us_;
            }
        }
    }
    return true;
}

std::vector<UnbalanceBank::Report> UnbalanceBank::final_estimates() const {
    std::vector<Report> out;
    out.reserve(vehicles_.size());
    vehicles_.for_each([&out](const Vehicle& v) {
        out.push_back({v.clock.last_us(), v.id, v.ekf.estimate()});
    });
    std::sort(out.begin(), out.end(),
              [](const Report& a, const Report& b) { return a.vehicle < b.vehicle; });
    return out;
}

}  // namespace cfguard::core
