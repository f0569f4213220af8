// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/detector_config.hpp"

namespace cfguard::core {

DetectorConfig default_detector_config() {
    DetectorConfig c;
    ResidualChannelConfig sweep;
    sweep.name = "sweep";
    ResidualChannelConfig heading;
    heading.name = "heading";
    heading.violations = 3;
    heading.window_us = 250000;
    c.residual.channels = {sweep, heading};
    return c;
}

}  // namespace cfguard::core
