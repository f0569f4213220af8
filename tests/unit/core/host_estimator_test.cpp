// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/host_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "two_stations.hpp"

namespace cfguard::core {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using test_support::two_stations;

/// A vehicle at rest at `pos` with heading `yaw`: what its IMU reads and its sensors see.
struct Truth {
    Eigen::Vector3d pos;
    double yaw_rad;
    [[nodiscard]] Eigen::Quaterniond att() const {
        return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
    }
};

/// Feeds `seconds` of a resting vehicle: IMU at 1 kHz, each station's 8 exact angles in turn
/// every 8 ms (both stations every 16 ms). Returns the last state.
EstimateState hover(HostEstimator& est, const HostEstimator::Stations& stations, const Truth& truth,
                    std::int64_t& t_us, double seconds, EstimateOutput* all = nullptr,
                    bool sweeps = true) {
    EstimateOutput out;
    EstimateState last;
    const auto keep = [&] {
        if (!out.states.empty()) {
            last = out.states.back();
        }
        if (all != nullptr) {
            all->states.insert(all->states.end(), out.states.begin(), out.states.end());
            all->updates.insert(all->updates.end(), out.updates.begin(), out.updates.end());
        }
        out.clear();
    };
    const auto end = t_us + static_cast<std::int64_t>(seconds * 1e6);
    int station = 0;
    for (; t_us < end; t_us += 1000) {
        est.imu(t_us, {0.0, 0.0, kGravityMps2}, Eigen::Vector3d::Zero(), out);
        keep();
        if (sweeps && t_us % 8000 == 0) {
            const BaseStation& bs = *stations[static_cast<std::size_t>(station)];
            for (int sensor = 0; sensor < 4; ++sensor) {
                const auto& xy = kDeckSensorsXY[static_cast<std::size_t>(sensor)];
                const Eigen::Vector3d p =
                    truth.pos + truth.att() * Eigen::Vector3d(xy[0], xy[1], 0);
                for (int sweep = 0; sweep < 2; ++sweep) {
                    est.sweep(t_us + 10 * (2 * sensor + sweep), station, sensor, sweep,
                              sweep_angle(bs, p, sweep)->angle, out);
                    keep();
                }
            }
            station = 1 - station;
        }
    }
    return last;
}

double yaw_of(const Eigen::Quaterniond& att) { return euler_deg(att).z() * kDeg; }

TEST(HostEstimator, ConvergesOnTheTruePositionFromExactSweeps) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    std::int64_t t = 1000000;
    const Truth truth{{0.4, 0.3, 0.8}, 0.0};
    const EstimateState s = hover(est, stations, truth, t, 3.0);
    EXPECT_LT((s.pos_m - truth.pos).norm(), 0.002);
    EXPECT_LT(s.vel_mps.norm(), 0.01);
}

TEST(HostEstimator, TheBeamsYawErrorTurnsTheEstimateToTheTrueHeading) {
    // The firmware starts at yaw 0; the vehicle points 40 deg left. Position-only sweep updates
    // cannot see yaw, the beams' yaw error can (reference §10.3).
    const auto stations = two_stations();
    const Truth truth{{0.4, 0.3, 0.8}, 40.0 * kDeg};
    HostEstimator with({}, stations);
    std::int64_t t = 0;
    EXPECT_NEAR(yaw_of(hover(with, stations, truth, t, 3.0).att), 40.0 * kDeg, 0.5 * kDeg);

    HostEstimatorConfig no_yaw;
    no_yaw.yaw_error = false;
    HostEstimator without(no_yaw, stations);
    t = 0;
    EXPECT_NEAR(yaw_of(hover(without, stations, truth, t, 3.0).att), 0.0, 0.5 * kDeg);
}

TEST(HostEstimator, HeadingUpdatesComeOncePerCompleteStationAndSayTheirInnovation) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    std::int64_t t = 0;
    EstimateOutput all;
    hover(est, stations, {{0.4, 0.3, 0.8}, 20.0 * kDeg}, t, 1.0, &all);
    int heading = 0;
    int sweep = 0;
    std::optional<double> first;
    for (const auto& u : all.updates) {
        if (u.channel == EstimateUpdate::Channel::kHeading) {
            first = first.value_or(u.innovation);
            ++heading;
        } else {
            ++sweep;
        }
    }
    // A station every 8 ms for 1 s: 125 groups of 8 angles (the outlier filter may hold back a
    // few sweeps while the estimate converges).
    EXPECT_EQ(heading, 125);
    EXPECT_GT(sweep, 900);
    ASSERT_TRUE(first);
    // The first yaw error is the whole heading, measured up to the sensors' 1.5 cm baseline
    // and the position error at that instant.
    EXPECT_NEAR(*first, 20.0 * kDeg, 2.0 * kDeg);
}

TEST(HostEstimator, PredictsEveryTenMillisecondsOfVehicleTime) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    std::int64_t t = 5000000;
    EstimateOutput all;
    hover(est, stations, {{0, 0, 0}, 0}, t, 2.0, &all, false);
    // 2 s at 1 kHz: predictions at +10, +20 ... +1990 ms of the first sample (the one at
    // +2000 ms falls due with the next input).
    ASSERT_EQ(all.states.size(), 199u);
    EXPECT_EQ(all.states.front().t_us, 5010000);
    EXPECT_EQ(all.states[1].t_us - all.states[0].t_us, 10000);
}

TEST(HostEstimator, APredictionWithoutNewImuSamplesUsesTheLastMean) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    EstimateOutput out;
    est.imu(0, {0.0, 0.0, kGravityMps2 + 1.0}, Eigen::Vector3d::Zero(), out);
    // Nothing for 50 ms, then one sample: five predictions on the same mean (1 m/s^2 up).
    est.imu(50000, {0.0, 0.0, kGravityMps2 + 1.0}, Eigen::Vector3d::Zero(), out);
    ASSERT_EQ(out.states.size(), 5u);
    EXPECT_NEAR(out.states.back().vel_mps.z(), 0.05, 1e-9);
}

TEST(HostEstimator, FlyingFollowsTheHeightWithPositionsAndHoldsWithoutThem) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    std::int64_t t = 0;
    EXPECT_FALSE(hover(est, stations, {{0.2, 0.1, 0.0}, 0.0}, t, 2.0).flying);
    EXPECT_TRUE(hover(est, stations, {{0.2, 0.1, 1.0}, 0.0}, t, 1.0).flying);
    // An outage in flight: no sweeps, the estimate drifts, the flag holds.
    EXPECT_TRUE(hover(est, stations, {{0.2, 0.1, 0.0}, 0.0}, t, 1.0, nullptr, false).flying);
    // Positions again, on the ground: landed.
    EXPECT_FALSE(hover(est, stations, {{0.2, 0.1, 0.0}, 0.0}, t, 1.0).flying);
}

/// Feeds `seconds` of IMU alone (1 kHz) reading `acc` [body, m/s^2] on a level vehicle with
/// yaw 0; returns the last state.
EstimateState push(HostEstimator& est, const Eigen::Vector3d& acc, std::int64_t& t_us,
                   double seconds) {
    EstimateOutput out;
    EstimateState last;
    const auto end = t_us + static_cast<std::int64_t>(seconds * 1e6);
    for (; t_us < end; t_us += 1000) {
        est.imu(t_us, acc, Eigen::Vector3d::Zero(), out);
        if (!out.states.empty()) {
            last = out.states.back();
        }
        out.clear();
    }
    return last;
}

TEST(HostEstimator, CarriedTakesTheWholeAccelerometerAndFlyingTheThrustAxisOnly) {
    // 1 s of 2 m/s^2 along body x on a level vehicle without positions: carried, the
    // velocity integrates it to 2 m/s; flying, thrust cannot push sideways and it stays still.
    const auto stations = two_stations();
    for (const auto motion :
         {HostEstimatorConfig::Motion::kCarried, HostEstimatorConfig::Motion::kFlying}) {
        HostEstimatorConfig c;
        c.motion = motion;
        HostEstimator est(c, stations);
        std::int64_t t = 1000000;
        hover(est, stations, {{0.0, 0.0, 0.8}, 0.0}, t, 3.0);
        const EstimateState s = push(est, {2.0, 0.0, kGravityMps2}, t, 1.0);
        const bool carried = motion == HostEstimatorConfig::Motion::kCarried;
        EXPECT_NEAR(s.vel_mps.x(), carried ? 2.0 : 0.0, 0.05) << carried;
        EXPECT_EQ(est.carried_predictions(), carried ? est.predictions() : 0U);
    }
}

TEST(HostEstimator, AutoCallsALowPassedLateralForceOverOneMetrePerSecondSquaredCarried) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);  // kAuto, carried above 1.0, flying below 0.5, tau 0.5 s
    std::int64_t t = 1000000;
    hover(est, stations, {{0.0, 0.0, 0.8}, 0.0}, t, 3.0);
    // 0.8 m/s^2, a fast flight's rotor drag: flying however long it lasts.
    push(est, {0.8, 0.0, kGravityMps2}, t, 3.0);
    EXPECT_EQ(est.carried_predictions(), 0U);
    // 2 m/s^2 from 0.8: the low pass 2 - 1.2 exp(-t / 0.5 s) passes 1.0 at
    // t = 0.5 ln(1.2) = 0.091 s; 100 predictions in the second, 91 of them carried.
    push(est, {2.0, 0.0, kGravityMps2}, t, 1.0);
    EXPECT_NEAR(static_cast<double>(est.carried_predictions()), 91.0, 2.0);
    // Back to 0 from 2 - 1.2 exp(-2) = 1.84: 1.84 exp(-t / 0.5 s) falls below 0.5 (not 1.0)
    // at t = 0.5 ln(1.84 / 0.5) = 0.65 s.
    const auto before = est.carried_predictions();
    push(est, {0.0, 0.0, kGravityMps2}, t, 2.0);
    EXPECT_NEAR(static_cast<double>(est.carried_predictions() - before), 65.0, 2.0);
}

TEST(HostEstimator, BadInputIsCountedByReasonAndChangesNothing) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    EstimateOutput out;
    est.imu(1000000, {0.0, 0.0, kGravityMps2}, Eigen::Vector3d::Zero(), out);
    const Eigen::Vector3d before = est.ekf().position();
    est.imu(1001000, {std::nan(""), 0.0, 0.0}, Eigen::Vector3d::Zero(), out);
    est.sweep(1001000, 0, 0, 0, std::nan(""), out);
    est.sweep(1001000, 5, 0, 0, 0.1, out);  // no geometry for station 5
    est.sweep(1001000, 0, 4, 0, 0.1, out);  // sensor 4
    est.sweep(1001000, 0, 0, 2, 0.1, out);  // sweep 2
    EXPECT_EQ(est.rejected(EstimateReject::kNonFinite), 2u);
    EXPECT_EQ(est.rejected(EstimateReject::kUnknownStation), 1u);
    EXPECT_EQ(est.rejected(EstimateReject::kBadIndex), 2u);
    EXPECT_TRUE(out.updates.empty());
    EXPECT_EQ(est.ekf().position(), before);
    EXPECT_EQ(est.restarts(), 0u);
}

TEST(HostEstimator, AClockThatRestartsOrJumpsFarAheadRestartsTheEstimator) {
    const auto stations = two_stations();
    HostEstimator est({}, stations);
    std::int64_t t = 10000000;
    const Truth truth{{0.4, 0.3, 0.8}, 0.0};
    hover(est, stations, truth, t, 2.0);
    ASSERT_LT((est.ekf().position() - truth.pos).norm(), 0.01);
    // A reboot: the clock starts again near zero. The estimate starts again from the origin.
    EstimateOutput out;
    est.imu(1000, {0.0, 0.0, kGravityMps2}, Eigen::Vector3d::Zero(), out);
    EXPECT_EQ(est.restarts(), 1u);
    EXPECT_EQ(est.ekf().position(), Eigen::Vector3d::Zero());
    // A timestamp an hour ahead (a damaged log): a restart, not 360 000 predictions.
    est.imu(3600000000LL, {0.0, 0.0, kGravityMps2}, Eigen::Vector3d::Zero(), out);
    EXPECT_EQ(est.restarts(), 2u);
    EXPECT_TRUE(out.states.empty());
    // Half a second back is input out of order, taken as arriving now.
    est.imu(3599500000LL, {0.0, 0.0, kGravityMps2}, Eigen::Vector3d::Zero(), out);
    EXPECT_EQ(est.restarts(), 2u);
}

}  // namespace
}  // namespace cfguard::core
