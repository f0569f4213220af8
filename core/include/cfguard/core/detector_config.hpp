// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <vector>

#include "cfguard/core/deck_monitor.hpp"
#include "cfguard/core/outage_monitor.hpp"
#include "cfguard/core/residual_detector.hpp"
#include "cfguard/core/user_rules.hpp"

namespace cfguard::core {

/// Everything the detectors of one process are configured with (config/detectors.json).
struct DetectorConfig {
    ResidualConfig residual;
    OutageConfig outage;
    DeckConfig deck;
    std::vector<UserRule> user_rules;

    bool operator==(const DetectorConfig&) const = default;
};

/// The documented defaults: the thesis' run tests (sweep 2 alarms in 150 ms, heading 3 in
/// 250 ms), 0.3 Hz / 100 Hz speed filter, 1.1 s outage at 20 Hz, deck monitor on, no user rules.
/// CUSUM drift, forgetting and threshold are not given by the thesis; docs/detectors.md says how
/// these were chosen.
DetectorConfig default_detector_config();

}  // namespace cfguard::core
