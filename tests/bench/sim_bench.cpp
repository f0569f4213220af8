// SPDX-License-Identifier: Apache-2.0
// One simulated second of a Crazyflie (1000 ticks: physics, motors, IMU, cascaded PID, and the
// telemetry and truth lines written to memory). Target: >= 100x real time on one core, i.e.
// <= 10 ms per simulated second. Results: docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <sstream>

#include "cfguard/sim/simulator.hpp"

namespace {

using namespace cfguard::gateway::sim;

Scenario circle() {
    Scenario s;
    s.trajectory.type = TrajectoryConfig::Type::kCircle;
    s.trajectory.radius_m = 1.4;
    s.trajectory.altitude_m = 1.8;
    s.trajectory.speed_mps = 1.0;
    FaultInjection unbalance;
    unbalance.type = FaultInjection::Type::kUnbalance;
    unbalance.propeller = 2;
    unbalance.mg_mm = 374.0;
    s.faults.push_back(unbalance);
    return s;
}

void BM_SimulatedSecond(benchmark::State& state) {
    Simulator sim(circle(), 1);
    std::ostringstream telemetry;
    std::ostringstream truth;
    for (auto _ : state) {
        for (int i = 0; i < 1000; ++i) {
            sim.step(&telemetry, &truth);
        }
        state.PauseTiming();
        telemetry.str("");
        truth.str("");
        state.ResumeTiming();
    }
    state.counters["x_real_time"] =
        benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulatedSecond)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
