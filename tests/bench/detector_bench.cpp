// SPDX-License-Identifier: Apache-2.0
// Per-update cost of the residual path (target: NIS + CUSUM-RLS + run test <= 50 ns), of the
// whole engine per update sample, and of a stock vehicle's host residual per angle (target
// <= 200 ns). Results: docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "cfguard/core/detector_engine.hpp"
#include "cfguard/core/host_residual.hpp"
#include "cfguard/core/nis.hpp"
#include "cfguard/core/residual_detector.hpp"

namespace {

using namespace cfguard::core;

constexpr std::size_t kSamples = 4096;  // power of two: cheap wrap-around

struct Innovations {
    std::vector<double> eps;
    std::vector<double> s;
    Innovations() {
        std::mt19937_64 rng(1);
        std::normal_distribution<double> n(0.0, 1.0);
        for (std::size_t i = 0; i < kSamples; ++i) {
            const double var = 1.2e-6 * (1.0 + 0.1 * static_cast<double>(i % 7));
            s.push_back(var);
            // Every 97th sample is an 8 sigma outlier so the alarm path runs too.
            eps.push_back(n(rng) * std::sqrt(var) * (i % 97 == 0 ? 8.0 : 1.0));
        }
    }
};

void BM_ResidualChannelUpdate(benchmark::State& state) {
    const Innovations data;
    ResidualChannelConfig cfg;
    cfg.name = "sweep";
    ResidualChannel channel(cfg, 1000000);
    const double h = cfg.threshold.slope * 0.7 + cfg.threshold.intercept;
    std::int64_t t = 0;
    std::size_t i = 0;
    for (auto _ : state) {
        const auto eta = nis(data.eps[i], data.s[i]);
        auto step = channel.update(t, eta.value_or(0.0), h);
        benchmark::DoNotOptimize(step);
        t += 2500;
        i = (i + 1) & (kSamples - 1);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ResidualChannelUpdate);

// range(0): 0, updates that name no station (a log without them); 1, each names station 0 or 1
// in turn, as the extension's sweeps do, so the sweep channel also runs one station at a time.
void BM_EngineUpdateSample(benchmark::State& state) {
    const Innovations data;
    const bool stations = state.range(0) != 0;
    DetectorEngine engine(default_detector_config());
    std::vector<DetectionEvent> out;
    std::int64_t t = 0;
    engine.process(StateSample{0, "cf1", {0.7, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
    std::size_t i = 0;
    for (auto _ : state) {
        out.clear();
        engine.process(
            UpdateSample{t, "cf1", "sweep", data.eps[i], data.s[i], std::nullopt, false,
                         stations ? std::optional<int>(static_cast<int>(i & 1)) : std::nullopt},
            out);
        benchmark::DoNotOptimize(out.data());
        t += 2500;
        i = (i + 1) & (kSamples - 1);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EngineUpdateSample)->Arg(0)->Arg(1);

// A station 3 m away, calibrated as a real one is (flight01's station 1), the vehicle moving.
BaseStation bench_station() {
    BaseStation bs = looking_at({-1.5, 2.0, 2.5}, {0.0, 0.0, 0.5});
    bs.calib[0] = {0.0, -0.0478, 0.0047, 0.0836};
    bs.calib[1] = {0.0032, 0.0497, 0.0021, 1.2354};
    return bs;
}

LoggedEstimate bench_estimate() {
    LoggedEstimate e;
    e.pos_m = {0.3, -0.2, 0.9};
    e.vel_mps = {0.8, 0.3, -0.1};
    e.att = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
    e.var_pos_m2 = {1e-5, 1.2e-5, 0.8e-5};
    return e;
}

void BM_HostSweepInnovation(benchmark::State& state) {
    const BaseStation bs = bench_station();
    LoggedEstimate e = bench_estimate();
    const Eigen::Vector3d sensor(kDeckSensorsXY[0][0], kDeckSensorsXY[0][1], 0.0);
    double angle = 0.1;
    for (auto _ : state) {
        angle = -angle;
        const auto r =
            host_sweep_innovation(bs, e, sensor, angle > 0 ? 0 : 1, angle, {0.005, 0.01});
        benchmark::DoNotOptimize(r);
    }
}
BENCHMARK(BM_HostSweepInnovation);

// One log sample of the gateway's lighthouse block with all four angles fresh: per angle,
// freshness, the prediction and the outlier filter.
void BM_HostResidualStreamPerAngle(benchmark::State& state) {
    HostResidualStream stream({bench_station(), bench_station()});
    const LoggedEstimate e = bench_estimate();
    std::vector<HostSweepUpdate> out;
    out.reserve(kLoggedAngles);
    std::int64_t t = 0;
    double d = 1e-4;
    for (auto _ : state) {
        t += 10'000;
        d = -d;
        out.clear();
        stream.on_sample(t, {0.31 + d, -0.05 + d, 0.31 - d, -0.05 - d}, e, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kLoggedAngles));
}
BENCHMARK(BM_HostResidualStreamPerAngle);

}  // namespace

BENCHMARK_MAIN();
