// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/detection_event.hpp"
#include "cfguard/core/unbalance_ekf.hpp"

namespace cfguard::svc {

/// One `cfguard detect` output line (docs/detect.md), without the newline.
/// `arl0_s`: the raising configuration's ARL0 evidence, written with residual faults when set.
std::string event_to_json(const core::DetectionEvent& e,
                          std::optional<double> arl0_s = std::nullopt);

/// One `cfguard arbitrate` output line: the decision and both phases' setpoints, each overridden
/// axis as {"mode": abs|velocity|raw|acceleration, "value": v}.
std::string decision_to_json(std::int64_t t_us, std::string_view vehicle, const core::Decision& d);

/// One `cfguard unbalance` output line.
std::string estimate_to_json(std::int64_t t_us, std::string_view vehicle,
                             const core::UnbalanceEstimate& e);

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
