// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace cfguard::core {

/// Every kind of fault cfguard names: what a detector raises, what the arbiter's config keys
/// (thesis 4.4), what a decision gives as its reason and what the IDL's `kind` and `reason`
/// strings carry. One vocabulary for core, the wire and the codec.
///   run_test, scalar_freq, ow, user: thesis 4.2 and 4.4;
///   station_lost: one of a stock vehicle's base stations unused while another is in use (a
///     warning: its positions still flow);
///   station_noise: the residual run test on one base station's updates alone (a warning: the
///     evidence of station_degraded), its channel the station (bs1);
///   unbalance: the propeller-unbalance estimator's verdict (thesis 4.5);
///   detector_lost: a detector that died, hung or stopped hearing a vehicle (the arbiter's);
///   operator_land, operator_stop: an operator's request from a dashboard (the arbiter's, from
///     cfguard/operator/request), ordered with the detectors' faults by their actions;
///   tumble: the vehicle's own tumble detection (a decision's reason, never a detector's);
///   reboot: the vehicle's time jumped back: its faults cleared, its arbiter restarted;
///   station_down: a common cause (the arbiter's, from FleetCorrelator): a base station that
///     several vehicles lost at once, raised for each vehicle it covers, the station its channel;
///   link_lost: a vehicle's link lost, as its gateway reports it: the arbiter's evidence of
///     radio_down, never a fault event of its own (the vehicle's card says no-link);
///   radio_down: a common cause: several vehicles whose links their gateway reported lost on
///     the same radio at once (the dongle, its USB, the vehicles' radios), its channel the radio
///     (radio://0);
///   make_room: a neighbour told to hold while another vehicle falls near it (the arbiter's,
///     from RoomMaker), its channel the falling vehicle;
///   fleet_hold: a flying vehicle a common cause does not cover, told to hold while the cause
///     is active (the arbiter's, with arbiter.fleet.others_hold on), its channel the cause's
///     subject;
///   station_degraded: a common cause: a base station whose updates several vehicles found
///     noisy at once (station_noise): a reflection or a misaligned station, its channel the
///     station;
///   link_silent: a vehicle's link status fallen silent past the link reader's deadline (its
///     gateway died, hung or is cut off): the arbiter's evidence of gateway_down, never a fault
///     event of its own (the vehicle's card says SILENT);
///   gateway_down: a common cause: several vehicles whose link statuses, from the same gateway,
///     fell silent at once (its process, its PC, the network to it), its channel the gateway
///     (cfguard-gateway@labpc).
enum class FaultKind : std::uint8_t {
    kRunTest,
    kScalarFreq,
    kOw,
    kUser,
    kStationLost,
    kUnbalance,
    kDetectorLost,
    kOperatorLand,
    kOperatorStop,
    kTumble,
    kReboot,
    kStationDown,
    kLinkLost,
    kRadioDown,
    kMakeRoom,
    kFleetHold,
    kStationNoise,
    kStationDegraded,
    kLinkSilent,
    kGatewayDown,
};
inline constexpr std::array<std::string_view, 20> kFaultKindNames{
    "run_test",      "scalar_freq",   "ow",
    "user",          "station_lost",  "unbalance",
    "detector_lost", "operator_land", "operator_stop",
    "tumble",        "reboot",        "station_down",
    "link_lost",     "radio_down",    "make_room",
    "fleet_hold",    "station_noise", "station_degraded",
    "link_silent",   "gateway_down"};
static_assert(kFaultKindNames.size() == static_cast<std::size_t>(FaultKind::kGatewayDown) + 1,
              "one name per fault kind");

inline constexpr std::string_view to_string(FaultKind k) {
    return kFaultKindNames[static_cast<std::size_t>(k)];
}

/// The kind a name stands for; none for a name outside the vocabulary (a lab's own kind).
inline constexpr std::optional<FaultKind> fault_kind(std::string_view name) {
    const auto* found = std::find(kFaultKindNames.begin(), kFaultKindNames.end(), name);
    if (found == kFaultKindNames.end()) {
        return std::nullopt;
    }
    return static_cast<FaultKind>(found - kFaultKindNames.begin());
}

}  // namespace cfguard::core
