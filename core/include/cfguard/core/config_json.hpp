// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/detector_config.hpp"
#include "cfguard/core/drag_observer.hpp"
#include "cfguard/core/fleet_correlator.hpp"
#include "cfguard/core/room_maker.hpp"
#include "cfguard/core/unbalance_ekf.hpp"

namespace cfguard::core {

/// The first thing wrong with a config text: a JSON pointer (RFC 6901, "" for the document or a
/// syntax error) and a sentence saying why.
struct ConfigError {
    std::string pointer;
    std::string reason;
};

/// Everything one cfguard config file (config/detectors.json) sets.
struct Config {
    DetectorConfig detect;      // sections residual, outage, deck, user_rules
    ArbiterConfig arbiter;      // section arbiter
    UnbalanceConfig unbalance;  // section unbalance
    // Section arbiter.velocity_observer, where a lab writes it beside the plans it corrects; read
    // by whoever executes a plan (the gateway, the closed loop), not by the arbiter.
    DragObserverConfig velocity_observer;
    // Section arbiter.fleet: the common causes the arbiter correlates (docs/fleet.md).
    FleetConfig fleet;
    // Section arbiter.make_room: neighbours that hold while a vehicle falls (docs/fleet.md).
    RoomConfig room;

    bool operator==(const Config&) const = default;
};

/// The documented defaults of every section.
Config default_config();

struct ConfigResult {
    std::optional<Config> config;
    ConfigError error;  // meaningful when config is empty
};

/// Parses a config file. Every section is optional and takes the defaults of default_config()
/// when absent; a present section is validated strictly: unknown keys, wrong types and
/// out-of-range values are errors. The schema beside the default file documents the same
/// rules. Never throws.
ConfigResult parse_config(std::string_view text);

/// "/a/b" with RFC 6901 escaping of the last token.
std::string json_pointer_append(const std::string& base, std::string_view token);

}  // namespace cfguard::core
