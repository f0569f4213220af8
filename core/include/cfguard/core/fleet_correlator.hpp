// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/core/fault_kind.hpp"

namespace cfguard::core {

struct FleetConfig {
    bool enabled = true;
    /// radio_down and gateway_down from lost links (the arbiter's link_lost and link_silent
    /// evidence). Off by default: a simulated lab that ends with its vehicles in the air loses
    /// every link at once, exactly as a radio or a gateway that fails.
    bool links = false;
    std::int64_t window_us = 2000000;  // [us] 1..3600 s: onsets this close are one cause
    /// [us] 0..3600 s: and their evidence still active this long after the latest of those
    /// onsets. Two real flights of one 4-station lab flown together gave a false station_down
    /// about once a minute without it and none with 3 s (docs/fleet.md): losing a station to a
    /// body or a wall for a moment is common, a station that fails stays down.
    std::int64_t hold_us = 3000000;
    /// [us] 0..3600 s: the hold of station_degraded (noisy updates of one station). The sweep
    /// channel run one station at a time has no station_noise on any nominal real flight here,
    /// and two real flights with one station made noisy at once overlap their evidence for 1
    /// s within 1.6 s, but for 3 s only after up to 34 s (docs/fleet.md).
    std::int64_t noise_hold_us = 1000000;
    int min_vehicles = 2;  // [-] 2..kMaxVehicles vehicles whose onsets make one
    /// While a cause is active, every flying vehicle it does not cover holds (fleet_hold): the
    /// room stays still while the covered ones come down. Off by default: it stops vehicles
    /// that have no fault. Acted on by the arbiter; the correlator itself does not use it.
    bool others_hold = false;

    bool operator==(const FleetConfig&) const = default;
};

/// Which per-vehicle fault is evidence of which common cause: the fault's channel names the
/// thing in the room they share (a lost station's channel is its bsActive bit, "bs1"; a link
/// reported lost, the radio it went through, "radio://0"; a link status fallen silent, the
/// gateway that published it, "cfguard-gateway@labpc"; a station's noisy updates', the station).
struct FleetRule {
    FaultKind evidence;
    FaultKind fleet;
    std::int64_t FleetConfig::*hold;  // which of the configuration's holds it takes
};
inline constexpr std::array<FleetRule, 4> kFleetRules{{
    {FaultKind::kStationLost, FaultKind::kStationDown, &FleetConfig::hold_us},
    {FaultKind::kLinkLost, FaultKind::kRadioDown, &FleetConfig::hold_us},
    {FaultKind::kStationNoise, FaultKind::kStationDegraded, &FleetConfig::noise_hold_us},
    {FaultKind::kLinkSilent, FaultKind::kGatewayDown, &FleetConfig::hold_us},
}};

/// The fleet kind a vehicle's fault of `kind` is evidence of; none if it is evidence of none.
inline constexpr std::optional<FaultKind> fleet_kind_of(FaultKind kind) {
    for (const FleetRule& r : kFleetRules) {
        if (r.evidence == kind) {
            return r.fleet;
        }
    }
    return std::nullopt;
}
/// The hold [us] of a common cause of fleet kind `fleet` under `config`.
inline constexpr std::int64_t hold_of(const FleetConfig& config, FaultKind fleet) {
    for (const FleetRule& r : kFleetRules) {
        if (r.fleet == fleet) {
            return config.*r.hold;
        }
    }
    return config.hold_us;
}
static_assert(hold_of(FleetConfig{}, FaultKind::kStationDegraded) == 1000000);
static_assert(hold_of(FleetConfig{}, FaultKind::kStationDown) == 3000000);
static_assert(fleet_kind_of(FaultKind::kStationLost) == FaultKind::kStationDown);
static_assert(fleet_kind_of(FaultKind::kLinkLost) == FaultKind::kRadioDown);
static_assert(fleet_kind_of(FaultKind::kStationNoise) == FaultKind::kStationDegraded);
static_assert(fleet_kind_of(FaultKind::kLinkSilent) == FaultKind::kGatewayDown);
static_assert(hold_of(FleetConfig{}, FaultKind::kGatewayDown) == 3000000);
static_assert(!fleet_kind_of(FaultKind::kScalarFreq),
              "a total outage blames no station: it is no station's evidence");
static_assert(!fleet_kind_of(FaultKind::kStationDown) && !fleet_kind_of(FaultKind::kRadioDown) &&
                  !fleet_kind_of(FaultKind::kStationDegraded) &&
                  !fleet_kind_of(FaultKind::kGatewayDown),
              "a fleet fault is no evidence of itself");
static_assert(!fleet_kind_of(FaultKind::kRunTest),
              "a vehicle's whole sweep channel names no station: it is no station's evidence");

/// One vehicle's part in a common cause: its fault and when the correlator heard of it.
struct FleetEvidence {
    std::string vehicle;
    FaultKind kind;
    std::string channel;
    std::int64_t onset_us;  // host time

    bool operator==(const FleetEvidence&) const = default;
};

/// A common cause raised, grown by a vehicle, or cleared.
struct FleetChange {
    std::int64_t t_us;    // host time
    FaultKind kind;       // the fleet kind (station_down, radio_down, ...)
    std::string subject;  // what the vehicles share: the evidence's channel
    bool active;
    /// Every vehicle it covers, by onset: those whose evidence was active when it was raised or
    /// that joined it later. A cleared change lists what the cause covered.
    std::vector<FleetEvidence> covered;

    bool operator==(const FleetChange&) const = default;
};

/// Faults of several vehicles that one thing in the room explains (docs/fleet.md): at least
/// `min_vehicles` vehicles whose evidence of the same subject started within `window_us` of
/// each other, and is still active `hold_us` after the latest of those onsets, raise the
/// common cause, covering every vehicle whose evidence is active.
///
///   quiet  --(min_vehicles onsets on a subject within window,
///             all still active hold after the latest)----------> raised (covers the active)
///   raised --(another vehicle's onset on the subject)----------> raised (covers it too)
///   raised --(the last active evidence on the subject clears)--> quiet
///
/// A hold that ends between inputs takes effect at its exact instant, on the next call
/// (on_fault or advance_to) at or after it.
///
/// A vehicle that is covered stays covered until the cause clears, even if its own evidence
/// cleared first (it landed, or saw the station again): one thing is down until nobody sees it
/// down. Evidence repeated for a vehicle (two detector services) counts once. Time is host time
/// and must not decrease: vehicles' own clocks are not comparable. Not thread safe.
class FleetCorrelator {
public:
    static constexpr int kMaxVehicles = 128;  // a cause covers at most this many (the wire's)

    explicit FleetCorrelator(const FleetConfig& config) : config_(config) {}

    /// A vehicle's fault of `kind` on `channel` started (active) or cleared at host time t_us.
    /// Kinds that are evidence of no common cause are ignored.
    void on_fault(std::int64_t t_us, std::string_view vehicle, FaultKind kind,
                  std::string_view channel, bool active, std::vector<FleetChange>& out);
    /// Raise the causes whose hold ended by t_us, without new input.
    void advance_to(std::int64_t t_us, std::vector<FleetChange>& out);

    /// Whether a common cause of `kind` on `subject` is raised now.
    [[nodiscard]] bool raised(FaultKind kind, std::string_view subject) const;

private:
    struct Cause {
        FaultKind kind;
        std::string subject;
        std::vector<FleetEvidence> active;   // by onset
        std::vector<FleetEvidence> covered;  // by onset; empty while quiet
    };
    Cause& cause(FaultKind kind, std::string_view subject);
    /// The instant a quiet cause is raised by its active evidence: the latest onset of
    /// min_vehicles within the window, plus the hold; none while too few.
    [[nodiscard]] std::optional<std::int64_t> due(const Cause& c) const;
    void raise_due(Cause& c, std::int64_t t_us, std::vector<FleetChange>& out);

    FleetConfig config_;
    std::vector<Cause> causes_;  // few: one per (kind, subject) ever seen
};

}  // namespace cfguard::core
