// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace cfguard::core {

namespace detail {
constexpr std::array<std::uint32_t, 256> make_crc32_table() {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
        std::uint32_t c = i;
        for (int k = 0; k < 8; ++k) {
            c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1U) : c >> 1U;
        }
        t[i] = c;
    }
    return t;
}
inline constexpr auto kCrc32Table = make_crc32_table();
}  // namespace detail

/// CRC-32 as zlib and the Crazyflie firmware's crc32.c compute it (reflected, polynomial
/// 0xEDB88320, initial and final XOR 0xFFFFFFFF), continued from `crc`: the uSD log's check,
/// the TOC CRCs and the deck memories' header and TLV checks.
constexpr std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) {
    crc = ~crc;
    for (const std::uint8_t b : data) {
        crc = detail::kCrc32Table[(crc ^ b) & 0xFFU] ^ (crc >> 8U);
    }
    return ~crc;
}

}  // namespace cfguard::core
