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

TEST(FitRigid, RecoversAKnownRotationAndTranslation) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
    const Eigen::Vector3d t(1.0, -2.0, 0.5);
    std::vector<Eigen::Vector3d> from;
    std::vector<Eigen::Vector3d> to;
    for (int i = 0; i < 20; ++i) {
        from.emplace_back(std::sin(i), std::cos(1.7 * i), 0.1 * i);
        to.push_back(r * from.back() + t);
    }
    const auto fit = fit_rigid(from, to);
    ASSERT_TRUE(fit);
    EXPECT_LT((fit->rotation - r).norm(), 1e-9);
    EXPECT_LT((fit->translation - t).norm(), 1e-9);
}

TEST(FitRigid, AMirroredCloudGetsARotationNotAMirror) {
    // Points mirrored in the plane z = 0 have no rotation onto them: the best one still is one.
    std::vector<Eigen::Vector3d> from{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
    std::vector<Eigen::Vector3d> to;
    for (const auto& p : from) {
        to.emplace_back(p.x(), p.y(), -p.z());
    }
    const auto fit = fit_rigid(from, to);
    ASSERT_TRUE(fit);
    EXPECT_NEAR(fit->rotation.determinant(), 1.0, 1e-12);
    EXPECT_LT((fit->rotation * fit->rotation.transpose() - Eigen::Matrix3d::Identity()).norm(),
              1e-12);
}

TEST(FitRigid, TooFewPointsUnequalSpansOrOneLineAreNoFit) {
    const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {1, 0, 0}};
    EXPECT_FALSE(fit_rigid(two, two));
    const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 1, 0}, {2, 2, 0}, {3, 3, 0}};
    EXPECT_FALSE(fit_rigid(line, line));  // turning about the line changes nothing
    const std::vector<Eigen::Vector3d> three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    EXPECT_FALSE(fit_rigid(three, line));
}

TEST(CentreSweeps, FourPhotodiodesWithinAFrameAreTheirMeanAndAFrameShortOfOneIsLeftOut) {
    std::vector<SweepObservation> obs{
        // Station 1, sweep 0: all four within 2 ms; the mean of 0.1 .. 0.4 is 0.25.
        {1000, 1, 0, 0, 0.1},
        {1100, 1, 1, 0, 0.2},
        {1200, 1, 2, 0, 0.3},
        {1300, 1, 3, 0, 0.4},
        // Station 1, sweep 1, in between: its own frame, three photodiodes only.
        {1050, 1, 0, 1, 0.5},
        {1150, 1, 1, 1, 0.5},
        {1250, 1, 2, 1, 0.5},
        // Station 0, sweep 0: four, but the last 3 ms after the first: two frames, neither whole.
        {5000, 0, 0, 0, 0.1},
        {5100, 0, 1, 0, 0.1},
        {5200, 0, 2, 0, 0.1},
        {8000, 0, 3, 0, 0.1},
    };
    const auto c = centre_sweeps(obs);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0].basestation, 1);
    EXPECT_EQ(c[0].sweep, 0);
    EXPECT_EQ(c[0].t_us, 1150);
    EXPECT_NEAR(c[0].angle_rad, 0.25, 1e-12);
}

TEST(TriangulateCentres, TheTwoStationsAnglesOfAPointGiveThePointBack) {
    const auto stations = two_stations();
    const Eigen::Vector3d point(0.3, -0.2, 0.9);
    std::vector<CentreSweep> c;
    for (int bs = 0; bs < 2; ++bs) {
        for (int sweep = 0; sweep < 2; ++sweep) {
            c.push_back(
                {1000 + 100 * (2 * bs + sweep), bs, sweep,
                 sweep_angle(*stations[static_cast<std::size_t>(bs)], point, sweep)->angle});
        }
    }
    const auto fixes = triangulate_centres(c, stations);
    ASSERT_EQ(fixes.size(), 1u);
    EXPECT_LT((fixes[0].pos_m - point).norm(), 1e-5);  // the calibration inverted iteratively
    EXPECT_NEAR(fixes[0].t_s, 0.5 * (1050 + 1250) * 1e-6, 1e-12);
    // One station alone fixes nothing.
    c.resize(2);
    EXPECT_TRUE(triangulate_centres(c, stations).empty());
}

/// The mocap of the same flight in a frame of its own: p_mocap = R0^T (p - T0), no attitude.
const Eigen::Matrix3d kFrameRotation = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                                        Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitY()))
                                           .toRotationMatrix();
const Eigen::Vector3d kFrameTranslation(1.2, -0.4, 0.05);
MocapTrack mocap_own_frame(double scale = 1.0) {
    std::vector<MocapPose> poses;
    const MocapTrack lighthouse_frame = mocap();
    for (const auto& p : lighthouse_frame.poses()) {
        const Eigen::Vector3d centre(0.0, 0.0, 0.8);
        const Eigen::Vector3d lh = centre + scale * (p.pos_m - centre);
        poses.push_back({p.t_s, kFrameRotation.transpose() * (lh - kFrameTranslation),
                         Eigen::Quaterniond::Identity()});
    }
    return MocapTrack(std::move(poses));
}

TEST(MocapFrame, TheClockAndFrameAreRecoveredFromTheAnglesAlone) {
    const auto stations = two_stations();
    ClockFitConfig config;
    config.coarse_samples = 200;
    const auto result = fit_mocap_frame(sweeps(stations), stations, mocap_own_frame(), config);
    ASSERT_TRUE(std::holds_alternative<FrameFit>(result)) << std::get<std::string>(result);
    const auto& fit = std::get<FrameFit>(result);
    EXPECT_NEAR(fit.map.offset_s, 2.0 + 1.012 * fit.map.centre_s, 1e-3);
    EXPECT_NEAR(fit.map.rate, 1.012, 1e-4);
    EXPECT_LT(Eigen::AngleAxisd(fit.frame.rotation * kFrameRotation.transpose()).angle(), 1e-3);
    EXPECT_LT((fit.frame.translation - kFrameTranslation).norm(), 2e-3);
    EXPECT_LT(fit.median_abs_residual_rad, 1e-4);
    EXPECT_GT(fit.fixes, 1000u);
}

TEST(MocapFrame, AFlightThatHardlyMovesIsNoFitAndSaysWhy) {
    // The same flight shrunk to 2 % of its size: a few cm, which leaves a rotation free.
    const auto stations = two_stations();
    const auto track = mocap_own_frame(0.02);
    // Angles of the shrunk flight's centre, seen from the same stations.
    std::vector<SweepObservation> obs;
    for (const auto& o : sweeps(stations)) {
        const auto pose = track.at(2.0 + 1.012 * static_cast<double>(o.t_us) * 1e-6);
        ASSERT_TRUE(pose);
        const Eigen::Vector3d lh = kFrameRotation * pose->pos_m + kFrameTranslation;
        obs.push_back(
            {o.t_us, o.basestation, o.sensor, o.sweep,
             sweep_angle(*stations[static_cast<std::size_t>(o.basestation)], lh, o.sweep)->angle});
    }
    const auto result = fit_mocap_frame(obs, stations, track, {});
    ASSERT_TRUE(std::holds_alternative<std::string>(result));
    EXPECT_NE(std::get<std::string>(result).find("rotation of the frame stays free"),
              std::string::npos)
        << std::get<std::string>(result);
    EXPECT_TRUE(std::holds_alternative<std::string>(fit_mocap_frame({}, stations, track, {})));
}

}  // namespace
}  // namespace cfguard::core
