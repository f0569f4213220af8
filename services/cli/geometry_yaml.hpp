// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <variant>

#include "cfguard/core/host_estimator.hpp"

namespace cfguard::svc {

/// Reads a Lighthouse system configuration as the official client saves it
/// (`type: lighthouse_system_configuration`, `systemType: 2`): `geos` (per base station id:
/// `origin` [m], `rotation` 3 rows, rotor frame -> world) and `calibs` (per id: `sweeps`, two
/// of phase, tilt, curve, gibmag, gibphase, ogeemag, ogeephase). A station without `calibs` is
/// ideal. On error the message names the file, the key path and the reason.
std::variant<core::HostEstimator::Stations, std::string> load_geometry(const std::string& path);

/// The same from YAML text; `name` is the file named in errors.
std::variant<core::HostEstimator::Stations, std::string> parse_geometry(const std::string& text,
                                                                        const std::string& name);

}  // namespace cfguard::svc
