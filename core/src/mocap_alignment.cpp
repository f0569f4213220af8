// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/mocap_alignment.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>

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

/// A station's model angle, for one sweep, of the point `where` makes of the mocap pose at
/// vehicle time t_us; nullopt without the station, the pose or a defined model.
template <class Where>
std::optional<double> model_angle(const HostEstimator::Stations& stations, int basestation,
                                  int sweep, std::int64_t t_us, const MocapTrack& track,
                                  const ClockMap& map, Where&& where) {
    if (basestation < 0 || basestation >= HostEstimator::kMaxStations || sweep < 0 || sweep > 1) {
        return std::nullopt;
    }
    const auto& bs = stations[static_cast<std::size_t>(basestation)];
    if (!bs) {
        return std::nullopt;
    }
    const auto pose = track.at(map.to_mocap(static_cast<double>(t_us) * 1e-6));
    if (!pose) {
        return std::nullopt;
    }
    const auto model = sweep_angle(*bs, where(*pose), sweep);
    if (!model) {
        return std::nullopt;
    }
    return model->angle;
}

/// Up to n elements spread evenly over `all` (all of them when there are fewer).
template <class T>
std::vector<T> spread(const std::vector<T>& all, std::size_t n) {
    std::vector<T> out;
    const std::size_t stride = std::max<std::size_t>(1, all.size() / std::max<std::size_t>(1, n));
    for (std::size_t i = 0; i < all.size(); i += stride) {
        out.push_back(all[i]);
    }
    return out;
}

/// The coarse grid of clock maps both fits search: every offset that puts the flight's centre
/// on the track, every rate whose drift over half the flight stays within one offset step of
/// the next rate's. A track of hours would make it too fine to search: at most 20 000 offsets.
struct ClockGrid {
    double centre_s = 0.0;
    double start_s = 0.0;
    double offset_step_s = 0.0;
    double rate_step = 0.0;
    int offset_steps = 0;
    int rate_steps = 0;

    ClockGrid(double t0_s, double t1_s, const MocapTrack& track, const ClockFitConfig& config)
        : centre_s(0.5 * (t0_s + t1_s)), start_s(track.start_s()) {
        constexpr double kMaxOffsetSteps = 20000.0;
        const double span = track.end_s() - track.start_s();
        offset_step_s = std::max(config.coarse_offset_step_s, span / kMaxOffsetSteps);
        rate_step = offset_step_s / std::max(0.5 * (t1_s - t0_s), 1.0);
        rate_steps = static_cast<int>(std::ceil(config.max_rate_error / rate_step));
        offset_steps = static_cast<int>(std::ceil(span / offset_step_s));
    }
    template <class F>
    void for_each(F&& f) const {
        for (int k = -rate_steps; k <= rate_steps; ++k) {
            for (int i = 0; i <= offset_steps; ++i) {
                f(ClockMap{centre_s, start_s + i * offset_step_s, 1.0 + k * rate_step});
            }
        }
    }
};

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
    if (o.sensor < 0 || o.sensor > 3) {
        return std::nullopt;
    }
    const auto& xy = kDeckSensorsXY[static_cast<std::size_t>(o.sensor)];
    return model_angle(stations, o.basestation, o.sweep, o.t_us, track, map,
                       [&](const MocapPose& pose) -> Eigen::Vector3d {
                           return pose.pos_m + pose.att * Eigen::Vector3d(xy[0], xy[1], 0.0);
                       });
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
    const ClockGrid grid(static_cast<double>(first->t_us) * 1e-6,
                         static_cast<double>(last->t_us) * 1e-6, track, config);
    const auto subset = spread(sweeps, config.coarse_samples);
    ClockMap best{grid.centre_s, track.start_s(), 1.0};
    double best_cost = clipped_cost(subset, stations, track, best, config.clip_rad);
    grid.for_each([&](const ClockMap& m) {
        const double c = clipped_cost(subset, stations, track, m, config.clip_rad);
        if (c < best_cost) {
            best_cost = c;
            best = m;
        }
    });

    // Refine on every sweep: a pattern search in offset and rate, halving the steps until the
    // offset step is below the final one.
    double step_offset = grid.offset_step_s;
    double step_rate = grid.rate_step;
    best_cost = clipped_cost(sweeps, stations, track, best, config.clip_rad);
    while (step_offset >= config.final_offset_step_s) {
        bool moved = false;
        for (const auto& [da, db] : {std::pair{1.0, 0.0}, std::pair{-1.0, 0.0}, std::pair{0.0, 1.0},
                                     std::pair{0.0, -1.0}}) {
            const ClockMap m{best.centre_s, best.offset_s + da * step_offset,
                             best.rate + db * step_rate};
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

std::optional<RigidMap> fit_rigid(std::span<const Eigen::Vector3d> from,
                                  std::span<const Eigen::Vector3d> to) {
    if (from.size() != to.size() || from.size() < 3) {
        return std::nullopt;
    }
    Eigen::Vector3d from_mean = Eigen::Vector3d::Zero();
    Eigen::Vector3d to_mean = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < from.size(); ++i) {
        from_mean += from[i];
        to_mean += to[i];
    }
    from_mean /= static_cast<double>(from.size());
    to_mean /= static_cast<double>(to.size());
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < from.size(); ++i) {
        h += (from[i] - from_mean) * (to[i] - to_mean).transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    // Collinear points leave the rotation about their line free: the second value vanishes.
    if (!(sv(0) > 0.0) || sv(1) < 1e-9 * sv(0)) {
        return std::nullopt;
    }
    const Eigen::Matrix3d u = svd.matrixU();
    const Eigen::Matrix3d v = svd.matrixV();
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (v * u.transpose()).determinant() < 0.0 ? -1.0 : 1.0;  // a rotation, not a mirror
    RigidMap map;
    map.rotation = v * d * u.transpose();
    map.translation = to_mean - map.rotation * from_mean;
    return map;
}

std::vector<CentreSweep> centre_sweeps(const std::vector<SweepObservation>& sweeps) {
    constexpr std::int64_t kFrameUs = 2000;
    std::vector<const SweepObservation*> sorted;
    sorted.reserve(sweeps.size());
    for (const auto& o : sweeps) {
        if (o.basestation >= 0 && o.basestation < HostEstimator::kMaxStations && o.sensor >= 0 &&
            o.sensor <= 3 && o.sweep >= 0 && o.sweep <= 1 && std::isfinite(o.angle_rad)) {
            sorted.push_back(&o);
        }
    }
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const auto* a, const auto* b) { return a->t_us < b->t_us; });
    struct Pending {
        std::int64_t start_us = 0;
        unsigned sensors = 0;  // bit per photodiode
        std::int64_t t_sum_us = 0;
        double angle_sum = 0.0;
    };
    std::array<Pending, 2 * HostEstimator::kMaxStations> pending{};
    std::vector<CentreSweep> out;
    const auto flush = [&](std::size_t key) {
        Pending& p = pending[key];
        if (p.sensors == 0xF) {
            out.push_back({p.t_sum_us / 4, static_cast<int>(key / 2), static_cast<int>(key % 2),
                           p.angle_sum / 4.0});
        }
        p = Pending{};
    };
    for (const auto* o : sorted) {
        const auto key = static_cast<std::size_t>(o->basestation * 2 + o->sweep);
        Pending& p = pending[key];
        const unsigned bit = 1U << static_cast<unsigned>(o->sensor);
        if (p.sensors != 0 && (o->t_us - p.start_us > kFrameUs || (p.sensors & bit) != 0)) {
            flush(key);
        }
        if (p.sensors == 0) {
            p.start_us = o->t_us;
        }
        p.sensors |= bit;
        p.t_sum_us += o->t_us;
        p.angle_sum += o->angle_rad;
    }
    for (std::size_t key = 0; key < pending.size(); ++key) {
        flush(key);
    }
    std::stable_sort(out.begin(), out.end(),
                     [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
    return out;
}

std::vector<CentreFix> triangulate_centres(const std::vector<CentreSweep>& sweeps,
                                           const HostEstimator::Stations& stations) {
    constexpr std::int64_t kBeamUs = 2000;   // both sweeps of one frame
    constexpr std::int64_t kPairUs = 10000;  // two stations' beams of one instant
    constexpr double kMaxMissM = 0.05;       // beams further apart are not of one point
    struct Beam {
        std::int64_t t_us = 0;
        Eigen::Vector3d dir = Eigen::Vector3d::Zero();
        bool valid = false;
    };
    struct Last {
        std::int64_t t_us = 0;
        double angle = 0.0;
        bool valid = false;
    };
    std::array<std::array<Last, 2>, HostEstimator::kMaxStations> last{};
    std::array<Beam, HostEstimator::kMaxStations> beams{};
    std::vector<CentreFix> fixes;
    for (const auto& c : sweeps) {
        const auto bs = static_cast<std::size_t>(c.basestation);
        if (bs >= stations.size() || !stations[bs] || c.sweep < 0 || c.sweep > 1) {
            continue;
        }
        last[bs][static_cast<std::size_t>(c.sweep)] = {c.t_us, c.angle_rad, true};
        const auto& other = last[bs][static_cast<std::size_t>(1 - c.sweep)];
        if (!other.valid || std::abs(c.t_us - other.t_us) > kBeamUs) {
            continue;
        }
        const double s0 = c.sweep == 0 ? c.angle_rad : other.angle;
        const double s1 = c.sweep == 1 ? c.angle_rad : other.angle;
        const auto dir = beam_ray(*stations[bs], s0, s1);
        last[bs][0].valid = last[bs][1].valid = false;  // one beam per frame
        if (!dir) {
            continue;
        }
        const std::int64_t t_us = (c.t_us + other.t_us) / 2;
        beams[bs] = {t_us, *dir, true};
        // The other station's beam nearest in time.
        std::size_t partner = bs;
        for (std::size_t k = 0; k < beams.size(); ++k) {
            if (k != bs && beams[k].valid && std::abs(beams[k].t_us - t_us) <= kPairUs &&
                (partner == bs ||
                 std::abs(beams[k].t_us - t_us) < std::abs(beams[partner].t_us - t_us))) {
                partner = k;
            }
        }
        if (partner == bs) {
            continue;
        }
        const Eigen::Vector3d& p1 = stations[bs]->pos_m;
        const Eigen::Vector3d& p2 = stations[partner]->pos_m;
        const Eigen::Vector3d& d1 = beams[bs].dir;
        const Eigen::Vector3d& d2 = beams[partner].dir;
        const Eigen::Vector3d w = p1 - p2;
        const double b = d1.dot(d2);
        const double denom = 1.0 - b * b;  // unit directions
        if (denom < 1e-9) {
            continue;  // parallel beams meet nowhere in particular
        }
        const double s = (b * d2.dot(w) - d1.dot(w)) / denom;
        const double u = (d2.dot(w) - b * d1.dot(w)) / denom;
        if (s <= 0.0 || u <= 0.0) {
            continue;  // behind a station
        }
        const Eigen::Vector3d q1 = p1 + s * d1;
        const Eigen::Vector3d q2 = p2 + u * d2;
        if ((q1 - q2).norm() > kMaxMissM) {
            continue;
        }
        fixes.push_back(
            {static_cast<double>(t_us + beams[partner].t_us) * 0.5e-6, 0.5 * (q1 + q2)});
    }
    return fixes;
}

std::optional<double> predicted_centre_angle(const CentreSweep& o,
                                             const HostEstimator::Stations& stations,
                                             const MocapTrack& track, const ClockMap& map,
                                             const RigidMap& frame) {
    return model_angle(stations, o.basestation, o.sweep, o.t_us, track, map,
                       [&](const MocapPose& pose) { return frame.apply(pose.pos_m); });
}

namespace {

double centre_cost(const std::vector<CentreSweep>& sweeps, const HostEstimator::Stations& stations,
                   const MocapTrack& track, const ClockMap& map, const RigidMap& frame,
                   double clip) {
    const double cap = clip * clip;
    double sum = 0.0;
    for (const auto& o : sweeps) {
        const auto p = predicted_centre_angle(o, stations, track, map, frame);
        sum += p ? std::min(cap, (o.angle_rad - *p) * (o.angle_rad - *p)) : cap;
    }
    return sweeps.empty() ? cap : sum / static_cast<double>(sweeps.size());
}

/// The best rigid map of the track onto the fixes under one clock map, and its cost: the mean
/// of min(distance^2, clip^2), a fix off the track counting clip^2.
std::pair<double, RigidMap> rigid_cost(const std::vector<CentreFix>& fixes, const MocapTrack& track,
                                       const ClockMap& map, double clip_m) {
    const double cap = clip_m * clip_m;
    std::vector<Eigen::Vector3d> from;
    std::vector<Eigen::Vector3d> to;
    for (const auto& f : fixes) {
        if (const auto pose = track.at(map.to_mocap(f.t_s))) {
            from.push_back(pose->pos_m);
            to.push_back(f.pos_m);
        }
    }
    const auto rigid = fit_rigid(from, to);
    if (!rigid || from.size() < fixes.size() / 2) {
        return {cap, RigidMap{}};
    }
    double sum = static_cast<double>(fixes.size() - from.size()) * cap;
    for (std::size_t i = 0; i < from.size(); ++i) {
        sum += std::min(cap, (rigid->apply(from[i]) - to[i]).squaredNorm());
    }
    return {sum / static_cast<double>(fixes.size()), *rigid};
}

}  // namespace

std::variant<FrameFit, std::string> fit_mocap_frame(const std::vector<SweepObservation>& sweeps,
                                                    const HostEstimator::Stations& stations,
                                                    const MocapTrack& track,
                                                    const ClockFitConfig& config) {
    constexpr std::size_t kMinFixes = 10;
    constexpr double kMinSpreadM = 0.1;
    constexpr double kCoarseClipM = 0.1;
    const auto centres = centre_sweeps(sweeps);
    const auto fixes = triangulate_centres(centres, stations);
    if (track.empty()) {
        return std::string("the mocap track has no finite sample");
    }
    if (fixes.size() < kMinFixes) {
        return "only " + std::to_string(fixes.size()) +
               " positions triangulated (frames where two stations saw all four photodiodes "
               "within 10 ms): at least 10 are needed";
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& f : fixes) {
        mean += f.pos_m;
    }
    mean /= static_cast<double>(fixes.size());
    {
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const auto& f : fixes) {
            cov += (f.pos_m - mean) * (f.pos_m - mean).transpose();
        }
        cov /= static_cast<double>(fixes.size());
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        const double second = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));  // ascending
        if (second < kMinSpreadM) {
            char text[200];
            std::snprintf(text, sizeof text,
                          "the flight spreads %.3f m RMS in its second direction (%.3f m in its "
                          "first): under %.1f m a rotation of the frame stays free",
                          second, std::sqrt(std::max(0.0, eig.eigenvalues()(2))), kMinSpreadM);
            return std::string(text);
        }
    }
    // Coarse, on fit_mocap_clock's grid, with the rigid map each clock map implies.
    const ClockGrid grid(static_cast<double>(centres.front().t_us) * 1e-6,
                         static_cast<double>(centres.back().t_us) * 1e-6, track, config);
    const auto subset = spread(fixes, config.coarse_samples);
    ClockMap best{grid.centre_s, track.start_s(), 1.0};
    // Not a structured binding: clang 14 (the fuzz tree's compiler) cannot capture one.
    auto [start_cost, start_frame] = rigid_cost(subset, track, best, kCoarseClipM);
    double best_cost = start_cost;
    RigidMap frame = start_frame;
    grid.for_each([&](const ClockMap& m) {
        const auto [c, r] = rigid_cost(subset, track, m, kCoarseClipM);
        if (c < best_cost) {
            best_cost = c;
            best = m;
            frame = r;
        }
    });

    // Fine, on the angles: offset, rate, three small rotations (about the Lighthouse frame's
    // axes through the flight's centroid `mean`, so that a turn does not also move it) and
    // the translation, every step halved together.
    double step_offset = grid.offset_step_s;
    double step_rate = grid.rate_step;
    double step_rotation = 0.01;     // [rad]
    double step_translation = 0.01;  // [m]
    best_cost = centre_cost(centres, stations, track, best, frame, config.clip_rad);
    while (step_offset >= config.final_offset_step_s) {
        bool moved = false;
        for (int axis = 0; axis < 8; ++axis) {
            for (const double sign : {1.0, -1.0}) {
                ClockMap m = best;
                RigidMap r = frame;
                if (axis == 0) {
                    m.offset_s += sign * step_offset;
                } else if (axis == 1) {
                    m.rate += sign * step_rate;
                    if (std::abs(m.rate - 1.0) > config.max_rate_error) {
                        continue;
                    }
                } else if (axis < 5) {
                    const Eigen::Matrix3d turn =
                        Eigen::AngleAxisd(sign * step_rotation, Eigen::Vector3d::Unit(axis - 2))
                            .toRotationMatrix();
                    r.rotation = turn * r.rotation;
                    r.translation = turn * (r.translation - mean) + mean;
                } else {
                    r.translation(axis - 5) += sign * step_translation;
                }
                const double c = centre_cost(centres, stations, track, m, r, config.clip_rad);
                if (c < best_cost) {
                    best_cost = c;
                    best = m;
                    frame = r;
                    moved = true;
                }
            }
        }
        if (!moved) {
            step_offset *= 0.5;
            step_rate *= 0.5;
            step_rotation *= 0.5;
            step_translation *= 0.5;
        }
    }
    std::vector<double> abs_residuals;
    for (const auto& o : centres) {
        if (const auto p = predicted_centre_angle(o, stations, track, best, frame)) {
            abs_residuals.push_back(std::abs(o.angle_rad - *p));
        }
    }
    if (abs_residuals.empty()) {
        return std::string("no clock and frame put a sweep on the mocap track");
    }
    FrameFit fit;
    fit.map = best;
    fit.frame = frame;
    fit.fixes = fixes.size();
    fit.residuals = abs_residuals.size();
    fit.median_abs_residual_rad = quantile(abs_residuals, 0.5);
    fit.p90_abs_residual_rad = quantile(abs_residuals, 0.9);
    return fit;
}

}  // namespace cfguard::core
