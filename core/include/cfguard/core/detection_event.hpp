// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "cfguard/core/fault_kind.hpp"

namespace cfguard::core {

enum class Detector : std::uint8_t { kResidual, kOutage, kDeck, kUser, kVehicle };
inline constexpr std::array<std::string_view, 5> kDetectorNames{"residual", "outage", "deck",
                                                                "user", "vehicle"};

enum class EventType : std::uint8_t { kViolation, kFault, kReboot };
inline constexpr std::array<std::string_view, 3> kEventTypeNames{"violation", "fault", "reboot"};

template <typename E, std::size_t N>
constexpr std::string_view name_of(E e, const std::array<std::string_view, N>& names) {
    return names[static_cast<std::size_t>(e)];
}
inline constexpr std::string_view to_string(Detector d) { return name_of(d, kDetectorNames); }
inline constexpr std::string_view to_string(EventType e) { return name_of(e, kEventTypeNames); }

/// One decision of the detectors. The string views point into the engine that produced the
/// event and stay valid for its lifetime.
///
/// statistic / threshold by detector: residual: CUSUM g and threshold h at the step;
/// outage: silence and timeout [s] (a lost station too); deck: count now and count at boot; user:
/// the statistic of the rule (value, or seconds without change) and its threshold; vehicle reboot:
/// the previous vehicle time [s] and 0.
struct DetectionEvent {
    std::int64_t t_us;
    std::string_view vehicle;
    Detector detector;
    std::string_view channel;  // measurement channel, user rule name, "ow", or "" for reboots
    EventType type;
    FaultKind kind;
    bool active;
    double statistic;
    double threshold;
    bool cleared_by_reboot;
};

}  // namespace cfguard::core
