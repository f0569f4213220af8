// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace cfguard::core {

/// The nearest-rank p-th percentile (0 < p <= 100) of sorted, non-empty values: the value of
/// rank ceil(p / 100 * n).
inline double nearest_rank(const std::vector<double>& sorted, double p) {
    const auto n = sorted.size();
    const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(n)));
    return sorted[std::clamp<std::size_t>(rank, 1, n) - 1];
}

}  // namespace cfguard::core
