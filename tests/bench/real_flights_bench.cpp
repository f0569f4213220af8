// SPDX-License-Identifier: Apache-2.0
// The real-flight path's costs: `cfguard import usdlog` in MB of log per second (target >= 50)
// and `cfguard estimate` in flight seconds per second (target >= 200x real time, the EKF at
// the real 1 kHz IMU rate). On log19 of the shared real flights where they are beside the tree
// ($CFGUARD_REAL_FLIGHTS or ../shared/data/real-flights), and always on a synthetic 60 s log of
// the same make (1 kHz gyro and accelerometer events, 8 sweep angles of one of two stations
// every 8 ms, yaw errors at 30 Hz).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "estimate_command.hpp"
#include "geometry_yaml.hpp"
#include "import_command.hpp"
#include "usd_log_writer.hpp"

namespace {

using namespace cfguard;
namespace fs = std::filesystem;

constexpr double kSyntheticS = 60.0;

core::HostEstimator::Stations synthetic_stations() {
    core::HostEstimator::Stations s;
    s[0] = core::looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    s[1] = core::looking_at({2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    return s;
}

/// A 60 s hover-and-circle flight as the estimator's events log it.
std::vector<std::uint8_t> synthetic_log() {
    test::LogWriter w;
    w.type(3, "estGyroscope", {"gyro.x(f)", "gyro.y(f)", "gyro.z(f)"});
    w.type(2, "estAcceleration", {"acc.x(f)", "acc.y(f)", "acc.z(f)"});
    w.type(4, "estSweepAngle",
           {"sensorId(B)", "baseStationId(B)", "sweepId(B)", "t(f)", "sweepAngle(f)"});
    w.type(5, "estYawError", {"yawError(f)"});
    const auto stations = synthetic_stations();
    for (std::uint64_t t = 0; t < static_cast<std::uint64_t>(kSyntheticS * 1e6); t += 1000) {
        w.record(3, t);
        for (int k = 0; k < 3; ++k) {
            w.raw(0.1F * static_cast<float>(k));
        }
        w.record(2, t + 16);
        w.raw(0.0F);
        w.raw(0.0F);
        w.raw(1.0F);
        if (t % 8000 == 0) {
            const int bs = static_cast<int>(t / 8000) % 2;
            const double a = static_cast<double>(t) * 1e-6;
            const Eigen::Vector3d p(0.5 * std::cos(a), 0.5 * std::sin(a), 1.0);
            for (std::uint8_t sensor = 0; sensor < 4; ++sensor) {
                for (std::uint8_t sweep = 0; sweep < 2; ++sweep) {
                    w.record(4, t + 10U * (2U * sensor + sweep));
                    w.raw(sensor);
                    w.raw(static_cast<std::uint8_t>(bs));
                    w.raw(sweep);
                    w.raw(sweep == 0 ? -0.5235988F : 0.5235988F);
                    w.raw(static_cast<float>(
                        core::sweep_angle(*stations[static_cast<std::size_t>(bs)], p, sweep)
                            ->angle));
                }
            }
        }
        if (t % 33000 == 0) {
            w.record(5, t);
            w.raw(0.0F);
        }
    }
    return w.finish();
}

fs::path real_dir() {
    if (const char* env = std::getenv("CFGUARD_REAL_FLIGHTS"); env != nullptr && *env != 0) {
        return env;
    }
    return fs::path(CFGUARD_SOURCE_DIR) / ".." / "shared" / "data" / "real-flights";
}

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// Decodes and writes every line to memory, as `cfguard import usdlog` does to a file.
void import_bench(benchmark::State& state, const std::vector<std::uint8_t>& data) {
    std::ostringstream out;
    for (auto _ : state) {
        core::UsdLogError e;
        auto log = core::UsdLog::open(data, e);
        out.str({});
        const auto s = svc::write_usd_log(*log, "cf", false, out);
        benchmark::DoNotOptimize(s.records);
    }
    state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(data.size()));
    state.counters["out_MB"] = static_cast<double>(out.str().size()) / 1e6;
}

/// Sensor lines in, state and update lines out, in memory: `cfguard estimate`. The counter
/// x_real_time is flight seconds per wall second.
void estimate_bench(benchmark::State& state, const std::vector<std::uint8_t>& data,
                    const core::HostEstimator::Stations& stations) {
    core::UsdLogError e;
    auto log = core::UsdLog::open(data, e);
    std::ostringstream sensors;
    svc::write_usd_log(*log, "cf", true, sensors);
    const std::string text = sensors.str();
    double flight_s = 0.0;
    {
        // The flight's length from its first and last line.
        const auto first = text.find("\"t_us\":");
        const auto last = text.rfind("\"t_us\":");
        flight_s = (std::stod(text.substr(last + 7)) - std::stod(text.substr(first + 7))) / 1e6;
    }
    svc::EstimateSetup setup;
    setup.stations = stations;
    for (auto _ : state) {
        std::istringstream in(text);
        std::ostringstream out;
        std::ostringstream err;
        svc::RunSummary summary;
        const auto c = svc::estimate_stream(setup, in, out, err, summary);
        benchmark::DoNotOptimize(c.states);
    }
    state.counters["x_real_time"] = benchmark::Counter(
        flight_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    const auto synthetic = synthetic_log();
    const auto stations = synthetic_stations();
    benchmark::RegisterBenchmark("BM_ImportSynthetic60s", [&](benchmark::State& s) {
        import_bench(s, synthetic);
    })->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("BM_EstimateSynthetic60s", [&](benchmark::State& s) {
        estimate_bench(s, synthetic, stations);
    })->Unit(benchmark::kMillisecond);
    const fs::path log19 = real_dir() / "fw-kalman-core" / "log19";
    std::vector<std::uint8_t> real;
    core::HostEstimator::Stations real_stations;
    if (fs::exists(log19)) {
        real = read_bytes(log19);
        const auto g =
            svc::load_geometry((real_dir() / "fw-kalman-core" / "geometry.yaml").string());
        if (const auto* st = std::get_if<core::HostEstimator::Stations>(&g)) {
            real_stations = *st;
            benchmark::RegisterBenchmark("BM_ImportLog19", [&](benchmark::State& s) {
                import_bench(s, real);
            })->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark("BM_EstimateLog19", [&](benchmark::State& s) {
                estimate_bench(s, real, real_stations);
            })->Unit(benchmark::kMillisecond);
        }
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
