// SPDX-License-Identifier: Apache-2.0
#include "truth_command.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <iterator>
#include <ostream>
#include <sstream>

#include "cfguard/core/crazyflie_model.hpp"
#include "geometry_yaml.hpp"

namespace cfguard::svc {

namespace {

constexpr std::string_view kCommand = "truth";

std::vector<std::string_view> split(std::string_view line, char sep) {
    std::vector<std::string_view> out;
    std::size_t start = 0;
    while (true) {
        const auto end = line.find(sep, start);
        out.push_back(line.substr(start, end == std::string_view::npos ? end : end - start));
        if (end == std::string_view::npos) {
            return out;
        }
        start = end + 1;
    }
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
        s.remove_prefix(1);
    }
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
        s.remove_suffix(1);
    }
    return s;
}

std::optional<double> number(std::string_view s) {
    s = trim(s);
    double v = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc{} || end != s.data() + s.size()) {
        return std::nullopt;
    }
    return v;
}

struct TimeUnit {
    std::string_view name;
    double seconds;
};
constexpr std::array<TimeUnit, 4> kTimeUnits{
    {{"s", 1.0}, {"ms", 1e-3}, {"us", 1e-6}, {"ns", 1e-9}}};

void append_vec(std::string& buf, const Eigen::Vector3d& v) {
    fmt::format_to(std::back_inserter(buf), "[{:.6g},{:.6g},{:.6g}]", v.x(), v.y(), v.z());
}

}  // namespace

std::variant<std::vector<core::MocapPose>, std::string> parse_mocap_csv(const std::string& text,
                                                                        const std::string& name,
                                                                        std::string& time_unit) {
    time_unit = "s";
    std::istringstream in(text);
    std::string line;
    if (!std::getline(in, line)) {
        return name + ": empty, expected a header line (timestamp,x,y,z,q0,q1,q2,q3)";
    }
    const auto header = split(line, ',');
    const auto column = [&](std::initializer_list<std::string_view> names) -> int {
        for (std::size_t i = 0; i < header.size(); ++i) {
            for (const auto n : names) {
                if (trim(header[i]) == n) {
                    return static_cast<int>(i);
                }
            }
        }
        return -1;
    };
    // Quaternion x, y, z, w: the fixtures' q0..q3 hold x, y, z, w (their first row is the
    // vehicle turned 52.7 deg about z: q2 = 0.444, q3 = 0.896).
    const std::array<int, 8> cols{column({"timestamp", "t"}),
                                  column({"x"}),
                                  column({"y"}),
                                  column({"z"}),
                                  column({"q0", "qx"}),
                                  column({"q1", "qy"}),
                                  column({"q2", "qz"}),
                                  column({"q3", "qw"})};
    static constexpr std::array<std::string_view, 8> kNames{
        "timestamp", "x", "y", "z", "q0 (qx)", "q1 (qy)", "q2 (qz)", "q3 (qw)"};
    for (std::size_t i = 0; i < cols.size(); ++i) {
        if (cols[i] < 0) {
            return fmt::format("{}: line 1: no column {} in the header '{}'", name, kNames[i],
                               trim(line));
        }
    }
    std::vector<core::MocapPose> poses;
    std::size_t line_no = 1;
    while (std::getline(in, line)) {
        ++line_no;
        if (trim(line).empty()) {
            continue;
        }
        const auto fields = split(line, ',');
        std::array<double, 8> v{};
        for (std::size_t i = 0; i < cols.size(); ++i) {
            const auto c = static_cast<std::size_t>(cols[i]);
            const auto value = c < fields.size() ? number(fields[c]) : std::nullopt;
            if (!value) {
                return fmt::format("{}: line {}: column {} is not a number", name, line_no,
                                   kNames[i]);
            }
            v[i] = *value;
        }
        poses.push_back(
            {v[0], Eigen::Vector3d(v[1], v[2], v[3]), Eigen::Quaterniond(v[7], v[4], v[5], v[6])});
    }
    if (poses.empty()) {
        return name + ": no poses after the header";
    }
    // The fixtures write their timestamps in seconds (log19's) or microseconds (log30's): the
    // unit is the one that makes the median interval a motion-capture rate (5 Hz to 5 kHz).
    std::vector<double> intervals;
    for (std::size_t i = 1; i < poses.size(); ++i) {
        intervals.push_back(poses[i].t_s - poses[i - 1].t_s);
    }
    double unit = 1.0;
    if (!intervals.empty()) {
        std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2,
                         intervals.end());
        const double median = intervals[intervals.size() / 2];
        const auto found = std::find_if(kTimeUnits.begin(), kTimeUnits.end(), [&](const auto& u) {
            return median * u.seconds >= 2e-4 && median * u.seconds <= 0.2;
        });
        if (found == kTimeUnits.end()) {
            return fmt::format(
                "{}: the median interval between poses is {:g} timestamp units: "
                "no unit (s, ms, us, ns) makes that a motion-capture rate",
                name, median);
        }
        unit = found->seconds;
        time_unit = found->name;
    }
    for (auto& p : poses) {
        p.t_s *= unit;
    }
    return poses;
}

int run_truth(const TruthOptions& options, std::ostream& err) {
    const auto fail = [&](int code, const std::string& msg) {
        err << "cfguard " << kCommand << ": " << msg << '\n';
        return code;
    };
    auto geometry = load_geometry(options.geometry_path);
    if (const auto* msg = std::get_if<std::string>(&geometry)) {
        return fail(2, *msg);
    }
    std::ifstream mocap_file(options.mocap_path, std::ios::binary);
    if (!mocap_file) {
        return fail(2, "cannot read mocap " + options.mocap_path + ": " + std::strerror(errno));
    }
    std::ostringstream mocap_text;
    mocap_text << mocap_file.rdbuf();
    std::string time_unit;
    auto poses = parse_mocap_csv(mocap_text.str(), options.mocap_path, time_unit);
    if (const auto* msg = std::get_if<std::string>(&poses)) {
        return fail(2, *msg);
    }
    const std::size_t pose_count = std::get<std::vector<core::MocapPose>>(poses).size();
    const core::MocapTrack track(std::move(std::get<std::vector<core::MocapPose>>(poses)));
    if (track.empty()) {
        return fail(2, options.mocap_path + ": no finite pose");
    }

    CommandIo io;
    if (!io.open(kCommand, options, err)) {
        return 1;
    }
    RunSummary summary;
    std::vector<core::SweepObservation> sweeps;
    std::string vehicle;
    std::size_t other_vehicles = 0;
    for_each_record(io.in(), err, kCommand, summary, [&](const InputRecord& r) {
        if (r.type != InputRecord::Type::kSweep) {
            ++summary.ignored;
            return;
        }
        if (vehicle.empty()) {
            vehicle = r.vehicle;
        } else if (r.vehicle != vehicle) {
            ++other_vehicles;
            return;
        }
        if (std::isfinite(r.value)) {
            sweeps.push_back({r.t_us, r.basestation, r.sensor, r.sweep, r.value});
        }
    });
    if (other_vehicles > 0) {
        return fail(3, fmt::format("the sensors hold more than one vehicle ({} sweeps not of "
                                   "'{}'): truth aligns one flight with one mocap track",
                                   other_vehicles, vehicle));
    }
    if (sweeps.empty()) {
        return fail(3, "no sweep lines in the input: nothing to align the mocap with");
    }
    const auto& stations = std::get<core::HostEstimator::Stations>(geometry);
    err << fmt::format("cfguard {}: fitting the mocap clock to {} sweeps of {}...\n", kCommand,
                       sweeps.size(), vehicle);
    const auto fit = core::fit_mocap_clock(sweeps, stations, track, core::ClockFitConfig{});
    if (!fit) {
        return fail(3, "no clock offset puts a sweep on the mocap track (is it this flight's?)");
    }

    const auto [first, last] = std::minmax_element(
        sweeps.begin(), sweeps.end(), [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
    const std::string quoted = json_string(vehicle);
    std::string buf;
    for (const auto& p : track.poses()) {
        const auto t_us = static_cast<std::int64_t>(std::llround(fit->map.to_vehicle(p.t_s) * 1e6));
        if (t_us < first->t_us || t_us > last->t_us) {
            continue;
        }
        fmt::format_to(std::back_inserter(buf), R"({{"t_us":{},"vehicle":{},"type":"truth","pos":)",
                       t_us, quoted);
        append_vec(buf, p.pos_m);
        // Velocity in vehicle time: the mocap's per-second difference, over the rate.
        if (const auto v = track.velocity(p.t_s)) {
            buf += ",\"vel\":";
            append_vec(buf, *v * fit->map.rate);
        }
        buf += ",\"rpy\":";
        append_vec(buf, core::logged_euler_deg(p.att));
        buf += "}\n";
        ++summary.written;
    }
    if (options.residuals) {
        for (const auto& o : sweeps) {
            const auto p = core::predicted_angle(o, stations, track, fit->map);
            if (!p) {
                continue;
            }
            fmt::format_to(std::back_inserter(buf),
                           R"({{"t_us":{},"vehicle":{},"type":"sweep_residual","basestation":{},)"
                           R"("sensor":{},"sweep":{},"residual":{:.6g}}})"
                           "\n",
                           o.t_us, quoted, o.basestation, o.sensor, o.sweep, o.angle_rad - *p);
            ++summary.written;
        }
    }
    io.out().write(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (!io.finish(kCommand, options, err)) {
        return 1;
    }
    std::uint64_t bad_lines = 0;
    for (const auto n : summary.input_errors) {
        bad_lines += n;
    }
    err << fmt::format(
        "cfguard {}: {}: {} lines read ({} bad, {} of other types); {} mocap poses (timestamps "
        "in {}); mocap time = {:.4f} s + {:.6f} x (vehicle time - {:.3f} s) (rate error "
        "{:+.3f} %); {} sweeps, {} on the track: |angle - predicted| median {:.2f} mrad, p90 "
        "{:.2f} mrad; {} lines written\n",
        kCommand, vehicle, summary.lines, bad_lines, summary.ignored, pose_count, time_unit,
        fit->map.offset_s, fit->map.rate, fit->map.centre_s, (fit->map.rate - 1.0) * 100.0,
        sweeps.size(), fit->residuals, fit->median_abs_residual_rad * 1e3,
        fit->p90_abs_residual_rad * 1e3, summary.written);
    // A matching track leaves the LH2 angle noise and the calibration's remainder, about
    // 1 mrad (docs/real-flights.md); several mrad means the wrong track, geometry or frame.
    constexpr double kPlausibleMedianRad = 0.005;
    if (fit->median_abs_residual_rad > kPlausibleMedianRad) {
        err << fmt::format(
            "cfguard {}: warning: a median residual of {:.1f} mrad is more than a matching "
            "track leaves ({:.0f} mrad): is the mocap this flight's, in the geometry's frame?\n",
            kCommand, fit->median_abs_residual_rad * 1e3, kPlausibleMedianRad * 1e3);
    }
    return 0;
}

}  // namespace cfguard::svc
