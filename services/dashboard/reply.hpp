// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <string_view>

namespace cfguard::dash {

/// An HTTP answer: status code and a JSON body.
struct Reply {
    int status = 200;
    std::string body;
};

/// {"error": TEXT}, the body of every refusal the dashboard gives (bytes that are not UTF-8
/// replaced, never an exception).
std::string error_body(std::string_view text);

}  // namespace cfguard::dash
