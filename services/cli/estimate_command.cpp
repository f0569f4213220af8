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

std::int64_t to_us(double s) { return static_cast<std::int64_t>(std::llround(s * 1e6)); }

void append_vec(std::string& buf, const Eigen::Vector3d& v) {
    fmt::format_to(std::back_inserter(buf), "[{:.6g},{:.6g},{:.6g}]", v.x(), v.y(), v.z());
}

void write_state(std::string& buf, const std::string& vehicle, const core::EstimateState& s) {
    fmt::format_to(std::back_inserter(buf), R"({{"t_us":{},"vehicle":"{}","type":"state","pos":)",
                   s.t_us, vehicle);
    append_vec(buf, s.pos_m);
    buf += ",\"vel\":";
    append_vec(buf, s.vel_mps);
    buf += ",\"rpy\":";
    append_vec(buf, s.rpy_deg);
    buf += s.flying ? ",\"flying\":true}\n" : ",\"flying\":false}\n";
}

void write_update(std::string& buf, const std::string& vehicle, const core::EstimateUpdate& u) {
    if (u.channel == core::EstimateUpdate::Channel::kHeading) {
        fmt::format_to(std::back_inserter(buf),
                       R"({{"t_us":{},"vehicle":"{}","type":"update","channel":"heading",)"
                       R"("basestation":{},"innovation":{:.9g},"variance":{:.9g}}})"
                       "\n",
                       u.t_us, vehicle, u.basestation, u.innovation, u.variance);
        return;
    }
    // The simulator's update lines, and the sweep index beside them.
    fmt::format_to(std::back_inserter(buf),
                   R"({{"t_us":{},"vehicle":"{}","type":"update","channel":"sweep",)"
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
    const auto colon = text.find(':');
    const auto start = parse_seconds(text.substr(0, colon));
    const auto end =
        colon == std::string::npos ? std::nullopt : parse_seconds(text.substr(colon + 1));
    if (!start || !end) {
        error = "--drop '" + text + "': expected START:END in seconds of vehicle time";
        return std::nullopt;
    }
    if (*end <= *start || *start < 0.0) {
        error = "--drop '" + text + "': END must be after START, START >= 0";
        return std::nullopt;
    }
    return TimeWindow{to_us(*start), to_us(*end)};
}

std::optional<SweepNoise> parse_noise(const std::string& text, std::uint64_t seed,
                                      std::string& error) {
    const auto colon = text.find(':');
    const auto k = parse_seconds(text.substr(0, colon));
    const auto from =
        colon == std::string::npos ? std::nullopt : parse_seconds(text.substr(colon + 1));
    if (!k || !from || *k < 0.0 || *k > 1000.0 || *from < 0.0) {
        error = "--sweep-noise '" + text +
                "': expected K:FROM, K in sigma_R (0-1000), FROM in seconds of vehicle time";
        return std::nullopt;
    }
    return SweepNoise{*k, to_us(*from), seed};
}

EstimateCounts estimate_stream(const core::HostEstimatorConfig& config,
                               const core::HostEstimator::Stations& stations,
                               const std::vector<TimeWindow>& drop,
                               const std::optional<SweepNoise>& noise, std::istream& in,
                               std::ostream& out, std::ostream& err, RunSummary& summary,
                               const std::function<void(std::uint64_t)>& on_progress) {
    EstimateCounts c;
    std::map<std::string, core::HostEstimator, std::less<>> vehicles;
    core::EstimateOutput produced;
    std::string buf;
    std::mt19937_64 rng(noise ? noise->seed : 1);
    std::normal_distribution<double> unit(0.0, 1.0);
    const auto estimator_of = [&](const std::string& vehicle) -> core::HostEstimator& {
        auto it = vehicles.find(vehicle);
        if (it == vehicles.end()) {
            it = vehicles.emplace(vehicle, core::HostEstimator(config, stations)).first;
        }
        return it->second;
    };
    const auto write_out = [&](const std::string& vehicle) {
        for (const auto& s : produced.states) {
            write_state(buf, vehicle, s);
        }
        for (const auto& u : produced.updates) {
            write_update(buf, vehicle, u);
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
                auto& est = estimator_of(r.vehicle);
                est.imu(r.t_us, Eigen::Vector3d(r.acc[0], r.acc[1], r.acc[2]),
                        Eigen::Vector3d(r.gyro[0], r.gyro[1], r.gyro[2]) * kDegToRad, produced);
                write_out(r.vehicle);
            } else if (r.type == InputRecord::Type::kSweep) {
                ++c.sweeps;
                if (inside(drop, r.t_us)) {
                    ++c.dropped;
                    return;
                }
                double angle = r.value;
                if (noise && r.t_us >= noise->from_us) {
                    angle += noise->k * config.sweep_std_rad * unit(rng);
                    ++c.noised;
                }
                estimator_of(r.vehicle).sweep(r.t_us, r.basestation, r.sensor, r.sweep, angle,
                                              produced);
                write_out(r.vehicle);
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
    for (const auto& [name, est] : vehicles) {
        for (std::size_t i = 0; i < c.rejected.size(); ++i) {
            c.rejected[i] += est.rejected(static_cast<core::EstimateReject>(i));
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
    const EstimateCounts c = estimate_stream(
        core::HostEstimatorConfig{}, std::get<core::HostEstimator::Stations>(geometry), drop, noise,
        io.in(), io.out(), err, summary, progress);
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
        << c.vehicles << " vehicles; not taken: " << (reasons.empty() ? "none" : reasons) << "; "
        << c.states << " states and " << c.updates << " updates written\n";
    return 0;
}

}  // namespace cfguard::svc
