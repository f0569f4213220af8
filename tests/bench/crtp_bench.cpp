// SPDX-License-Identifier: Apache-2.0
// Log data decoding (target: >= 1 M packets/s) and innovation batch encoding. Results:
// docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/log.hpp"

namespace {

using namespace cfguard::gateway::crtp;

void BM_DecodeLogData(benchmark::State& state) {
    // A full state block: 6 floats (24 bytes) + block id and timestamp.
    const std::vector<LogType> layout(6, LogType::kFloat);
    const Packet p = std::get<Packet>(encode_log_data(3, 123456, layout, {1, 2, 3, 4, 5, 6}));
    for (auto _ : state) {
        auto d = decode_log_data(p, layout);
        benchmark::DoNotOptimize(d);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeLogData);

void BM_EncodeInnovationBatch(benchmark::State& state) {
    InnovationBatch b;
    for (std::uint32_t i = 0; i < kInnovationsPerPacket; ++i) {
        b.samples.push_back({WireChannel::kSweep, 1, 0, true, 1000 + i * 2, 0.7f});
    }
    for (auto _ : state) {
        auto p = encode_innovations(b);
        benchmark::DoNotOptimize(p);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EncodeInnovationBatch);

}  // namespace

BENCHMARK_MAIN();
