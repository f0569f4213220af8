// SPDX-License-Identifier: Apache-2.0
// A sweep update line of cfguard-sim run's telemetry, read back for the tests that judge the
// simulated filter by its innovations.
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

namespace cfguard::test {

struct SweepUpdateLine {
    std::int64_t t_us;
    int sensor;
    int basestation;
    double innovation;
    double variance;
    [[nodiscard]] double nis() const { return innovation * innovation / variance; }
};

/// The line's sweep update of vehicle cf1; none for any other line.
inline std::optional<SweepUpdateLine> sweep_update_line(const std::string& line) {
    long long t = 0;
    SweepUpdateLine u{};
    if (std::sscanf(line.c_str(),
                    R"({"t_us":%lld,"vehicle":"cf1","type":"update","channel":"sweep",)"
                    R"("sensor":%d,"basestation":%d,"innovation":%lf,"variance":%lf})",
                    &t, &u.sensor, &u.basestation, &u.innovation, &u.variance) != 5) {
        return std::nullopt;
    }
    u.t_us = t;
    return u;
}

}  // namespace cfguard::test
