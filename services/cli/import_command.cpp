// SPDX-License-Identifier: Apache-2.0
#include "import_command.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <limits>
#include <ostream>
#include <vector>

#include "command_io.hpp"
#include "jsonl_input.hpp"

namespace cfguard::svc {

namespace {

constexpr std::string_view kCommand = "import usdlog";
// The firmware's sub-sampler scales the accelerometer's g by this (estimator_kalman.c).
constexpr double kGravityScale = 9.81;
constexpr std::size_t kFlushBytes = 1U << 16U;

/// Where an event type's sensor values sit among its variables (-1: absent).
struct SensorPlan {
    std::array<int, 3> acc{-1, -1, -1};
    std::array<int, 3> gyro{-1, -1, -1};
    // sensor, base station, sweep, angle
    std::array<int, 4> sweep{-1, -1, -1, -1};

    [[nodiscard]] bool has_acc() const { return acc[0] >= 0 && acc[1] >= 0 && acc[2] >= 0; }
    [[nodiscard]] bool has_gyro() const { return gyro[0] >= 0 && gyro[1] >= 0 && gyro[2] >= 0; }
    [[nodiscard]] bool has_sweep() const {
        return std::all_of(sweep.begin(), sweep.end(), [](int i) { return i >= 0; });
    }
};

/// The names the firmware's events give these values: the estimator's own events
/// (estimator.c: estAcceleration, estGyroscope, estSweepAngle) and the variables of the log
/// groups acc, gyro (fixedFrequency) and the older lighthouse deck event lhAngle.
SensorPlan plan_of(const core::UsdEventType& ev) {
    SensorPlan p;
    const auto find = [&](std::initializer_list<std::string_view> names) {
        for (std::size_t i = 0; i < ev.variables.size(); ++i) {
            for (const auto n : names) {
                if (ev.variables[i].name == n) {
                    return static_cast<int>(i);
                }
            }
        }
        return -1;
    };
    p.acc = {find({"acc.x"}), find({"acc.y"}), find({"acc.z"})};
    p.gyro = {find({"gyro.x"}), find({"gyro.y"}), find({"gyro.z"})};
    p.sweep = {find({"sensorId", "sensor"}), find({"baseStationId", "basestation"}),
               find({"sweepId", "sweep"}), find({"sweepAngle", "angle"})};
    return p;
}

/// Appends a number in its shortest round-trip form (std::to_chars: the import writes about
/// eight bytes of text per byte of log, so this is its cost).
template <typename T>
void append_number(std::string& buf, T v) {
    std::array<char, 32> tmp;
    const auto r = std::to_chars(tmp.data(), tmp.data() + tmp.size(), v);
    buf.append(tmp.data(), r.ptr);
}

void append_float(std::string& buf, double v) {
    if (std::isfinite(v)) {
        append_number(buf, static_cast<float>(v));
    } else {
        buf += "null";  // JSON has no NaN; the readers take null as NaN (docs/detect.md)
    }
}

/// An integer-typed value; u64 beyond the int64 range as unsigned (doubles hold them exactly
/// up to 2^53, so the largest ones are rounded: UsdRecord).
void append_integer(std::string& buf, double v) {
    constexpr double kTwo63 = 9223372036854775808.0;
    if (v >= kTwo63) {
        append_number(buf, v >= 2.0 * kTwo63 ? std::numeric_limits<std::uint64_t>::max()
                                             : static_cast<std::uint64_t>(v));
    } else {
        append_number(buf, static_cast<std::int64_t>(std::max(v, -kTwo63)));
    }
}

/// A sweep line's index: whatever type the header gave it, an integer, or null (which the
/// readers reject) when it is not one.
void append_index(std::string& buf, double v) {
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e9) {
        append_number(buf, static_cast<std::int64_t>(v));
    } else {
        buf += "null";
    }
}

/// A float-typed value printed as the float it was, a double as itself, integers exactly.
void append_value(std::string& buf, double v, const core::UsdVariable& var) {
    if (var.integral()) {
        append_integer(buf, v);
    } else if (var.type == 'd' && std::isfinite(v)) {
        append_number(buf, v);
    } else {
        append_float(buf, v);
    }
}

/// The constant text of an event's line: its type and each variable's key.
struct LineKeys {
    std::string type;                // "\"name\""
    std::vector<std::string> names;  // ",\"var\":"
};

}  // namespace

std::string vehicle_from_path(std::string_view path) {
    std::string name = std::filesystem::path(path).filename().string();
    for (char& c : name) {
        if (c <= ' ' || c >= 127) {
            c = '_';
        }
    }
    if (name.size() > kMaxNameLength) {
        name.resize(kMaxNameLength);
    }
    return name.empty() ? std::string("cf") : name;
}

ImportSummary write_usd_log(core::UsdLog& log, std::string_view vehicle, bool sensors_only,
                            std::ostream& out) {
    const auto& events = log.events();
    std::vector<SensorPlan> plans;
    std::vector<LineKeys> keys;
    for (const auto& ev : events) {
        plans.push_back(plan_of(ev));
        LineKeys k{json_string(ev.name), {}};
        for (const auto& var : ev.variables) {
            std::string key(1, ',');
            key += json_string(var.name);
            key += ':';
            k.names.push_back(std::move(key));
        }
        keys.push_back(std::move(k));
    }
    ImportSummary s;
    std::string buf;
    buf.reserve(kFlushBytes * 2);
    const std::string vehicle_key = R"(,"vehicle":)" + json_string(vehicle);
    // A gyro-only event (estGyroscope) pairs with the next acc-only one (estAcceleration): the
    // estimator logs them back to back from one IMU sample.
    std::optional<std::array<double, 3>> last_gyro;
    core::UsdRecord r;
    while (log.next(r)) {
        ++s.records;
        const core::UsdEventType& ev = events[r.event];
        const SensorPlan& plan = plans[r.event];
        const auto head = [&](std::string_view quoted_type) {
            buf += R"({"type":)";
            buf += quoted_type;
            buf += R"(,"t_us":)";
            append_number(buf, r.t_us);
            buf += vehicle_key;
        };
        if (!sensors_only) {
            head(keys[r.event].type);
            for (std::size_t i = 0; i < ev.variables.size(); ++i) {
                buf += keys[r.event].names[i];
                append_value(buf, r.values[i], ev.variables[i]);
            }
            buf += "}\n";
            ++s.event_lines;
        }
        const auto at = [&](int i) { return r.values[static_cast<std::size_t>(i)]; };
        if (plan.has_gyro()) {
            last_gyro = {at(plan.gyro[0]), at(plan.gyro[1]), at(plan.gyro[2])};
        }
        if (plan.has_acc() && last_gyro) {
            head(R"("imu")");
            buf += ",\"acc\":[";
            for (int k = 0; k < 3; ++k) {
                buf += k == 0 ? "" : ",";
                append_float(buf, at(plan.acc[static_cast<std::size_t>(k)]) * kGravityScale);
            }
            buf += "],\"gyro\":[";
            for (int k = 0; k < 3; ++k) {
                buf += k == 0 ? "" : ",";
                append_float(buf, (*last_gyro)[static_cast<std::size_t>(k)]);
            }
            buf += "]}\n";
            ++s.imu_lines;
        }
        if (plan.has_sweep()) {
            head(R"("sweep")");
            buf += R"(,"basestation":)";
            append_index(buf, at(plan.sweep[1]));
            buf += R"(,"sensor":)";
            append_index(buf, at(plan.sweep[0]));
            buf += R"(,"sweep":)";
            append_index(buf, at(plan.sweep[2]));
            buf += R"(,"angle":)";
            append_float(buf, at(plan.sweep[3]));
            buf += "}\n";
            ++s.sweep_lines;
        }
        if (buf.size() >= kFlushBytes) {
            out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
            buf.clear();
        }
    }
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    s.damage = log.damage();
    s.crc_ok = log.crc_ok();
    return s;
}

int run_import_usdlog(const ImportOptions& options, std::ostream& err) {
    const std::string vehicle =
        options.vehicle.empty() ? vehicle_from_path(options.input_path) : options.vehicle;
    if (!is_valid_name(vehicle)) {
        err << "cfguard " << kCommand << ": --vehicle '" << vehicle
            << "': must be 1 to 64 printable ASCII characters without spaces\n";
        return 2;
    }
    CommandOptions io_options;
    io_options.input_path = options.input_path;
    io_options.output_path = options.output_path;
    CommandIo io;
    if (!io.open(kCommand, io_options, err)) {
        return 1;
    }
    const std::vector<std::uint8_t> data{std::istreambuf_iterator<char>(io.in()),
                                         std::istreambuf_iterator<char>()};
    core::UsdLogError error;
    auto log = core::UsdLog::open(data, error);
    if (!log) {
        err << "cfguard " << kCommand << ": " << options.input_path << ": byte " << error.offset
            << ": " << error.what << '\n';
        return 1;
    }
    const ImportSummary s = write_usd_log(*log, vehicle, options.sensors_only, io.out());
    if (!io.finish(kCommand, io_options, err)) {
        return 1;
    }
    int rc = 0;
    if (s.damage) {
        err << "cfguard " << kCommand << ": " << options.input_path << ": byte " << s.damage->offset
            << ": " << s.damage->what << "; the records before it are written\n";
        rc = 1;
    }
    if (!s.crc_ok) {
        err << "cfguard " << kCommand << ": " << options.input_path << ": byte "
            << log->crc_offset() << ": CRC mismatch (file says "
            << fmt::format("{:08x}", log->crc_stored()) << ", the data gives "
            << fmt::format("{:08x}", log->crc_computed())
            << "): the file is damaged or truncated\n";
        rc = 1;
    }
    err << "cfguard " << kCommand << ": " << options.input_path << " (version " << log->version()
        << ", " << log->events().size() << " event types): " << s.records << " records, "
        << s.event_lines << " event lines, " << s.imu_lines << " imu lines, " << s.sweep_lines
        << " sweep lines written\n";
    return rc;
}

}  // namespace cfguard::svc
