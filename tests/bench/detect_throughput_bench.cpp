// SPDX-License-Identifier: Apache-2.0
// `cfguard detect` line throughput (target: >= 5 million lines per minute on one core, i.e.
// >= 83 333 lines/s): the same detect_stream() the binary runs, over the bundled fixture held
// in memory, so disk speed does not enter. Results: docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>

#include "detect_command.hpp"

namespace {

std::string load_fixture() {
    std::ifstream f(CFGUARD_FIXTURE, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

void BM_DetectStreamLines(benchmark::State& state) {
    const std::string text = load_fixture();
    if (text.empty()) {
        state.SkipWithError("fixture not found: " CFGUARD_FIXTURE);
        return;
    }
    std::uint64_t lines = 0;
    for (auto _ : state) {
        cfguard::core::DetectorEngine engine(cfguard::core::default_detector_config());
        std::istringstream in(text);
        std::ostringstream out;
        std::ostringstream err;
        cfguard::svc::RunSummary summary;
        cfguard::svc::detect_stream(engine, in, out, cfguard::svc::OutputFormat::kJsonl, err,
                                    summary);
        lines += summary.lines;
        benchmark::DoNotOptimize(out.str().size());
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(lines));
    state.counters["lines_per_min"] =
        benchmark::Counter(static_cast<double>(lines) * 60.0, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectStreamLines)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
