// SPDX-License-Identifier: Apache-2.0
#pragma once

// What every cfguard program shares, DDS or not: the stop flag its signals set and its
// configuration file. The DDS services' start-up on top of it is service.hpp.

#include <atomic>
#include <string>
#include <variant>

#include "cfguard/core/config_json.hpp"

namespace cfguard::svc {

/// SIGINT and SIGTERM set the flag; programs stop their loops and shut down in order.
void install_stop_handlers();
const std::atomic<bool>& stop_requested();

/// Reads and validates a config file (empty path: defaults); on failure the message names the
/// file, the JSON pointer and the reason.
std::variant<core::Config, std::string> load_config(const std::string& path);

}  // namespace cfguard::svc
