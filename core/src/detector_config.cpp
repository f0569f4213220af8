// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/detector_config.hpp"

namespace cfguard::core {

DetectorConfig default_detector_config() {
    DetectorConfig c;
    ResidualChannelConfig sweep;
    sweep.name = "sweep";
    // Drift 2 gave one false alarm on a real nominal flight (docs/real-flights.md); 4 gives none
    // there nor in 200 simulated flights, for 8 ms more at 4 sigma_R (`cfguard tune`).
    sweep.cusum.drift = 4.0;
    ResidualChannelConfig heading;
    heading.name = "heading";
    heading.violations = 3;
    heading.window_us = 250000;
    c.residual.channels = {sweep, heading};
    return c;
}

}  // namespace cfguard::core
