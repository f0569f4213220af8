// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "cfguard/core/detector_config.hpp"

namespace cfguard::core {

/// The first thing wrong with a config text: a JSON pointer (RFC 6901, "" for the document or a
/// syntax error) and a sentence saying why.
struct ConfigError {
    std::string pointer;
    std::string reason;
};

struct DetectorConfigResult {
    std::optional<DetectorConfig> config;
    ConfigError error;  // meaningful when config is empty
};

/// Parses config/detectors.json. Every section is optional and takes the defaults of
/// default_detector_config() when absent; a present section is validated strictly: unknown keys,
/// wrong types and out-of-range values are errors. The schema beside the default file documents
/// the same rules. Never throws.
DetectorConfigResult parse_detector_config(std::string_view text);

/// "/a/b" with RFC 6901 escaping of the last token.
std::string json_pointer_append(const std::string& base, std::string_view token);

}  // namespace cfguard::core
