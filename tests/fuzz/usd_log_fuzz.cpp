// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: any bytes, as a uSD-card log file, through the decoder: the header, then
// every record until the end or the damage.
#include <cstddef>
#include <cstdint>
#include <span>

#include "cfguard/core/usd_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    cfguard::core::UsdLogError error;
    auto log = cfguard::core::UsdLog::open(std::span<const std::uint8_t>(data, size), error);
    if (!log) {
        return 0;
    }
    cfguard::core::UsdRecord r;
    std::size_t last = 0;
    while (log->next(r)) {
        // Records advance and stay inside the file.
        if (r.offset < last || r.offset >= size || r.event >= log->events().size()) {
            __builtin_trap();
        }
        last = r.offset + 1;
    }
    static_cast<void>(log->crc_ok());
    return 0;
}
