// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: any bytes as the JSON text cfguard reads from users: the whole input as a
// detectors config (config/detectors.json's loader), and each of its lines as a JSON line of
// `cfguard detect` / `arbitrate` / `unbalance`. Either is accepted or refused with an error;
// nothing else may happen, and what is accepted keeps the ranges the readers promise.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "cfguard/core/config_json.hpp"
#include "jsonl_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto config = cfguard::core::parse_config(text);
    if (!config.config && config.error.reason.empty()) {
        __builtin_trap();  // a refusal says why
    }
    if (config.config) {
        const auto& d = config.config->detect;
        if (!(d.deck.stuck_timeout_s >= 0.1 && d.deck.stuck_timeout_s <= 60.0) ||
            d.outage.timeout_us <= 0) {
            __builtin_trap();
        }
    }
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t end = std::min(text.find('\n', start), text.size());
        cfguard::svc::InputRecord r;
        std::string detail;
        const auto e = cfguard::svc::parse_input_line(text.substr(start, end - start), r, detail);
        if (e == cfguard::svc::InputError::kNone && r.stations_fresh && *r.stations_fresh > 3) {
            __builtin_trap();
        }
        start = end + 1;
    }
    return 0;
}
