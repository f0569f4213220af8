// SPDX-License-Identifier: Apache-2.0
// What the parts of CrtpVehicle (crtp_vehicle*.cpp) share: the firmware's type bytes, the
// reply helper, and the TOC and param tables the constructor builds.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <numbers>
#include <vector>

#include "cfguard/sim/crtp_vehicle.hpp"

namespace cfguard::gateway::sim::detail {

using crtp::ByteReader;
using crtp::ByteWriter;
using crtp::LogType;
using crtp::Packet;
using crtp::Port;

inline constexpr double kRad2Deg = 180.0 / std::numbers::pi;
/// An error code as the firmware's log and param replies carry it (errno values, reference §3),
/// in the codec's vocabulary.
inline constexpr std::uint8_t code(crtp::LogErrno e) { return static_cast<std::uint8_t>(e); }
using crtp::LogErrno;
inline constexpr std::uint8_t kReadOnly = 0x40;
inline constexpr std::size_t kMaxBlockBytes = 26;  // 30 minus block id and 24-bit timestamp
inline constexpr std::int64_t kInnovationFlushMs = 20;
inline constexpr std::int64_t kEstopWatchdogMs = 1000;
// Param type bytes (reference §4).
inline constexpr std::uint8_t kU8 = 0x08;
inline constexpr std::uint8_t kU16 = 0x09;
inline constexpr std::uint8_t kU32 = 0x0A;
inline constexpr std::uint8_t kFloat = 0x06;

inline Packet reply(Port port, std::uint8_t channel, const ByteWriter& w) {
    return std::get<Packet>(w.packet(port, channel));  // every reply here is well under 30 bytes
}

inline Packet reply(Port port, std::uint8_t channel, std::initializer_list<std::uint8_t> bytes) {
    ByteWriter w;
    for (const auto b : bytes) {
        w.u8(b);
    }
    return reply(port, channel, w);
}

/// The log TOC: every variable the simulated firmware logs, in TOC order (the extension's only
/// with it).
std::vector<CrtpVehicle::LogVariable> make_log_toc(const CrtpVehicleOptions& o,
                                                   const Simulator& sim);
/// The params, in TOC order.
std::vector<CrtpVehicle::Param> make_params(const CrtpVehicleOptions& o);
/// The TOC fingerprints (reference §3.2).
std::uint32_t log_toc_crc(const std::vector<CrtpVehicle::LogVariable>& toc);
std::uint32_t param_toc_crc(const std::vector<CrtpVehicle::Param>& params);

}  // namespace cfguard::gateway::sim::detail
