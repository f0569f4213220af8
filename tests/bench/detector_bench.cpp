// SPDX-License-Identifier: Apache-2.0
// Per-update cost of the residual path (target: NIS + CUSUM-RLS + run test <= 50 ns) and of
// the whole engine per update sample. Results: docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "cfguard/core/detector_engine.hpp"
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

void BM_EngineUpdateSample(benchmark::State& state) {
    const Innovations data;
    DetectorEngine engine(default_detector_config());
    std::vector<DetectionEvent> out;
    std::int64_t t = 0;
    engine.process(StateSample{0, "cf1", {0.7, 0.0, 0.0}, {0.0, 0.0, 1.0}, true}, out);
    std::size_t i = 0;
    for (auto _ : state) {
        out.clear();
        engine.process(UpdateSample{t, "cf1", "sweep", data.eps[i], data.s[i], std::nullopt}, out);
        benchmark::DoNotOptimize(out.data());
        t += 2500;
        i = (i + 1) & (kSamples - 1);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EngineUpdateSample);

}  // namespace

BENCHMARK_MAIN();
