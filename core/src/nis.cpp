// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/nis.hpp"

#include <Eigen/Cholesky>

namespace cfguard::core {

std::optional<double> nis(const Eigen::VectorXd& innovation, const Eigen::MatrixXd& covariance) {
    const auto n = innovation.size();
    if (n == 0 || covariance.rows() != n || covariance.cols() != n || !innovation.allFinite() ||
        !covariance.allFinite()) {
        return std::nullopt;
    }
    const double scale = covariance.cwiseAbs().maxCoeff();
    if (scale <= 0.0 ||
        (covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
        return std::nullopt;
    }
    const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
    if (llt.info() != Eigen::Success) {
        return std::nullopt;
    }
    const double eta = innovation.dot(llt.solve(innovation));
    return std::isfinite(eta) ? std::optional<double>(eta) : std::nullopt;
}

}  // namespace cfguard::core
