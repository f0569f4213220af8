// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "cfguard/core/detection_event.hpp"

namespace cfguard::svc {

/// One `cfguard detect` output line (docs/detect.md), without the newline.
std::string event_to_json(const core::DetectionEvent& e);

/// A readable fault timeline: fault starts and clears and reboots, one row each, times in
/// seconds of vehicle time. Violations are not rows; `violations` per row-less channel are
/// summarised by the caller.
class TimelineTable {
public:
    /// The header lines.
    static std::string header();
    /// A row for faults and reboots; empty for violations.
    static std::string row(const core::DetectionEvent& e);
};

}  // namespace cfguard::svc
