// SPDX-License-Identifier: Apache-2.0
#include "estimate_command.hpp"

#include <fmt/format.h>

#include <cmath>
#include <iterator>
#include <map>
#include <numbers>
#include <ostream>
#include <random>
#include <sstream>

#include "geometry_yaml.hpp"

namespace cfguard::svc {

namespace {

constexpr std::string_view kCommand = "estimate";
constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr std::size_t kFlushBytes = 1U << 16U;

std::optional<double> parse_seconds(const std::string& s) {
    std::istringstream in(s);
    double v = 0.0;
    if (!(in >> v) || !in.eof() || !std::isfinite(v)) {
        return std::nullopt;
    }
    return v;
}

/// "A:B" as two finite numbers.
std::optional<std::pair<double, double>> parse_pair(const std::string& text) {
    const auto colon = text.find(':');
    if (colon == std::string::npos) {
        return std::nullopt;
    }
    const auto a = parse_seconds(text.substr(0, colon));
    const auto b = parse_seconds(text.substr(colon + 1));
    if (!a || !b) {
        return std::nullopt;
    }
    return std::pair{*a, *b};
}

std::int64_t to_us(double s) { return static_cast<std::int64_t>(std::llround(s * 1e6)); }

void append_vec(std::string& buf, const Eigen::Vector3d& v) {
    fmt::format_to(std::back_inserter(buf), "[{:.6g},{:.6g},{:.6g}]", v.x(), v.y(), v.z());
}

// `vehicle` below is the name as a JSON string (json_string), quotes included.
void write_state(std::string& buf, const std::string& vehicle, const core::EstimateState& s,
                 const std::optional<std::array<double, 2>>& corrected_xy) {
    fmt::format_to(std::back_inserter(buf), R"({{"t_us":{},"vehicle":{},"type":"state","pos":)",
                   s.t_us, vehicle);
    append_vec(buf, s.pos_m);
    buf += ",\"vel\":";
    append_vec(buf, s.vel_mps);
    if (corrected_xy) {
        fmt::format_to(std::back_inserter(buf), R"(,"vel_corrected":[{:.6g},{:.6g}])",
                       (*corrected_xy)[0], (*corrected_xy)[1]);
    }
    buf += ",\"rpy\":";
    append_vec(buf, core::logged_euler_deg(s.att));
    buf += s.flying ? ",\"flying\":true}\n" : ",\"flying\":false}\n";
}

/// One vehicle's estimator and, with --drag-observer, the observer fed from it as the
/// gateway feeds its own: the accelerometer, a position per accepted sweep, the estimate.
struct VehicleEstimate {
    std::string quoted_name;  // as written into its lines
    core::HostEstimator estimator;
    std::optional<core::DragVelocityObserver> drag;

    /// Feeds the observer a state; the corrected x-y velocity, once its fit is trusted.
    std::optional<std::array<double, 2>> observe(const core::EstimateState& s) {
        if (!drag) {
            return std::nullopt;
        }
        const Eigen::Vector3d rpy = core::euler_deg(s.att) * kDegToRad;  // ZYX, as it takes them
        drag->on_state(s.t_us, {s.vel_mps.x(), s.vel_mps.y(), s.vel_mps.z()},
                       {rpy.x(), rpy.y(), rpy.z()});
        const auto error = drag->estimate_error_xy();
        if (!error) {
            return std::nullopt;
        }
        return std::array<double, 2>{s.vel_mps.x() - (*error)[0], s.vel_mps.y() - (*error)[1]};
    }
};

void write_update(std::string& buf, const std::string& vehicle, const core::EstimateUpdate& u) {
    if (u.channel == core::EstimateUpdate::Channel::kHeading) {
        fmt::format_to(std::back_inserter(buf),
                       R"({{"t_us":{},"vehicle":{},"type":"update","channel":"heading",)"
                       R"("basestation":{},"innovation":{:.9g},"variance":{:.9g}}})"
                       "\n",
                       u.t_us, vehicle, u.basestation, u.innovation, u.variance);
        return;
    }
    // The simulator's update lines, and the sweep index beside them.
    fmt::format_to(std::back_inserter(buf),
                   R"({{"t_us":{},"vehicle":{},"type":"update","channel":"sweep",)"
                   R"("sensor":{},"basestation":{},"sweep":{},"innovation":{:.9g},)"
                   R"("variance":{:.9g}}})"
                   "\n",
                   u.t_us, vehicle, u.sensor, u.basestation, u.sweep, u.innovation, u.variance);
}

bool inside(const std::vector<TimeWindow>& windows, std::int64_t t_us) {
    for (const auto& w : windows) {
        if (t_us >= w.start_us && t_us < w.end_us) {
            return true;
        }
    }
    return false;
}

}  // namespace

std::optional<TimeWindow> parse_window(const std::string& text, std::string& error) {
    const auto pair = parse_pair(text);
    if (!pair) {
        error = "--drop '" + text + "': expected START:END in seconds of vehicle time";
        return std::nullopt;
    }
    const auto [start, end] = *pair;
    if (end <= start || start < 0.0) {
        error = "--drop '" + text + "': END must be after START, START >= 0";
        return std::nullopt;
    }
    return TimeWindow{to_us(start), to_us(end)};
}

std::optional<SweepNoise> parse_noise(const std::string& text, std::uint64_t seed,
                                      std::string& error) {
    const auto pair = parse_pair(text);
    if (!pair || pair->first < 0.0 || pair->first > 1000.0 || pair->second < 0.0) {
        error = "--sweep-noise '" + text +
                "': expected K:FROM, K in sigma_R (0-1000), FROM in seconds of vehicle time";
        return std::nullopt;
    }
    return SweepNoise{pair->first, to_us(pair->second), seed};
}

std::optional<core::HostEstimatorConfig::Motion> parse_motion(const std::string& text,
                                                              std::string& error) {
    using Motion = core::HostEstimatorConfig::Motion;
    if (text == "auto") {
        return Motion::kAuto;
    }
    if (text == "flying") {
        return Motion::kFlying;
    }
    if (text == "carried") {
        return Motion::kCarried;
    }
    error = "--motion '" + text + "': expected auto, flying or carried";
    return std::nullopt;
}

EstimateCounts estimate_stream(const EstimateSetup& setup, std::istream& in, std::ostream& out,
                               std::ostream& err, RunSummary& summary,
                               const std::function<void(std::uint64_t)>& on_progress) {
    EstimateCounts c;
    std::map<std::string, VehicleEstimate, std::less<>> vehicles;
    core::EstimateOutput produced;
    std::string buf;
    std::mt19937_64 rng(setup.noise ? setup.noise->seed : 1);
    std::normal_distribution<double> unit(0.0, 1.0);
    const auto vehicle_of = [&](const std::string& name) -> VehicleEstimate& {
        auto it = vehicles.find(name);
        if (it == vehicles.end()) {
            VehicleEstimate v{json_string(name), core::HostEstimator(setup.config, setup.stations),
                              std::nullopt};
            if (setup.drag) {
                v.drag.emplace(*setup.drag);
            }
            it = vehicles.emplace(name, std::move(v)).first;
        }
        return it->second;
    };
    const auto write_out = [&](VehicleEstimate& v) {
        for (const auto& s : produced.states) {
            write_state(buf, v.quoted_name, s, v.observe(s));
        }
        for (const auto& u : produced.updates) {
            write_update(buf, v.quoted_name, u);
            if (v.drag && u.channel == core::EstimateUpdate::Channel::kSweep) {
                v.drag->on_position_update(u.t_us);
            }
        }
        c.states += produced.states.size();
        c.updates += produced.updates.size();
        produced.clear();
    };
    for_each_record(
        in, err, kCommand, summary,
        [&](const InputRecord& r) {
            if (r.type == InputRecord::Type::kImu) {
                ++c.imu;
                auto& v = vehicle_of(r.vehicle);
                v.estimator.imu(r.t_us, Eigen::Vector3d(r.acc[0], r.acc[1], r.acc[2]),
                                Eigen::Vector3d(r.gyro[0], r.gyro[1], r.gyro[2]) * kDegToRad,
                                produced);
                write_out(v);
                if (v.drag) {
                    v.drag->on_accelerometer(r.t_us, r.acc);
                }
            } else if (r.type == InputRecord::Type::kSweep) {
                ++c.sweeps;
                if (inside(setup.drop, r.t_us)) {
                    ++c.dropped;
                    return;
                }
                double angle = r.value;
                if (setup.noise && r.t_us >= setup.noise->from_us &&
                    (setup.noise->station < 0 || setup.noise->station == r.basestation)) {
                    angle += setup.noise->k * setup.config.sweep_std_rad * unit(rng);
                    ++c.noised;
                }
                auto& v = vehicle_of(r.vehicle);
                v.estimator.sweep(r.t_us, r.basestation, r.sensor, r.sweep, angle, produced);
                write_out(v);
            } else {
                ++summary.ignored;
            }
            if (buf.size() >= kFlushBytes) {
                out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
                buf.clear();
            }
        },
        on_progress);
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    summary.written = c.states + c.updates;
    c.vehicles = vehicles.size();
    for (const auto& [name, v] : vehicles) {
        for (std::size_t i = 0; i < c.rejected.size(); ++i) {
            c.rejected[i] += v.estimator.rejected(static_cast<core::EstimateReject>(i));
        }
        c.restarts += v.estimator.restarts();
        c.motion.push_back({name, v.estimator.predictions(), v.estimator.carried_predictions()});
        if (v.drag) {
            if (const auto fit = v.drag->calibration()) {
                c.drag_fits.emplace_back(name, *fit);
            }
        }
    }
    return c;
}

int run_estimate(const EstimateOptions& options, std::ostream& err) {
    std::vector<TimeWindow> drop;
    std::string error;
    for (const auto& d : options.drop) {
        const auto w = parse_window(d, error);
        if (!w) {
            err << "cfguard " << kCommand << ": " << error << '\n';
            return 2;
        }
        drop.push_back(*w);
    }
    std::optional<SweepNoise> noise;
    if (!options.noise.empty()) {
        noise = parse_noise(options.noise, options.seed, error);
        if (!noise) {
            err << "cfguard " << kCommand << ": " << error << '\n';
            return 2;
        }
        noise->station = options.noise_station;
    } else if (options.noise_station >= 0) {
        err << "cfguard " << kCommand << ": --noise-station needs --sweep-noise\n";
        return 2;
    }
    const auto motion = parse_motion(options.motion, error);
    if (!motion) {
        err << "cfguard " << kCommand << ": " << error << '\n';
        return 2;
    }
    auto geometry = load_geometry(options.geometry_path);
    if (const auto* msg = std::get_if<std::string>(&geometry)) {
        err << "cfguard " << kCommand << ": " << *msg << '\n';
        return 2;
    }
    CommandIo io;
    if (!io.open(kCommand, options, err)) {
        return 1;
    }
    RunSummary summary;
    const auto progress = io.progress(kCommand, options.progress, err);
    EstimateSetup setup;
    setup.config.motion = *motion;
    setup.stations = std::get<core::HostEstimator::Stations>(geometry);
    setup.drop = std::move(drop);
    setup.noise = noise;
    if (options.drag_observer) {
        setup.drag = core::DragObserverConfig{};
    }
    const EstimateCounts c = estimate_stream(setup, io.in(), io.out(), err, summary, progress);
    if (progress) {
        err << '\n';
    }
    if (!io.finish(kCommand, options, err)) {
        return 1;
    }
    std::uint64_t bad_lines = 0;
    for (const auto n : summary.input_errors) {
        bad_lines += n;
    }
    std::string reasons;
    for (std::size_t i = 0; i < c.rejected.size(); ++i) {
        if (c.rejected[i] > 0) {
            reasons += fmt::format("{}{} {}", reasons.empty() ? "" : ", ",
                                   core::kEstimateRejectNames[i], c.rejected[i]);
        }
    }
    err << "cfguard " << kCommand << ": " << summary.lines << " lines read (" << bad_lines
        << " bad, " << summary.ignored << " of other types), " << c.imu << " imu, " << c.sweeps
        << " sweeps (" << c.dropped << " dropped by --drop, " << c.noised << " with noise added), "
        << c.vehicles << " vehicles, " << c.restarts
        << " restarts (the clock went back over 1 s or ahead over 10 s); not taken: "
        << (reasons.empty() ? "none" : reasons) << "; " << c.states << " states and " << c.updates
        << " updates written\n";
    const double period_s = static_cast<double>(setup.config.predict_period_us) * 1e-6;
    for (const auto& m : c.motion) {
        err << "cfguard " << kCommand << ": " << m.vehicle
            << fmt::format(": modelled as carried (whole accelerometer) for {:.1f} s of {:.1f} s\n",
                           static_cast<double>(m.carried) * period_s,
                           static_cast<double>(m.predictions) * period_s);
    }
    for (const auto& [name, fit] : c.drag_fits) {
        err << "cfguard " << kCommand << ": " << name
            << fmt::format(
                   ": drag fit x {:.3f} 1/s (bias {:.3f} m/s^2), y {:.3f} 1/s (bias {:.3f}), "
                   "{:.0f} samples\n",
                   fit.axes[0].drag_per_s, fit.axes[0].bias_mps2, fit.axes[1].drag_per_s,
                   fit.axes[1].bias_mps2, fit.samples);
    }
    if (options.drag_observer && c.drag_fits.size() < c.vehicles) {
        err << "cfguard " << kCommand << ": " << (c.vehicles - c.drag_fits.size())
            << " vehicles without a trusted drag fit (too little motion, or an implausible drag)\n";
    }
    return 0;
}

}  // namespace cfguard::svc
