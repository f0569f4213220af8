// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/mocap_alignment.hpp"

#include <algorithm>
#include <cmath>

#include "cfguard/core/lighthouse_model.hpp"

namespace cfguard::core {

namespace {

bool finite(const MocapPose& p) {
    return std::isfinite(p.t_s) && p.pos_m.allFinite() && p.att.coeffs().allFinite() &&
           p.att.norm() > 0.5;
}

double quantile(std::vector<double>& v, double q) {
    if (v.empty()) {
        return 0.0;
    }
    const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
}

/// Mean of min(residual^2, clip^2) over `sweeps`, a sweep without a prediction counting clip^2:
/// a map that puts the flight off the track is as bad as one that explains nothing.
double clipped_cost(const std::vector<SweepObservation>& sweeps,
                    const HostEstimator::Stations& stations, const MocapTrack& track,
                    const ClockMap& map, double clip) {
    const double cap = clip * clip;
    double sum = 0.0;
    for (const auto& o : sweeps) {
        const auto p = predicted_angle(o, stations, track, map);
        sum += p ? std::min(cap, (o.angle_rad - *p) * (o.angle_rad - *p)) : cap;
    }
    return sweeps.empty() ? cap : sum / static_cast<double>(sweeps.size());
}

}  // namespace

MocapTrack::MocapTrack(std::vector<MocapPose> poses, double max_gap_s) : max_gap_s_(max_gap_s) {
    std::erase_if(poses, [](const MocapPose& p) { return !finite(p); });
    std::stable_sort(poses.begin(), poses.end(),
                     [](const MocapPose& a, const MocapPose& b) { return a.t_s < b.t_s; });
    poses.erase(std::unique(poses.begin(), poses.end(),
                            [](const MocapPose& a, const MocapPose& b) { return a.t_s == b.t_s; }),
                poses.end());
    for (auto& p : poses) {
        p.att.normalize();
    }
    poses_ = std::move(poses);
}

std::optional<MocapPose> MocapTrack::at(double t_s) const {
    if (poses_.empty() || !(t_s >= poses_.front().t_s) || !(t_s <= poses_.back().t_s)) {
        return std::nullopt;
    }
    const auto hi = std::lower_bound(poses_.begin(), poses_.end(), t_s,
                                     [](const MocapPose& p, double t) { return p.t_s < t; });
    if (hi->t_s == t_s) {
        return *hi;
    }
    const auto& b = *hi;
    const auto& a = *(hi - 1);
    if (b.t_s - a.t_s > max_gap_s_) {
        return std::nullopt;
    }
    const double u = (t_s - a.t_s) / (b.t_s - a.t_s);
    return MocapPose{t_s, a.pos_m + u * (b.pos_m - a.pos_m), a.att.slerp(u, b.att)};
}

std::optional<Eigen::Vector3d> MocapTrack::velocity(double t_s, double half_window_s) const {
    const auto before = at(t_s - half_window_s);
    const auto after = at(t_s + half_window_s);
    if (!before || !after) {
        return std::nullopt;
    }
    return (after->pos_m - before->pos_m) / (2.0 * half_window_s);
}

std::optional<double> predicted_angle(const SweepObservation& o,
                                      const HostEstimator::Stations& stations,
                                      const MocapTrack& track, const ClockMap& map) {
    if (o.basestation < 0 || o.basestation >= HostEstimator::kMaxStations || o.sensor < 0 ||
        o.sensor > 3 || o.sweep < 0 || o.sweep > 1) {
        return std::nullopt;
    }
    const auto& bs = stations[static_cast<std::size_t>(o.basestation)];
    if (!bs) {
        return std::nullopt;
    }
    const auto pose = track.at(map.to_mocap(static_cast<double>(o.t_us) * 1e-6));
    if (!pose) {
        return std::nullopt;
    }
    const auto& xy = kDeckSensorsXY[static_cast<std::size_t>(o.sensor)];
    const Eigen::Vector3d point = pose->pos_m + pose->att * Eigen::Vector3d(xy[0], xy[1], 0.0);
    const auto model = sweep_angle(*bs, point, o.sweep);
    if (!model) {
        return std::nullopt;
    }
    return model->angle;
}

ClockFit judge_clock(const std::vector<SweepObservation>& sweeps,
                     const HostEstimator::Stations& stations, const MocapTrack& track,
                     const ClockMap& map) {
    std::vector<double> abs_residuals;
    abs_residuals.reserve(sweeps.size());
    for (const auto& o : sweeps) {
        if (const auto p = predicted_angle(o, stations, track, map)) {
            abs_residuals.push_back(std::abs(o.angle_rad - *p));
        }
    }
    ClockFit fit;
    fit.map = map;
    fit.residuals = abs_residuals.size();
    fit.median_abs_residual_rad = quantile(abs_residuals, 0.5);
    fit.p90_abs_residual_rad = quantile(abs_residuals, 0.9);
    return fit;
}

std::optional<ClockFit> fit_mocap_clock(const std::vector<SweepObservation>& sweeps,
                                        const HostEstimator::Stations& stations,
                                        const MocapTrack& track, const ClockFitConfig& config) {
    if (sweeps.empty() || track.empty()) {
        return std::nullopt;
    }
    const auto [first, last] = std::minmax_element(
        sweeps.begin(), sweeps.end(),
        [](const SweepObservation& a, const SweepObservation& b) { return a.t_us < b.t_us; });
    const double t0 = static_cast<double>(first->t_us) * 1e-6;
    const double t1 = static_cast<double>(last->t_us) * 1e-6;
    const double centre = 0.5 * (t0 + t1);
    const double half_span = std::max(0.5 * (t1 - t0), 1.0);

    // Coarse: every offset that puts the vehicle's centre on the track, every rate whose drift
    // over half the flight stays within one offset step of the next rate's.
    std::vector<SweepObservation> subset;
    const std::size_t stride = std::max<std::size_t>(1, sweeps.size() / config.coarse_samples);
    for (std::size_t i = 0; i < sweeps.size(); i += stride) {
        subset.push_back(sweeps[i]);
    }
    // A track of hours would make the grid too fine to search: at most kMaxOffsetSteps.
    constexpr double kMaxOffsetSteps = 20000.0;
    const double offset_step =
        std::max(config.coarse_offset_step_s, (track.end_s() - track.start_s()) / kMaxOffsetSteps);
    const double rate_step = offset_step / half_span;
    const int rate_steps = static_cast<int>(std::ceil(config.max_rate_error / rate_step));
    const int offset_steps =
        static_cast<int>(std::ceil((track.end_s() - track.start_s()) / offset_step));
    ClockMap best{centre, track.start_s(), 1.0};
    double best_cost = clipped_cost(subset, stations, track, best, config.clip_rad);
    for (int k = -rate_steps; k <= rate_steps; ++k) {
        for (int i = 0; i <= offset_steps; ++i) {
            const ClockMap m{centre, track.start_s() + i * offset_step, 1.0 + k * rate_step};
            const double c = clipped_cost(subset, stations, track, m, config.clip_rad);
            if (c < best_cost) {
                best_cost = c;
                best = m;
            }
        }
    }

    // Refine on every sweep: a pattern search in offset and rate, halving the steps until the
    // offset step is below the final one.
    double step_offset = offset_step;
    double step_rate = rate_step;
    best_cost = clipped_cost(sweeps, stations, track, best, config.clip_rad);
    while (step_offset >= config.final_offset_step_s) {
        bool moved = false;
        for (const auto& [da, db] : {std::pair{1.0, 0.0}, std::pair{-1.0, 0.0}, std::pair{0.0, 1.0},
                                     std::pair{0.0, -1.0}}) {
            const ClockMap m{centre, best.offset_s + da * step_offset, best.rate + db * step_rate};
            if (std::abs(m.rate - 1.0) > config.max_rate_error) {
                continue;
            }
            const double c = clipped_cost(sweeps, stations, track, m, config.clip_rad);
            if (c < best_cost) {
                best_cost = c;
                best = m;
                moved = true;
            }
        }
        if (!moved) {
            step_offset *= 0.5;
            step_rate *= 0.5;
        }
    }
    ClockFit fit = judge_clock(sweeps, stations, track, best);
    if (fit.residuals == 0) {
        return std::nullopt;
    }
    return fit;
}

}  // namespace cfguard::core
