// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>

namespace cfguard::core {

/// Microseconds of vehicle time to seconds (division, so whole milliseconds stay exact decimals).
constexpr double to_seconds(std::int64_t t_us) { return static_cast<double>(t_us) / 1e6; }

}  // namespace cfguard::core
