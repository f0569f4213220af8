// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "cfguard/core/usd_log.hpp"

namespace cfguard::svc {

struct ImportOptions {
    std::string input_path;
    std::string vehicle;  // empty: from the file name
    std::string output_path = "-";
    bool sensors_only = false;  // only the normalised imu and sweep lines
};

/// What an import wrote and where it stopped.
struct ImportSummary {
    std::uint64_t records = 0;
    std::uint64_t event_lines = 0;
    std::uint64_t imu_lines = 0;
    std::uint64_t sweep_lines = 0;
    std::optional<core::UsdLogError> damage;  // the records ended early here
    bool crc_ok = true;
};

/// The vehicle name a file gives by default: its name, with every character that a vehicle
/// name may not hold (docs/detect.md) replaced by '_', cut to 64.
std::string vehicle_from_path(std::string_view path);

/// Writes a uSD log's records as JSON lines, one per record (`type`: the event's name, `t_us`,
/// `vehicle`, the variables by name), each followed by the normalised sensor lines it gives:
/// `imu` (acc [m/s^2] from g as the firmware scales it, gyro [deg/s] as the simulator's lines)
/// and `sweep` (basestation, sensor, sweep, angle [rad], the raw angle the on-board EKF takes).
ImportSummary write_usd_log(core::UsdLog& log, std::string_view vehicle, bool sensors_only,
                            std::ostream& out);

/// `cfguard import usdlog`: 0 done, 1 unreadable input or output, not a uSD log, damaged
/// records or a CRC mismatch (what could be decoded is written first), 2 bad command line.
int run_import_usdlog(const ImportOptions& options, std::ostream& err);

}  // namespace cfguard::svc
