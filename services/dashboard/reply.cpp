// SPDX-License-Identifier: Apache-2.0
#include "reply.hpp"

#include <nlohmann/json.hpp>

namespace cfguard::dash {

std::string error_body(std::string_view text) {
    return nlohmann::json{{"error", text}}.dump(-1, ' ', false,
                                                nlohmann::json::error_handler_t::replace);
}

}  // namespace cfguard::dash
