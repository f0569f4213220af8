// SPDX-License-Identifier: Apache-2.0
// One arbiter decision (target <= 1 us) and one unbalance EKF step (target <= 2 us); the
// gateway's per-vehicle drag observer at its telemetry rates; the arbiter's RoomMaker per state
// with a room full of vehicles.
// Results: docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/drag_observer.hpp"
#include "cfguard/core/room_maker.hpp"
#include "cfguard/core/unbalance_ekf.hpp"

namespace {

using namespace cfguard::core;

// A state sample per iteration (100 Hz), with its commanded thrust and attitude as the gateway
// publishes them (the hover-thrust window), and a fault starting or clearing every 50 samples so
// that levelouts start, time out, descend and release: the decision path, not only the
// no-change path.
void BM_ArbiterDecision(benchmark::State& state) {
    const ArbiterConfig config = [] {
        ArbiterConfig c = default_arbiter_config();
        c.actions.push_back({"hover_fault", Action::kLevelout});
        return c;
    }();
    std::vector<TimedDecision> out;
    VehicleArbiter arb(config);
    ArbiterStateSample s;
    s.flying = true;
    s.pos_m = {0.0, 0.0, 1.5};
    std::int64_t t = 0;
    std::int64_t k = 0;
    for (auto _ : state) {
        out.clear();
        s.vel_mps = {0.5 * std::sin(static_cast<double>(k) * 0.01), 0.2, 0.0};
        s.thrust = 45540.0 + 300.0 * std::sin(static_cast<double>(k) * 0.1);
        s.roll_pitch_deg = {2.0, -1.0};
        if (k % 50 == 0) {
            arb.on_fault(t, "hover_fault", (k / 50) % 2 == 0, out);
        } else {
            arb.on_state(t, s, out);
        }
        benchmark::DoNotOptimize(out.data());
        t += 10000;
        ++k;
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ArbiterDecision);

void BM_UnbalanceEkfStep(benchmark::State& state) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    std::array<double, 4> f{0.08, 0.085, 0.09, 0.075};
    double y = 0.5;
    std::int64_t k = 0;
    for (auto _ : state) {
        f[k & 3] = 0.07 + 0.02 * static_cast<double>(k % 7) / 7.0;
        y = 0.3 + 0.2 * static_cast<double>(k % 13) / 13.0;
        ekf.step(y, f);
        benchmark::DoNotOptimize(ekf.state().data());
        ++k;
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_UnbalanceEkfStep);

// The whole per-sample path of `cfguard unbalance`: decimation, high-pass, (3.13), EKF step.
void BM_UnbalanceImuSample(benchmark::State& state) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    const std::array<double, 4> pwm{40000.0, 41000.0, 39000.0, 40500.0};
    std::int64_t t = 0;
    for (auto _ : state) {
        const double phase = static_cast<double>(t) * 5e-4;
        ekf.update(t, {std::cos(phase), std::sin(phase), 9.81}, pwm);
        benchmark::DoNotOptimize(ekf.state().data());
        t += 2000;  // 500 Hz: every sample steps
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_UnbalanceImuSample);

// What the gateway's drag observer costs one vehicle per 10 ms of telemetry: 5 accelerometer
// samples (500 Hz), a state sample (100 Hz), a position update, calibrating; and the same in an
// outage with the error tracked and the plan corrected, as every 50 ms.
void BM_DragObserverTelemetry(benchmark::State& state) {
    const bool outage = state.range(0) != 0;
    DragVelocityObserver o;
    EmergencyPlan plan{};
    plan.levelout.set(Axis::kX, AxisMode::kVelocity, 0.0);
    plan.levelout.set(Axis::kY, AxisMode::kVelocity, 0.0);
    plan.descent.set(Axis::kRoll, AxisMode::kAbs, 0.0);
    plan.descent.set(Axis::kPitch, AxisMode::kAbs, 0.0);
    plan.descent.set(Axis::kZ, AxisMode::kVelocity, -0.7);
    std::int64_t t = 0;
    const auto tick = [&](bool positioned) {
        const double s = static_cast<double>(t) * 1e-6;
        for (int i = 0; i < 5; ++i) {
            o.on_accelerometer(t + i * 2000, {-0.2 * std::sin(s), -0.2 * std::cos(s), 9.81});
        }
        if (positioned) {
            o.on_position_update(t);
        }
        o.on_state(t, {std::sin(s), std::cos(s), 0.0}, {0.0, 0.0, 0.0});
        t += 10000;
    };
    for (int i = 0; i < 3000; ++i) {  // 30 s of flight: the fit is trusted
        tick(true);
    }
    if (!o.calibration()) {
        state.SkipWithError("the fit is not trusted after 30 s of flight");
        return;
    }
    int n = 0;
    for (auto _ : state) {
        tick(!outage);
        if (outage && ++n % 5 == 0) {
            if (const auto e = o.estimate_error_xy()) {
                const EmergencyPlan c = velocity_corrected(plan, *e);
                benchmark::DoNotOptimize(c.levelout.axes.data());
            }
        }
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DragObserverTelemetry)->Arg(0)->Arg(1);

// What make_room adds to the arbiter per state it hears: range(0) vehicles on a 1.5 m grid at
// 1 m, their states round-robin as 100 Hz telemetry interleaves them; with range(1) set, the
// first one descends all the while (its neighbours within 1 m held once, then every state
// checks the path again: the worst case, a falling vehicle never landing).
void BM_RoomMakerState(benchmark::State& state) {
    const auto n = static_cast<int>(state.range(0));
    const bool falling = state.range(1) != 0;
    RoomConfig config;
    config.enabled = true;
    RoomMaker room(config);
    std::vector<std::string> names;
    std::vector<std::array<double, 3>> pos;
    const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
    for (int i = 0; i < n; ++i) {
        names.push_back("cf" + std::to_string(i + 1));
        pos.push_back({1.5 * (i % side), 1.5 * (i / side), 1.0});
    }
    std::vector<RoomChange> out;
    std::int64_t t = 0;
    int k = 0;
    for (auto _ : state) {
        out.clear();
        const auto i = static_cast<std::size_t>(k);
        room.update(names[i], t, pos[i], {0.1, 0.0, 0.0}, true,
                    falling && k == 0 ? Falling::kDescent : Falling::kNo, out);
        benchmark::DoNotOptimize(out.data());
        if (++k == n) {
            k = 0;
            t += 10000;
        }
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RoomMakerState)->Args({10, 0})->Args({10, 1})->Args({100, 0})->Args({100, 1});

}  // namespace

BENCHMARK_MAIN();
