// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/host_residual.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace cfguard::core {
namespace {

// A station at the origin whose rotor frame is the world's: the sweep-0 plane (tilt -30 deg)
// through a point at azimuth a, height z and horizontal distance r is at a + asin(z tan(-30)/r).
BaseStation ideal_station() { return {Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()}; }

LoggedEstimate at(const Eigen::Vector3d& p) {
    LoggedEstimate e;
    e.pos_m = p;
    return e;
}

const Eigen::Vector3d kCentre = Eigen::Vector3d::Zero();

TEST(HostResidual, TheInnovationIsTheMeasuredAngleLessThePlaneThroughTheEstimate) {
    // asin(0.5 * tan(-30 deg) / 2) = asin(-0.14433757) = -0.14484350 rad.
    const auto i = host_sweep_innovation(ideal_station(), at({2.0, 0.0, 0.5}), kCentre, 0,
                                         -0.14484350 + 0.002, {});
    ASSERT_TRUE(i);
    EXPECT_NEAR(i->innovation, 0.002, 1e-7);
    // Sweep 1 (tilt +30 deg) sees the same point at +0.14484350.
    const auto j =
        host_sweep_innovation(ideal_station(), at({2.0, 0.0, 0.5}), kCentre, 1, 0.14484350, {});
    ASSERT_TRUE(j);
    EXPECT_NEAR(j->innovation, 0.0, 1e-7);
}

TEST(HostResidual, TheVarianceIsThePositionVarianceThroughTheSweepsJacobianPlusSigmaR) {
    // At (2, 0, 0), sweep 0: d angle / d(x, y, z) = (0, 1/r, tan(-30)/r) = (0, 0.5, -0.288675).
    LoggedEstimate e = at({2.0, 0.0, 0.0});
    e.var_pos_m2 = {1e-4, 4e-4, 9e-4};
    const auto i = host_sweep_innovation(ideal_station(), e, kCentre, 0, 0.0, {});
    ASSERT_TRUE(i);
    // 0.25 * 4e-4 + 0.0833333 * 9e-4 + 1e-6 = 1.76e-4.
    EXPECT_NEAR(i->variance, 1.76e-4, 1e-9);
}

TEST(HostResidual, AnAngleMeasuredBeforeTheEstimateIsPredictedWhereTheVehicleWasThen) {
    // At (2, 0.1, 0) moving +y at 1 m/s, 0.1 s earlier it was at (2, 0, 0): angle 0, where the
    // estimate's own position is at atan2(0.1, 2) = 0.0499584.
    LoggedEstimate e = at({2.0, 0.1, 0.0});
    e.vel_mps = {0.0, 1.0, 0.0};
    const auto now = host_sweep_innovation(ideal_station(), e, kCentre, 0, 0.0, {});
    const auto then = host_sweep_innovation(ideal_station(), e, kCentre, 0, 0.0, {0.1, 0.0});
    ASSERT_TRUE(now && then);
    EXPECT_NEAR(now->innovation, -0.0499584, 1e-6);
    EXPECT_NEAR(then->innovation, 0.0, 1e-9);
}

TEST(HostResidual, AnUncertainAgeAddsTheVarianceOfItsDisplacementAlongTheJacobian) {
    // At (2, 0, 0) moving +y at 1 m/s, an age uniform over 10 ms: J v = 0.5 rad/s, so
    // 0.25 * 0.01^2 / 12 = 2.0833e-6 rad^2 beside sigma_R^2 = 1e-6.
    LoggedEstimate e = at({2.0, 0.0, 0.0});
    e.vel_mps = {0.0, 1.0, 0.0};
    const auto i = host_sweep_innovation(ideal_station(), e, kCentre, 0, 0.0, {0.0, 0.01});
    ASSERT_TRUE(i);
    EXPECT_NEAR(i->variance, 1e-6 + 2.08333e-6, 1e-10);
}

TEST(HostResidual, ThePhotodiodeIsWhereTheAttitudeTurnsItsOffset) {
    // Turned 90 deg in yaw, the photodiode at body (-0.015, 0.0075, 0) sits at world
    // (-0.0075, -0.015, 0) from the centre: from (2.0075, 0.015, 0) that is (2, 0, 0).
    LoggedEstimate e = at({2.0075, 0.015, 0.0});
    e.att = Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()));
    const auto i = host_sweep_innovation(ideal_station(), e, {-0.015, 0.0075, 0.0}, 0, 0.0, {});
    ASSERT_TRUE(i);
    EXPECT_NEAR(i->innovation, 0.0, 1e-9);
}

TEST(HostResidual, TheStationsCalibrationIsPartOfThePrediction) {
    // A phase of 10 mrad makes the station measure 10 mrad less (reference §10.1).
    BaseStation bs = ideal_station();
    bs.calib[0].phase = 0.01;
    const auto i = host_sweep_innovation(bs, at({2.0, 0.0, 0.0}), kCentre, 0, -0.01, {});
    ASSERT_TRUE(i);
    EXPECT_NEAR(i->innovation, 0.0, 1e-9);
}

TEST(HostResidual, NoPredictionBehindTheRotorOrFromNonFiniteInput) {
    EXPECT_FALSE(host_sweep_innovation(ideal_station(), at({-2.0, 0.0, 0.0}), kCentre, 0, 0.0, {}));
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(host_sweep_innovation(ideal_station(), at({2.0, 0.0, 0.0}), kCentre, 0, nan, {}));
    LoggedEstimate e = at({2.0, 0.0, 0.0});
    e.var_pos_m2.x() = nan;
    EXPECT_FALSE(host_sweep_innovation(ideal_station(), e, kCentre, 0, 0.0, {}));
}

// Two stations at the origin, the vehicle at (2, 0, 0): every sweep's angle is 0 there
// (photodiode 0 is 1.7 cm off the centre, so its angles are a few mrad, the same each time).
HostResidualStream two_stations() { return HostResidualStream({ideal_station(), ideal_station()}); }

TEST(HostResidualStream, AnAngleCountsOnlyWhenItChangedSinceThePreviousSample) {
    HostResidualStream s = two_stations();
    const LoggedEstimate e = at({2.0, 0.0, 0.0});
    std::vector<HostSweepUpdate> out;
    s.on_sample(10'000, {0.001, 0.002, 0.003, 0.004}, e, out);
    EXPECT_TRUE(out.empty()) << "a first value only primes its slot";
    s.on_sample(20'000, {0.001, 0.002, 0.003, 0.004}, e, out);
    EXPECT_TRUE(out.empty()) << "an unchanged value is the old angle logged again";
    s.on_sample(30'000, {0.001, 0.0025, 0.003, 0.004}, e, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].basestation, 0);
    EXPECT_EQ(out[0].sweep, 1);
    // At most one 10 ms period old: the prediction of AngleAge{5 ms, 10 ms}.
    const auto want =
        host_sweep_innovation(ideal_station(), e, {kDeckSensorsXY[0][0], kDeckSensorsXY[0][1], 0.0},
                              1, 0.0025, {0.005, 0.01});
    ASSERT_TRUE(want);
    EXPECT_DOUBLE_EQ(out[0].residual.innovation, want->innovation);
    EXPECT_DOUBLE_EQ(out[0].residual.variance, want->variance);
}

TEST(HostResidualStream, AStationWithoutGeometryIsSkipped) {
    HostResidualStream s({std::nullopt, ideal_station()});
    std::vector<HostSweepUpdate> out;
    s.on_sample(10'000, {0.001, 0.002, 0.003, 0.004}, at({2.0, 0.0, 0.0}), out);
    s.on_sample(20'000, {0.0011, 0.0021, 0.0031, 0.0041}, at({2.0, 0.0, 0.0}), out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].basestation, 1);
    EXPECT_EQ(out[1].basestation, 1);
}

TEST(HostResidualStream, TheOutlierFilterRejectsAFarAngleAfterGoodOnesAsOnBoard) {
    // Good angles every 10 ms widen the filter's window to 40 ms (reference §10.2); then an
    // angle 0.1 rad off, 0.2 m at 2 m (the limit is 5 cm), is rejected.
    HostResidualStream s = two_stations();
    const LoggedEstimate e = at({2.0, 0.0, 0.0});
    std::vector<HostSweepUpdate> out;
    for (int k = 0; k < 20; ++k) {
        const double a = 0.0001 * (k % 2);
        s.on_sample(10'000 * (k + 1), {a, 1.0, 1.0, 1.0}, e, out);
    }
    const std::size_t good = out.size();
    EXPECT_EQ(good, 19u);
    s.on_sample(210'000, {0.1, 1.0, 1.0, 1.0}, e, out);
    EXPECT_EQ(out.size(), good);
}

}  // namespace
}  // namespace cfguard::core

namespace cfguard::core {
namespace {

// Slots 0/1 are station 0's sweeps, 2/3 station 1's: a station is fresh when either changed.
TEST(LoggedAngleFreshness, AStationIsFreshWhenOneOfItsAnglesChanged) {
    LoggedAngleFreshness f;
    EXPECT_EQ(f.on_sample({0.1, 0.2, 0.3, 0.4}), 0b11);  // first values: all changed from 0
    EXPECT_EQ(f.on_sample({0.1, 0.2, 0.3, 0.4}), 0);     // nothing moved
    EXPECT_EQ(f.on_sample({0.1, 0.25, 0.3, 0.4}), 0b01);
    EXPECT_EQ(f.on_sample({0.1, 0.25, 0.35, 0.4}), 0b10);
    EXPECT_EQ(f.on_sample({0.1, 0.25, 0.35, 0.4}), 0);
}

}  // namespace
}  // namespace cfguard::core
