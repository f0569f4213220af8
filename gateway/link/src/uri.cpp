// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cctype>
#include <charconv>
#include <string>

#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {

namespace {
template <typename T>
bool number(std::string_view s, T& out, int base = 10) {
    if (s.empty()) {
        return false;
    }
    const auto* end = s.data() + s.size();
    const auto r = std::from_chars(s.data(), end, out, base);
    return r.ec == std::errc{} && r.ptr == end;
}
}  // namespace

std::variant<LinkUri, std::string> parse_uri(std::string_view uri) {
    LinkUri u;
    const auto sep = uri.find("://");
    if (sep == std::string_view::npos) {
        return "link URI '" + std::string(uri) + "' has no scheme (udp://HOST:PORT or radio://...)";
    }
    const std::string_view scheme = uri.substr(0, sep);
    std::string_view rest = uri.substr(sep + 3);
    if (scheme == "udp") {
        u.scheme = LinkUri::Scheme::kUdp;
        const auto colon = rest.rfind(':');
        if (colon == std::string_view::npos || colon == 0) {
            return "udp link URI needs HOST:PORT, got '" + std::string(rest) + "'";
        }
        u.host = std::string(rest.substr(0, colon));
        unsigned port = 0;
        if (!number(rest.substr(colon + 1), port) || port == 0 || port > 65535) {
            return "udp link port must be 1..65535, got '" + std::string(rest.substr(colon + 1)) +
                   "'";
        }
        u.port = static_cast<std::uint16_t>(port);
        return u;
    }
    if (scheme != "radio") {
        return "unknown link scheme '" + std::string(scheme) + "' (udp or radio)";
    }
    u.scheme = LinkUri::Scheme::kRadio;
    const auto q = rest.find('?');
    std::string_view query = q == std::string_view::npos ? std::string_view{} : rest.substr(q + 1);
    rest = rest.substr(0, q);
    std::string_view parts[4];
    std::size_t n = 0;
    while (!rest.empty() && n < 4) {
        const auto slash = rest.find('/');
        parts[n++] = rest.substr(0, slash);
        rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash + 1);
    }
    if (n < 1 || !rest.empty()) {
        return "radio link URI is radio://DONGLE/CHANNEL/RATE/ADDRESS, got '" + std::string(uri) +
               "'";
    }
    // cflib: fewer than 10 digits is an index, anything else a serial number.
    if (parts[0].size() < 10 && number(parts[0], u.dongle)) {
        if (u.dongle < 0 || u.dongle > 15) {
            return "radio dongle must be 0..15 or a serial number, got '" + std::string(parts[0]) +
                   "'";
        }
    } else if (!parts[0].empty() && std::all_of(parts[0].begin(), parts[0].end(), [](char c) {
                   return std::isxdigit(static_cast<unsigned char>(c));
               })) {
        u.serial = std::string(parts[0]);
        std::transform(u.serial.begin(), u.serial.end(), u.serial.begin(),
                       [](char c) { return static_cast<char>(std::toupper(c)); });
    } else {
        return "radio dongle must be 0..15 or a serial number, got '" + std::string(parts[0]) + "'";
    }
    u.channel = 2;  // cflib's default when the URI names none
    if (n > 1 && (!number(parts[1], u.channel) || u.channel < 0 || u.channel > 125)) {
        return "radio channel must be 0..125, got '" + std::string(parts[1]) + "'";
    }
    if (n > 2) {
        if (parts[2] == "250K") {
            u.rate = LinkUri::DataRate::k250K;
        } else if (parts[2] == "1M") {
            u.rate = LinkUri::DataRate::k1M;
        } else if (parts[2] == "2M") {
            u.rate = LinkUri::DataRate::k2M;
        } else {
            return "radio data rate must be 250K, 1M or 2M, got '" + std::string(parts[2]) + "'";
        }
    }
    if (n > 3 && (parts[3].size() > 10 || !number(parts[3], u.address, 16))) {
        return "radio address must be up to 10 hex digits (40 bits), got '" +
               std::string(parts[3]) + "'";
    }
    while (!query.empty()) {
        const auto amp = query.find('&');
        const std::string_view kv = query.substr(0, amp);
        const auto eq = kv.find('=');
        const std::string_view key = kv.substr(0, eq);
        const std::string_view value = eq == std::string_view::npos ? "" : kv.substr(eq + 1);
        const bool flag = value == "0" || value == "1";
        if (key == "safelink" && flag) {
            u.safelink = value == "1" ? LinkUri::Safelink::kOn : LinkUri::Safelink::kOff;
        } else if (key == "autoping" && flag) {
            u.autoping = value == "1";
        } else if (key == "ackfilter" && flag) {
            u.ackfilter = value == "1";
        } else if (key == "rate_limit") {
            int pps = 0;
            if (!number(value, pps) || pps < 1 || pps > 10000) {
                return "radio rate_limit must be 1..10000 packets/s, got '" + std::string(value) +
                       "'";
            }
            u.rate_limit = pps;
        } else if (!kv.empty()) {
            return "unknown radio link option '" + std::string(kv) +
                   "' (safelink=0|1, autoping=0|1, ackfilter=0|1, rate_limit=N)";
        }
        query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    }
    return u;
}

}  // namespace cfguard::gateway::link
