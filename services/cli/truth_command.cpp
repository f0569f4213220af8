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

/// The fixtures write their timestamps in seconds (log19's), milliseconds (the positioning
/// data set's) or microseconds (log30's): the unit is the one that makes the median interval
/// a motion-capture rate (5 Hz to 5 kHz).
std::optional<std::string> to_seconds(std::vector<core::MocapPose>& poses, const std::string& name,
                                      std::string& time_unit) {
    std::vector<double> intervals;
    for (std::size_t i = 1; i < poses.size(); ++i) {
        if (std::isfinite(poses[i].t_s) && std::isfinite(poses[i - 1].t_s)) {
            intervals.push_back(poses[i].t_s - poses[i - 1].t_s);
        }
    }
    double unit = 1.0;
    time_unit = "s";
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
    return std::nullopt;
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
    if (auto error = to_seconds(poses, name, time_unit)) {
        return *error;
    }
    return poses;
}

std::variant<std::vector<core::MocapPose>, std::string> parse_mocap_npy(const std::string& bytes,
                                                                        const std::string& name,
                                                                        std::string& time_unit) {
    // The format: magic, version, header length (uint16 in 1.0, uint32 in 2.0 and 3.0), a
    // Python dict literal naming dtype, order and shape, then the data.
    constexpr std::string_view kMagic{"\x93NUMPY", 6};
    if (bytes.size() < 10 || std::string_view(bytes).substr(0, 6) != kMagic) {
        return name + ": byte 0: not a NumPy .npy file (no \\x93NUMPY magic)";
    }
    const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(bytes[i]); };
    const unsigned major = byte(6);
    std::size_t header_len = 0;
    std::size_t header_start = 0;
    if (major == 1) {
        header_len = byte(8) | (byte(9) << 8U);
        header_start = 10;
    } else if ((major == 2 || major == 3) && bytes.size() >= 12) {
        header_len = byte(8) | (byte(9) << 8U) | (byte(10) << 16U) |
                     (static_cast<std::size_t>(byte(11)) << 24U);
        header_start = 12;
    } else {
        return fmt::format("{}: byte 6: .npy version {}.{} is not one this reads (1, 2, 3)", name,
                           major, byte(7));
    }
    if (header_start + header_len > bytes.size()) {
        return fmt::format(
            "{}: byte 8: a header of {} bytes runs past the end of the file ({} "
            "bytes)",
            name, header_len, bytes.size());
    }
    const std::string_view header(bytes.data() + header_start, header_len);
    const auto value_of = [&](std::string_view key) -> std::string_view {
        const auto k = header.find(key);
        if (k == std::string_view::npos) {
            return {};
        }
        auto v = header.substr(k + key.size());
        const auto colon = v.find(':');
        return colon == std::string_view::npos ? std::string_view{} : trim(v.substr(colon + 1));
    };
    const auto descr = value_of("'descr'");
    std::size_t item = 0;
    if (descr.starts_with("'<f8'")) {
        item = 8;
    } else if (descr.starts_with("'<f4'")) {
        item = 4;
    } else {
        return fmt::format("{}: byte {}: dtype {} is not little-endian float64 or float32", name,
                           header_start, descr.substr(0, descr.find(',')));
    }
    const bool fortran = value_of("'fortran_order'").starts_with("True");
    const auto shape = value_of("'shape'");
    std::size_t rows = 0;
    std::size_t cols = 0;
    {
        const auto open = shape.find('(');
        const auto close = shape.find(')');
        const auto inner = open == 0 && close != std::string_view::npos ? shape.substr(1, close - 1)
                                                                        : std::string_view{};
        const auto dims = split(inner, ',');
        const auto dim = [](std::string_view d) -> std::optional<std::size_t> {
            d = trim(d);
            std::size_t n = 0;
            const auto [end, ec] = std::from_chars(d.data(), d.data() + d.size(), n);
            return ec == std::errc{} && end == d.data() + d.size() ? std::optional(n)
                                                                   : std::nullopt;
        };
        const auto r = dims.size() >= 2 ? dim(dims[0]) : std::nullopt;
        const auto c = dims.size() >= 2 ? dim(dims[1]) : std::nullopt;
        if (!r || !c || (dims.size() == 3 && !trim(dims[2]).empty()) || dims.size() > 3) {
            return fmt::format(
                "{}: byte {}: shape {} is not two dimensions", name, header_start,
                close == std::string_view::npos ? shape : shape.substr(0, close + 1));
        }
        rows = *r;
        cols = *c;
    }
    if (cols != 4) {
        return fmt::format("{}: byte {}: shape ({}, {}): expected (N, 4) of t, x, y, z", name,
                           header_start, rows, cols);
    }
    const std::size_t data_start = header_start + header_len;
    const std::size_t need = rows * cols * item;
    if (bytes.size() - data_start < need) {
        return fmt::format("{}: byte {}: {} rows of {} need {} bytes of data, the file has {}",
                           name, data_start, rows, cols, need, bytes.size() - data_start);
    }
    const auto at = [&](std::size_t row, std::size_t col) {
        const std::size_t index = fortran ? col * rows + row : row * cols + col;
        const char* p = bytes.data() + data_start + index * item;
        if (item == 8) {
            double v = 0.0;
            std::memcpy(&v, p, sizeof v);
            return v;
        }
        float v = 0.0F;
        std::memcpy(&v, p, sizeof v);
        return static_cast<double>(v);
    };
    std::vector<core::MocapPose> poses;
    poses.reserve(rows);
    for (std::size_t i = 0; i < rows; ++i) {
        poses.push_back({at(i, 0), Eigen::Vector3d(at(i, 1), at(i, 2), at(i, 3)),
                         Eigen::Quaterniond::Identity()});
    }
    if (poses.empty()) {
        return name + ": no rows";
    }
    if (auto error = to_seconds(poses, name, time_unit)) {
        return *error;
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
    // A .npy holds positions only, in the mocap's own frame: its frame is fitted too.
    const bool positions_only = mocap_text.view().starts_with("\x93NUMPY");
    auto poses = positions_only ? parse_mocap_npy(mocap_text.str(), options.mocap_path, time_unit)
                                : parse_mocap_csv(mocap_text.str(), options.mocap_path, time_unit);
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
    err << fmt::format("cfguard {}: fitting the mocap {} to {} sweeps of {}...\n", kCommand,
                       positions_only ? "clock and frame" : "clock", sweeps.size(), vehicle);
    // One clock map and frame for both kinds: a CSV in the Lighthouse frame keeps the identity.
    core::ClockMap map;
    core::RigidMap frame;
    std::size_t on_track = 0;
    double median_rad = 0.0;
    double p90_rad = 0.0;
    std::string fitted;  // what was fitted beyond the clock
    std::size_t compared = sweeps.size();
    std::string_view compared_name = "sweeps";
    if (positions_only) {
        const auto result = core::fit_mocap_frame(sweeps, stations, track, core::ClockFitConfig{});
        if (const auto* why = std::get_if<std::string>(&result)) {
            return fail(3, "cannot fit the mocap's frame: " + *why);
        }
        const auto* fit = &std::get<core::FrameFit>(result);
        map = fit->map;
        frame = fit->frame;
        compared = core::centre_sweeps(sweeps).size();
        compared_name = "centre sweeps (the four photodiodes' mean)";
        on_track = fit->residuals;
        median_rad = fit->median_abs_residual_rad;
        p90_rad = fit->p90_abs_residual_rad;
        const Eigen::Vector3d ypr = frame.rotation.eulerAngles(2, 1, 0) * (180.0 / M_PI);
        fitted = fmt::format(
            "; frame: yaw {:.3f} pitch {:.3f} roll {:.3f} deg (z-y-x), then [{:.4f}, {:.4f}, "
            "{:.4f}] m, from {} triangulated positions",
            ypr.x(), ypr.y(), ypr.z(), frame.translation.x(), frame.translation.y(),
            frame.translation.z(), fit->fixes);
    } else {
        const auto fit = core::fit_mocap_clock(sweeps, stations, track, core::ClockFitConfig{});
        if (!fit) {
            return fail(3,
                        "no clock offset puts a sweep on the mocap track (is it this flight's?)");
        }
        map = fit->map;
        on_track = fit->residuals;
        median_rad = fit->median_abs_residual_rad;
        p90_rad = fit->p90_abs_residual_rad;
    }

    const auto [first, last] = std::minmax_element(
        sweeps.begin(), sweeps.end(), [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
    const std::string quoted = json_string(vehicle);
    std::string buf;
    for (const auto& p : track.poses()) {
        const auto t_us = static_cast<std::int64_t>(std::llround(map.to_vehicle(p.t_s) * 1e6));
        if (t_us < first->t_us || t_us > last->t_us) {
            continue;
        }
        fmt::format_to(std::back_inserter(buf), R"({{"t_us":{},"vehicle":{},"type":"truth","pos":)",
                       t_us, quoted);
        append_vec(buf, frame.apply(p.pos_m));
        // Velocity in vehicle time: the mocap's per-second difference, over the rate.
        if (const auto v = track.velocity(p.t_s)) {
            buf += ",\"vel\":";
            append_vec(buf, frame.rotation * *v * map.rate);
        }
        if (!positions_only) {
            buf += ",\"rpy\":";
            append_vec(buf, core::logged_euler_deg(p.att));
        }
        buf += "}\n";
        ++summary.written;
    }
    // One sweep_residual line; `which` names the photodiode, or the centre of a .npy's fit.
    const auto residual = [&](std::int64_t t_us, int basestation, const std::string& which,
                              int sweep, double r) {
        fmt::format_to(std::back_inserter(buf),
                       R"({{"t_us":{},"vehicle":{},"type":"sweep_residual","basestation":{},)"
                       R"({},"sweep":{},"residual":{:.6g}}})"
                       "\n",
                       t_us, quoted, basestation, which, sweep, r);
        ++summary.written;
    };
    if (options.residuals && positions_only) {
        for (const auto& o : core::centre_sweeps(sweeps)) {
            if (const auto p = core::predicted_centre_angle(o, stations, track, map, frame)) {
                residual(o.t_us, o.basestation, "\"centre\":true", o.sweep, o.angle_rad - *p);
            }
        }
    } else if (options.residuals) {
        for (const auto& o : sweeps) {
            if (const auto p = core::predicted_angle(o, stations, track, map)) {
                residual(o.t_us, o.basestation, "\"sensor\":" + std::to_string(o.sensor), o.sweep,
                         o.angle_rad - *p);
            }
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
        "{:+.3f} %){}; {} {}, {} on the track: |angle - predicted| median {:.2f} mrad, p90 "
        "{:.2f} mrad; {} lines written\n",
        kCommand, vehicle, summary.lines, bad_lines, summary.ignored, pose_count, time_unit,
        map.offset_s, map.rate, map.centre_s, (map.rate - 1.0) * 100.0, fitted, compared,
        compared_name, on_track, median_rad * 1e3, p90_rad * 1e3, summary.written);
    // A matching track leaves the LH2 angle noise and the calibration's remainder, about
    // 1 mrad (docs/real-flights.md); several mrad means the wrong track, geometry or frame.
    constexpr double kPlausibleMedianRad = 0.005;
    if (median_rad > kPlausibleMedianRad) {
        err << fmt::format(
            "cfguard {}: warning: a median residual of {:.1f} mrad is more than a matching "
            "track leaves ({:.0f} mrad): is the mocap this flight's, in the geometry's frame?\n",
            kCommand, median_rad * 1e3, kPlausibleMedianRad * 1e3);
    }
    return 0;
}

}  // namespace cfguard::svc
