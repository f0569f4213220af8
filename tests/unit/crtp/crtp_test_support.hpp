// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the CRTP tests.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <initializer_list>
#include <vector>

#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::crtp::testing {

/// The value of a result that must hold one (a failed expectation otherwise).
template <typename T>
T ok(const Result<T>& r) {
    EXPECT_TRUE(std::holds_alternative<T>(r))
        << "error " << kErrorNames[static_cast<std::size_t>(std::get<Error>(r))];
    return std::holds_alternative<T>(r) ? std::get<T>(r) : T{};
}

/// The error of a result that must be one.
template <typename T>
Error err(const Result<T>& r) {
    EXPECT_TRUE(std::holds_alternative<Error>(r));
    return std::holds_alternative<Error>(r) ? std::get<Error>(r) : Error::kEmpty;
}

/// A packet from its wire bytes (header first).
inline Packet pkt(std::initializer_list<std::uint8_t> bytes) {
    const std::vector<std::uint8_t> v(bytes);
    return ok(Packet::parse(v));
}

/// The wire bytes of a packet.
inline std::vector<std::uint8_t> bytes_of(const Packet& p) {
    std::array<std::uint8_t, Packet::kMaxPayload + 1> out{};
    const auto n = p.serialize(out);
    return {out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n)};
}

}  // namespace cfguard::gateway::crtp::testing
