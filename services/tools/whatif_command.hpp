// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "cfguard/core/config_json.hpp"
#include "cfguard/recorder/recording.hpp"

namespace cfguard::svc {

struct WhatifOptions {
    std::string recording;
    std::string config_path;  // the configuration to try
    std::string base_path;    // what to compare with; empty: the built-in defaults
    std::string vehicle;      // empty: all
    bool json = false;
};

/// One thing the detectors or the arbiter decided: a fault starting or clearing, or an action
/// with its phase.
struct Outcome {
    std::string vehicle;
    std::string what;    // "fault" or "action"
    std::string detail;  // "run_test sweep start", "descent (run_test) levelout"
    std::int64_t t_us;
    bool operator==(const Outcome&) const = default;
};

struct OutcomeChange {
    enum class Kind { kSame, kMoved, kGained, kLost };
    Kind kind;
    Outcome base;   // kSame, kMoved, kLost
    Outcome other;  // kSame, kMoved, kGained
};

/// What the detectors (residual, outage, deck, user rules) and the arbiter decide on a
/// recording's telemetry with one configuration. Returns the reason when the recording cannot
/// be read.
std::optional<std::string> decide(const recorder::RecordingReader& reader, const core::Config& c,
                                  const std::string& vehicle, std::vector<Outcome>& out);
/// Pairs the outcomes of two runs: the n-th occurrence of the same vehicle, what and detail in
/// each is the same outcome (moved when its time differs); the rest were gained or lost.
std::vector<OutcomeChange> compare(const std::vector<Outcome>& base,
                                   const std::vector<Outcome>& other);

/// `cfguard whatif`: the differences, as a table or JSON. Exit 0; 1 for an unreadable
/// recording; 2 for a bad configuration.
int run_whatif(const WhatifOptions& o, std::ostream& out, std::ostream& err);

}  // namespace cfguard::svc
