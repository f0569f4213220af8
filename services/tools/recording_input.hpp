// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <string>

#include "cfguard/recorder/recording.hpp"
#include "jsonl_input.hpp"

namespace cfguard::svc {

struct RecordingInputStats {
    std::uint64_t samples = 0;      // read from the recording
    std::uint64_t undecodable = 0;  // CDR that did not decode (skipped)
    std::uint64_t records = 0;      // handed on
};

/// A recording's telemetry and fault events as the offline commands' input records (state,
/// update, imu, decks, fault), in vehicle-time order per vehicle: samples arrive up to a batch
/// out of order, and a 2 s window puts them back. Returns the reason when the recording cannot
/// be read to its end.
std::optional<std::string> for_each_input(const recorder::RecordingReader& reader,
                                          const std::string& vehicle,
                                          const std::set<InputRecord::Type>& types,
                                          const std::function<void(const InputRecord&)>& f,
                                          RecordingInputStats& stats);

}  // namespace cfguard::svc
