// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>

namespace cfguard::core {

/// Scalar normalised innovation squared, thesis (4.2): eta = eps^2 / s.
/// Returns nullopt for a non-finite input or a variance that is not strictly positive.
[[nodiscard]] inline std::optional<double> nis(double innovation, double variance) {
    if (!std::isfinite(innovation) || !std::isfinite(variance) || variance <= 0.0) {
        return std::nullopt;
    }
    const double eta = innovation * innovation / variance;
    return std::isfinite(eta) ? std::optional<double>(eta) : std::nullopt;
}

/// Vector normalised innovation squared, thesis (4.1): eta = eps^T S^-1 eps, solved through a
/// Cholesky factorisation of S (no explicit inverse). Returns nullopt when the sizes differ, an
/// element is not finite, S is not symmetric (relative 1e-9) or not positive definite.
[[nodiscard]] std::optional<double> nis(const Eigen::VectorXd& innovation,
                                        const Eigen::MatrixXd& covariance);

}  // namespace cfguard::core
