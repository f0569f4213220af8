// SPDX-License-Identifier: Apache-2.0
#include "request_guard.hpp"

#include <algorithm>
#include <array>
#include <cctype>

namespace cfguard::dash {

namespace {

bool same_text(std::string_view a, std::string_view b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
               return std::tolower(static_cast<unsigned char>(x)) ==
                      std::tolower(static_cast<unsigned char>(y));
           });
}

/// The name of "name:port", "[v6]:port", "name" or "[v6]".
std::string_view name_of(std::string_view host) {
    if (!host.empty() && host.front() == '[') {
        const auto close = host.find(']');
        return close == std::string_view::npos ? host : host.substr(0, close + 1);
    }
    const auto colon = host.rfind(':');
    return colon == std::string_view::npos ? host : host.substr(0, colon);
}

bool loopback_bind(std::string_view bind) { return bind.substr(0, 4) == "127." || bind == "::1"; }

}  // namespace

bool host_allowed(std::string_view host, std::string_view bind) {
    if (!loopback_bind(bind)) {
        return true;
    }
    constexpr std::array<std::string_view, 3> kLoopback{"localhost", "127.0.0.1", "[::1]"};
    const std::string_view name = name_of(host);
    return std::any_of(kLoopback.begin(), kLoopback.end(),
                       [&](std::string_view n) { return same_text(name, n); }) ||
           (name.substr(0, 4) == "127." && name == bind);
}

bool origin_allowed(std::string_view origin, std::string_view host) {
    if (origin.empty()) {
        return true;
    }
    for (const std::string_view scheme : {"http://", "https://"}) {
        if (origin.substr(0, scheme.size()) == scheme) {
            return same_text(origin.substr(scheme.size()), host);
        }
    }
    return false;
}

}  // namespace cfguard::dash
