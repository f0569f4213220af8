// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "cfguard/sim/simulator.hpp"
#include "sweep_update_line.hpp"

namespace cfguard::gateway::sim {
namespace {

std::string fly(const Scenario& s, double seconds) {
    Simulator sim(s, s.seed);
    std::ostringstream telemetry;
    std::ostringstream truth;
    sim.run(telemetry, truth, seconds);
    return telemetry.str();
}

struct NisStats {
    double mean = 0.0;
    double above_99th = 0.0;
    std::size_t n = 0;
};

NisStats sweep_nis(const std::string& telemetry, double from_s, double to_s) {
    std::istringstream in(telemetry);
    std::string line;
    double sum = 0.0;
    std::size_t above = 0;
    NisStats st;
    while (std::getline(in, line)) {
        const auto u = test::sweep_update_line(line);
        if (u && static_cast<double>(u->t_us) > from_s * 1e6 &&
            static_cast<double>(u->t_us) < to_s * 1e6) {
            const double eta = u->nis();
            sum += eta;
            above += eta > 6.63 ? 1 : 0;  // the 99th percentile of chi2(1)
            ++st.n;
        }
    }
    st.mean = sum / static_cast<double>(st.n);
    st.above_99th = static_cast<double>(above) / static_cast<double>(st.n);
    return st;
}

Scenario hover(double seconds) {
    Scenario s;
    s.duration_s = seconds;
    s.seed = 2;
    return s;
}

TEST(SimulatedEkf, NominalSweepNisIsChiSquaredOne) {
    const auto st = sweep_nis(fly(hover(30.0), 30.0), 5.0, 30.0);
    EXPECT_GT(st.n, 8000u);  // ~400 updates/s
    EXPECT_GE(st.mean, 0.7);
    EXPECT_LE(st.mean, 1.5);
    EXPECT_LE(st.above_99th, 0.03);
}

TEST(SimulatedEkf, InjectedSweepNoiseRaisesNisToOnePlusKSquared) {
    for (const double k : {4.0, 6.0}) {
        Scenario s = hover(20.0);
        FaultInjection f;
        f.type = FaultInjection::Type::kSweepNoise;
        f.sigma_multiple = k;
        f.at_s = 10.0;
        s.faults.push_back(f);
        const auto st = sweep_nis(fly(s, 20.0), 10.5, 20.0);
        EXPECT_NEAR(st.mean, 1.0 + k * k, 0.35 * (1.0 + k * k)) << "k = " << k;
    }
}

TEST(SimulatedEkf, TotalOutageStopsSweepsAndTheEstimateDrifts) {
    Scenario s;
    s.seed = 2;
    s.trajectory.type = TrajectoryConfig::Type::kCircle;
    s.trajectory.radius_m = 1.4;
    s.trajectory.altitude_m = 1.8;
    s.trajectory.speed_mps = 1.0;
    FaultInjection f;
    f.type = FaultInjection::Type::kLighthouseOutage;
    f.at_s = 10.0;
    s.faults.push_back(f);
    Simulator sim(s, 2);
    std::ostringstream telemetry;
    double error_before = 0.0;
    while (sim.t_us() < 13000000) {
        sim.step(&telemetry, nullptr);
        const double err = (sim.ekf().velocity_world() - sim.quadrotor().state().vel_mps).norm();
        if (sim.t_us() == 10000000) {
            error_before = err;
        }
    }
    const double error_after =
        (sim.ekf().velocity_world() - sim.quadrotor().state().vel_mps).norm();
    EXPECT_LT(error_before, 0.05);
    EXPECT_GT(error_after, 3.0 * error_before);
    EXPECT_EQ(sweep_nis(telemetry.str(), 10.001, 13.0).n, 0u);  // only the predict step runs
    // The position uncertainty grows without updates.
    EXPECT_GT(sim.ekf().covariance()(0, 0), 1e-3);
}

}  // namespace
}  // namespace cfguard::gateway::sim
