// SPDX-License-Identifier: Apache-2.0
// The two base stations the estimator's tests fly under: 2 m either side, 2.6 m up, both
// looking at the flight volume's centre; the second with a calibration of a real station's
// order (phase and gib of a few mrad, tilt of 2-3 deg).
#pragma once

#include "cfguard/core/host_estimator.hpp"
#include "cfguard/core/lighthouse_model.hpp"

namespace cfguard::core::test_support {

inline HostEstimator::Stations two_stations() {
    HostEstimator::Stations s;
    s[0] = looking_at({-2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    s[1] = looking_at({2.0, -2.0, 2.6}, {0.0, 0.0, 0.5});
    s[1]->calib[0] = {0.002, 0.04, -0.004, 2.1};
    s[1]->calib[1] = {-0.005, 0.045, -0.0035, 1.4};
    return s;
}

}  // namespace cfguard::core::test_support
