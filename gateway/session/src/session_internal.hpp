// SPDX-License-Identifier: Apache-2.0
// What the parts of Session (session*.cpp, toc_cache.cpp) share.
#pragma once

#include <cstdio>
#include <string>

#include "cfguard/session/session.hpp"

namespace cfguard::gateway::session::detail {

using crtp::Packet;
using crtp::Port;

inline bool on(const Packet& p, Port port, std::uint8_t channel) {
    return p.port() == static_cast<std::uint8_t>(port) && p.channel() == channel;
}

inline std::string hex8(std::uint32_t v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08x", v);
    return buf;
}

inline std::string error_name(crtp::Error e) {
    return std::string(crtp::kErrorNames[static_cast<std::size_t>(e)]);
}

inline const char* errno_text(crtp::LogErrno e) {
    switch (e) {
        case crtp::LogErrno::kOk:
            return "ok";
        case crtp::LogErrno::kNoEntry:
            return "no such block or variable (ENOENT)";
        case crtp::LogErrno::kTooBig:
            return "block too big: values exceed 26 bytes (E2BIG)";
        case crtp::LogErrno::kNoExec:
            return "command not supported (ENOEXEC)";
        case crtp::LogErrno::kNoMemory:
            return "out of log blocks or operations (ENOMEM)";
        case crtp::LogErrno::kExists:
            return "block id in use (EEXIST)";
    }
    return "unknown errno";
}

}  // namespace cfguard::gateway::session::detail
