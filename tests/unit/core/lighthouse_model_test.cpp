// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/lighthouse_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace cfguard::core {
namespace {

const double kTan30 = std::tan(std::numbers::pi / 6.0);

TEST(SweepAngle, ClosedFormOnTheRotorAxisAndAboveIt) {
    const BaseStation bs = looking_at({0, 0, 0}, {1, 0, 0});  // rotor frame = world frame
    // On the axis: both sweeps read 0.
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0}, 0)->angle, 0.0, 1e-12);
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0}, 1)->angle, 0.0, 1e-12);
    // 0.5 m above the axis at 2 m: asin(z tan(t) / r) with t = -30 / +30 deg.
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0.5}, 0)->angle, std::asin(-0.5 * kTan30 / 2.0), 1e-12);
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0.5}, 1)->angle, std::asin(0.5 * kTan30 / 2.0), 1e-12);
    // 1 m to the left at 2 m, level: the azimuth.
    EXPECT_NEAR(sweep_angle(bs, {2, 1, 0}, 0)->angle, std::atan2(1.0, 2.0), 1e-12);
    // Behind the station: no angle.
    EXPECT_FALSE(sweep_angle(bs, {-2, 0, 0}, 0));
}

TEST(SweepAngle, JacobianMatchesFiniteDifferences) {
    const BaseStation bs = looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    const Eigen::Vector3d p(0.3, -0.4, 1.1);
    for (int sweep = 0; sweep < 2; ++sweep) {
        const auto m = sweep_angle(bs, p, sweep);
        ASSERT_TRUE(m);
        for (int i = 0; i < 3; ++i) {
            Eigen::Vector3d d = Eigen::Vector3d::Zero();
            d[i] = 1e-6;
            const double numeric =
                (sweep_angle(bs, p + d, sweep)->angle - sweep_angle(bs, p - d, sweep)->angle) /
                2e-6;
            EXPECT_NEAR(m->jacobian[i], numeric, 1e-6) << "sweep " << sweep << " axis " << i;
        }
    }
}

TEST(OutlierFilter, ClosedFilterRejectsBadSamplesAndRunsOfBadOnesReopenIt) {
    LighthouseOutlierFilter f;
    f.reset(0);
    // Good samples every 2 ms widen the window (+4 ms each, from -16): after five the filter
    // is closed (window +4 > 2 ms spacing).
    std::int64_t t = 0;
    for (int i = 0; i < 5; ++i) {
        EXPECT_TRUE(f.validate(t, 2.0, 0.001));  // 2 mm off the plane: good
        t += 2;
    }
    for (int i = 0; i < 5; ++i) {
        EXPECT_TRUE(f.validate(t, 2.0, 0.001));
        t += 2;
    }
    EXPECT_FALSE(f.validate(t, 2.0, 0.05));  // 10 cm off: rejected while closed
    // A run of bad samples drives the window negative: the filter opens and accepts them.
    bool accepted = false;
    for (int i = 0; i < 20 && !accepted; ++i) {
        t += 2;
        accepted = f.validate(t, 2.0, 0.05);
    }
    EXPECT_TRUE(accepted);
}

TEST(SweepAngle, CalibrationShiftsTheAngleAsTheFirmwaresLh2Model) {
    // The firmware's LH2 model (reference §10.1): atan2(y, x) + asin(z tan(t - tilt) / r)
    // - (phase - gibmag cos(atan2(y, x) + gibphase)).
    BaseStation bs = looking_at({0, 0, 0}, {1, 0, 0});
    bs.calib[0] = {0.01, 0.05, -0.004, 2.0};
    bs.calib[1] = {-0.005, -0.04, 0.003, 1.0};
    // On the axis: atan2 = 0, asin = 0, so only -(phase - gibmag cos(gibphase)) is left.
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0}, 0)->angle, -(0.01 + 0.004 * std::cos(2.0)), 1e-12);
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0}, 1)->angle, -(-0.005 - 0.003 * std::cos(1.0)), 1e-12);
    // Above the axis the tilt changes the plane: t = -30 deg - 0.05 rad.
    const double t0 = -std::numbers::pi / 6.0 - 0.05;
    EXPECT_NEAR(sweep_angle(bs, {2, 0, 0.5}, 0)->angle,
                std::asin(0.5 * std::tan(t0) / 2.0) - (0.01 + 0.004 * std::cos(2.0)), 1e-12);
    // 1 m to the left, level: the gib term follows the azimuth.
    const double az = std::atan2(1.0, 2.0);
    EXPECT_NEAR(sweep_angle(bs, {2, 1, 0}, 1)->angle, az - (-0.005 - 0.003 * std::cos(az + 1.0)),
                1e-12);
}

TEST(SweepAngle, TheJacobianIsTheIdealModelsAsOnBoard) {
    BaseStation ideal = looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    BaseStation calibrated = ideal;
    calibrated.calib[0] = {0.01, 0.05, -0.004, 2.0};
    const Eigen::Vector3d p(0.3, -0.4, 1.1);
    EXPECT_TRUE(
        sweep_angle(calibrated, p, 0)->jacobian.isApprox(sweep_angle(ideal, p, 0)->jacobian));
    EXPECT_NE(sweep_angle(calibrated, p, 0)->angle, sweep_angle(ideal, p, 0)->angle);
}

TEST(BeamRay, TheTwoSweepAnglesOfAPointGiveTheDirectionToIt) {
    BaseStation bs = looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    bs.calib[0] = {0.0, -0.047, -0.0039, 2.09};
    bs.calib[1] = {-0.0053, 0.048, -0.0039, 2.10};
    for (const Eigen::Vector3d& p :
         {Eigen::Vector3d(0.3, -0.4, 1.1), Eigen::Vector3d(1.5, 0.5, 0.0),
          Eigen::Vector3d(-1.0, 1.0, 2.0)}) {
        const auto ray = beam_ray(bs, sweep_angle(bs, p, 0)->angle, sweep_angle(bs, p, 1)->angle);
        ASSERT_TRUE(ray);
        const Eigen::Vector3d want = (p - bs.pos_m).normalized();
        EXPECT_LT((*ray - want).norm(), 1e-9) << p.transpose();
    }
}

TEST(BeamRay, WithoutTheCalibrationTheRayMissesByTheCalibrationsSize) {
    BaseStation calibrated = looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    calibrated.calib[0] = {0.0, -0.047, -0.0039, 2.09};
    calibrated.calib[1] = {-0.0053, 0.048, -0.0039, 2.10};
    BaseStation ideal = calibrated;
    ideal.calib = {};
    const Eigen::Vector3d p(0.3, -0.4, 1.1);
    const auto ray =
        beam_ray(ideal, sweep_angle(calibrated, p, 0)->angle, sweep_angle(calibrated, p, 1)->angle);
    ASSERT_TRUE(ray);
    const double miss = std::acos(ray->dot((p - calibrated.pos_m).normalized()));
    EXPECT_GT(miss, 0.002);  // mrad-sized terms: the inversion matters
}

}  // namespace
}  // namespace cfguard::core
