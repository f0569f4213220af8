// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/mocap_alignment.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "cfguard/core/lighthouse_model.hpp"
#include "two_stations.hpp"

namespace cfguard::core {
namespace {

using test_support::two_stations;

/// A flight that never repeats itself (incommensurate frequencies), at vehicle time t [s].
MocapPose flown(double t) {
    const Eigen::Vector3d pos(0.5 * std::sin(0.7 * t), 0.4 * std::sin(1.3 * t + 0.5),
                              0.8 + 0.2 * std::sin(0.31 * t));
    const Eigen::Quaterniond att(
        Eigen::AngleAxisd(0.6 * std::sin(0.23 * t), Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(0.15 * std::sin(1.1 * t), Eigen::Vector3d::UnitX()));
    return {t, pos, att};
}

/// The mocap of a flight from vehicle time 5 s to 25 s: 200 Hz on its own clock,
/// t_mocap = 2.0 s + 1.012 t_vehicle, from mocap time 0 to 30 s.
MocapTrack mocap() {
    std::vector<MocapPose> poses;
    for (int i = 0; i <= 6000; ++i) {
        const double t_mocap = i * 0.005;
        MocapPose p = flown((t_mocap - 2.0) / 1.012);
        p.t_s = t_mocap;
        poses.push_back(p);
    }
    return MocapTrack(std::move(poses));
}

/// The exact sweep angles of that flight: one station's 8 angles every 8 ms, in turn.
std::vector<SweepObservation> sweeps(const HostEstimator::Stations& stations) {
    std::vector<SweepObservation> out;
    int station = 0;
    for (std::int64_t t_us = 5000000; t_us < 25000000; t_us += 8000) {
        const MocapPose p = flown(static_cast<double>(t_us) * 1e-6);
        for (int sensor = 0; sensor < 4; ++sensor) {
            const auto& xy = kDeckSensorsXY[static_cast<std::size_t>(sensor)];
            const Eigen::Vector3d point = p.pos_m + p.att * Eigen::Vector3d(xy[0], xy[1], 0.0);
            for (int sweep = 0; sweep < 2; ++sweep) {
                out.push_back(
                    {t_us, station, sensor, sweep,
                     sweep_angle(*stations[static_cast<std::size_t>(station)], point, sweep)
                         ->angle});
            }
        }
        station = 1 - station;
    }
    return out;
}

TEST(MocapTrack, InterpolatesBetweenPosesAndHasNoneAcrossAGapOrANonFiniteSample) {
    const Eigen::Quaterniond turned(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()));
    const double nan = std::nan("");
    MocapTrack track({{1.01, {1.0, 2.0, 0.0}, turned},
                      {1.00, {0.0, 0.0, 0.0}, Eigen::Quaterniond::Identity()},
                      {1.02, {nan, 0.0, 0.0}, Eigen::Quaterniond::Identity()},
                      {1.20, {5.0, 0.0, 0.0}, Eigen::Quaterniond::Identity()}});
    ASSERT_EQ(track.poses().size(), 3u);  // the NaN sample is left out, the rest sorted
    const auto mid = track.at(1.0025);
    ASSERT_TRUE(mid);
    EXPECT_NEAR(mid->pos_m.x(), 0.25, 1e-12);
    EXPECT_NEAR(mid->pos_m.y(), 0.5, 1e-12);
    EXPECT_NEAR(Eigen::AngleAxisd(mid->att).angle(), 0.25, 1e-9);
    EXPECT_FALSE(track.at(1.1));   // 1.01 to 1.20 is longer than the 50 ms max_gap
    EXPECT_FALSE(track.at(0.99));  // before the track
    EXPECT_FALSE(track.at(1.21));  // after it
    const auto v = track.velocity(1.005, 0.004);
    ASSERT_TRUE(v);
    EXPECT_NEAR(v->x(), 100.0, 1e-9);  // 1 m in 10 ms
}

TEST(MocapClock, TheOffsetAndRateAreRecoveredFromTheSweepsAlone) {
    const auto stations = two_stations();
    const auto track = mocap();
    const auto obs = sweeps(stations);
    ClockFitConfig config;
    config.coarse_samples = 200;
    const auto fit = fit_mocap_clock(obs, stations, track, config);
    ASSERT_TRUE(fit);
    // Vehicle centre 15 s (the sweeps' middle) is mocap 2.0 + 1.012 * 15 = 17.18 s.
    EXPECT_NEAR(fit->map.centre_s, 15.0, 0.01);
    EXPECT_NEAR(fit->map.offset_s, 2.0 + 1.012 * fit->map.centre_s, 1e-3);
    EXPECT_NEAR(fit->map.rate, 1.012, 1e-4);
    EXPECT_EQ(fit->residuals, obs.size());
    EXPECT_LT(fit->median_abs_residual_rad, 1e-4);
    // The map it judges wrong by 50 ms explains the angles far worse (the flight moves
    // ~0.5 m/s, ~10 mrad at 2.5 m).
    ClockMap off = fit->map;
    off.offset_s += 0.05;
    EXPECT_GT(judge_clock(obs, stations, track, off).median_abs_residual_rad,
              20.0 * fit->median_abs_residual_rad);
}

TEST(MocapClock, ATrackThatNoMapReachesIsNoFit) {
    const auto stations = two_stations();
    const auto obs = sweeps(stations);
    // A station the geometry lacks: no prediction, however the clocks are set.
    std::vector<SweepObservation> unknown = obs;
    for (auto& o : unknown) {
        o.basestation = 3;
    }
    EXPECT_FALSE(fit_mocap_clock(unknown, stations, mocap(), {}));
    EXPECT_FALSE(fit_mocap_clock({}, stations, mocap(), {}));
    EXPECT_FALSE(fit_mocap_clock(obs, stations, MocapTrack({}), {}));
}

}  // namespace
}  // namespace cfguard::core
