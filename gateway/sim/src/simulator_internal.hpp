// SPDX-License-Identifier: Apache-2.0
// What the parts of Simulator (simulator*.cpp) share.
#pragma once

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <ostream>

namespace cfguard::gateway::sim::detail {

// Deterministic text: fixed formats, no locale; the compiler checks the arguments.
__attribute__((format(printf, 2, 3))) inline void emit(std::ostream& out, const char* format, ...) {
    char buf[512];
    va_list args;
    va_start(args, format);
    const int n = std::vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    out.write(buf, std::clamp(n, 0, static_cast<int>(sizeof buf) - 1));
}

}  // namespace cfguard::gateway::sim::detail
