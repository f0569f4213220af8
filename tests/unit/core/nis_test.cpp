// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/nis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace cfguard::core {
namespace {

TEST(ScalarNis, IsSquaredInnovationOverVariance) {
    EXPECT_DOUBLE_EQ(*nis(2.0, 4.0), 1.0);
    EXPECT_DOUBLE_EQ(*nis(-3.0, 0.5), 18.0);
    // A sweep angle 3 mrad off with s = 1e-6 rad^2 (sigma_R = 1 mrad): 9.
    EXPECT_NEAR(*nis(0.003, 1e-6), 9.0, 1e-12);
    EXPECT_DOUBLE_EQ(*nis(0.0, 1.0), 0.0);
}

TEST(ScalarNis, RejectsNonPositiveVarianceAndNonFiniteInput) {
    EXPECT_FALSE(nis(1.0, 0.0));
    EXPECT_FALSE(nis(1.0, -1.0));
    EXPECT_FALSE(nis(std::nan(""), 1.0));
    EXPECT_FALSE(nis(1.0, std::numeric_limits<double>::infinity()));
    EXPECT_FALSE(nis(1e200, 1e-200));  // overflows to infinity
}

TEST(VectorNis, DiagonalCovarianceIsSumOfScalarNis) {
    Eigen::VectorXd e(3);
    e << 1.0, -2.0, 0.5;
    Eigen::MatrixXd s = Eigen::Vector3d(1.0, 4.0, 0.25).asDiagonal();
    EXPECT_NEAR(*nis(e, s), 1.0 + 1.0 + 1.0, 1e-12);
}

TEST(VectorNis, CorrelatedCovarianceUsesTheInverse) {
    // S = [[2, 1], [1, 2]], S^-1 = [[2, -1], [-1, 2]] / 3, e = (1, 1): (2 - 1 - 1 + 2) / 3.
    Eigen::VectorXd e(2);
    e << 1.0, 1.0;
    Eigen::MatrixXd s(2, 2);
    s << 2.0, 1.0, 1.0, 2.0;
    EXPECT_NEAR(*nis(e, s), 2.0 / 3.0, 1e-12);
}

TEST(VectorNis, RejectsIndefiniteAsymmetricAndMismatched) {
    Eigen::VectorXd e(2);
    e << 1.0, 1.0;
    Eigen::MatrixXd indefinite(2, 2);
    indefinite << 1.0, 2.0, 2.0, 1.0;
    EXPECT_FALSE(nis(e, indefinite));
    Eigen::MatrixXd asymmetric(2, 2);
    asymmetric << 2.0, 1.0, 0.0, 2.0;
    EXPECT_FALSE(nis(e, asymmetric));
    EXPECT_FALSE(nis(e, Eigen::MatrixXd::Identity(3, 3)));
    Eigen::VectorXd bad(2);
    bad << 1.0, std::nan("");
    EXPECT_FALSE(nis(bad, Eigen::MatrixXd::Identity(2, 2)));
}

}  // namespace
}  // namespace cfguard::core
