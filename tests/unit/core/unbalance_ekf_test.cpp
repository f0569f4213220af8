// SPDX-License-Identifier: Apache-2.0
// The unbalance EKF on synthetic flights built from thesis (4.14)-(4.15)
// (tests/support/synthetic_flight.hpp).
#include "cfguard/core/unbalance_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>

#include "synthetic_flight.hpp"

namespace cfguard::core {
namespace {

using cfguard::testing::SyntheticFlight;
using cfguard::testing::thrust_n_to_pwm;
using Flight = SyntheticFlight;

UnbalanceEstimate fly(const Flight& fl, UnbalanceEkf& ekf) {
    cfguard::testing::generate_flight(fl, [&ekf](const cfguard::testing::ImuSample& s) {
        ekf.update(s.t_us, s.acc_mps2, s.pwm);
    });
    return ekf.estimate();
}

TEST(UnbalanceEkf, PwmToThrustInverseRoundTrips) {
    EXPECT_NEAR(pwm_to_thrust_n(thrust_n_to_pwm(0.0834)), 0.0834, 1e-12);
    // (3.13) at D = 40000: 1.65e-9 * 1.6e9 + 9.44e-5 * 4e4 = 2.64 + 3.776 = 6.416 g.
    EXPECT_NEAR(pwm_to_thrust_g(40000.0), 6.416, 1e-9);
}

class DamagedPropeller : public ::testing::TestWithParam<int> {};

TEST_P(DamagedPropeller, IsNamedAndItsUnbalanceEstimatedWithinAFactorOfThree) {
    const int damaged = GetParam();
    Flight fl;
    fl.seed = 100 + static_cast<unsigned>(damaged);
    const double truth = 17.0 * 22.0;  // a 17 mg tip mass at 22 mm: 374 mg mm
    fl.mr_mg_mm[damaged - 1] = truth;
    UnbalanceEkf ekf{UnbalanceConfig{}};
    const auto e = fly(fl, ekf);
    EXPECT_EQ(e.damaged, damaged) << e.unbalance_mg_mm[0] << " " << e.unbalance_mg_mm[1] << " "
                                  << e.unbalance_mg_mm[2] << " " << e.unbalance_mg_mm[3]
                                  << " noise " << e.noise_std_mps2 << " conf " << e.confidence;
    EXPECT_GT(e.confidence, 0.9);
    EXPECT_GT(e.unbalance_mg_mm[damaged - 1], truth / 3.0);
    EXPECT_LT(e.unbalance_mg_mm[damaged - 1], truth * 3.0);
    // The noise estimate is of the order of the injected 0.3 m/s^2.
    EXPECT_GT(e.noise_std_mps2, 0.1);
    EXPECT_LT(e.noise_std_mps2, 0.9);
}

INSTANTIATE_TEST_SUITE_P(EachPropeller, DamagedPropeller, ::testing::Values(1, 2, 3, 4));

TEST(UnbalanceEkf, FifteenMilligramTipIsFoundToo) {
    Flight fl;
    fl.mr_mg_mm[1] = 15.0 * 22.0;
    fl.seed = 7;
    UnbalanceEkf ekf{UnbalanceConfig{}};
    EXPECT_EQ(fly(fl, ekf).damaged, 2);
}

TEST(UnbalanceEkf, BalancedPropellersNameNone) {
    for (const unsigned seed : {1u, 2u, 3u}) {
        Flight fl;
        fl.seed = seed;
        UnbalanceEkf ekf{UnbalanceConfig{}};
        const auto e = fly(fl, ekf);
        EXPECT_EQ(e.damaged, 0) << "seed " << seed << ": " << e.unbalance_mg_mm[0] << " "
                                << e.unbalance_mg_mm[1] << " " << e.unbalance_mg_mm[2] << " "
                                << e.unbalance_mg_mm[3];
        for (const double u : e.unbalance_mg_mm) {
            EXPECT_LT(u, UnbalanceConfig{}.flag_mg_mm);
        }
    }
}

TEST(UnbalanceEkf, RunsAtItsOwnRateWhateverTheImuRate) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    Flight fl;
    fl.seconds = 2.0;
    fl.imu_hz = 1000.0;
    EXPECT_EQ(fly(fl, ekf).steps, 1000u);  // 2 s at 500 Hz
}

TEST(UnbalanceEkf, CovarianceStaysSymmetricPositiveAndNothingNonFiniteEscapes) {
    UnbalanceEkf ekf{UnbalanceConfig{}};
    const std::array<double, 4> f{0.08, 0.09, 0.07, 0.085};
    for (int k = 0; k < 20000; ++k) {
        // Wild measurements: huge, zero, and non-finite ones in between.
        const double y = (k % 3 == 0) ? 1e12 : (k % 3 == 1 ? 0.0 : 5.0);
        ekf.step(y, f);
        if (k % 1000 == 0) {
            ekf.step(std::numeric_limits<double>::quiet_NaN(), f);
        }
    }
    const auto& p = ekf.covariance();
    EXPECT_TRUE(p.allFinite());
    EXPECT_TRUE(ekf.state().allFinite());
    EXPECT_NEAR((p - p.transpose()).cwiseAbs().maxCoeff(), 0.0, 1e-15);
    const Eigen::SelfAdjointEigenSolver<UnbalanceEkf::Matrix> eig(p);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    EXPECT_EQ(ekf.skipped(), 20u);
    const auto e = ekf.estimate();
    for (const double u : e.unbalance_mg_mm) {
        EXPECT_TRUE(std::isfinite(u));
    }
    EXPECT_TRUE(std::isfinite(e.confidence));
}

}  // namespace
}  // namespace cfguard::core
