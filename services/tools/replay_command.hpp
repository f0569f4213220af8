// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

#include "cfguard/dds/dds.hpp"

namespace cfguard::svc {

struct ReplayOptions {
    dds::ParticipantOptions dds;
    std::string recording;
    std::string vehicle;      // empty: all
    double speed = 1.0;       // times real time; 0: as fast as possible
    bool all_topics = false;  // also faults, health, overrides, acks (default: telemetry only)
    double wait_s = 5.0;      // for the readers to match before the first sample
};

/// `cfguard replay`: republishes a recording's samples on DDS, exactly as recorded (vehicle
/// times and all), paced by their arrival times at the recorder divided by the speed. By
/// default only the telemetry (state, innovation, IMU, decks, link), so that running detectors
/// and arbiter decide afresh. Exit 0; 1 for an unreadable recording or a DDS error; 130 when
/// interrupted.
int run_replay(const ReplayOptions& o, std::ostream& out, std::ostream& err,
               const std::atomic<bool>& stop);

}  // namespace cfguard::svc
