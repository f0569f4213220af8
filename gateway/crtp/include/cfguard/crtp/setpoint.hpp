// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <variant>
#include <vector>

#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::crtp {

/// Generic setpoint types (port 7 channel 0, reference §6.2).
enum class SetpointType : std::uint8_t {
    kStop = 0,
    kVelocityWorldLegacy = 1,
    kZDistanceLegacy = 2,
    kCppmEmu = 3,
    kAltHold = 4,
    kHoverLegacy = 5,
    kFullState = 6,
    kPosition = 7,
    kVelocityWorld = 8,
    kZDistance = 9,
    kHover = 10,
    kManual = 11,
};

/// The types made of four floats: velocityWorld (vx, vy, vz m/s, yawrate deg/s), zDistance
/// (roll, pitch deg, yawrate, z m), altHold (roll, pitch, yawrate, vz), hover (vx, vy body,
/// yawrate, z), position (x, y, z m, yaw deg). `yawrate` is always in the modern sign: the
/// legacy types (1, 2, 5) negate it on the wire, and encode/decode do that.
struct FourFloatSetpoint {
    SetpointType type;
    std::array<float, 4> v;
};

/// fullState (type 6): mm, mm/s, mm/s^2 as int16, a compressed quaternion, rates in mrad/s.
struct FullStateSetpoint {
    std::array<std::int16_t, 3> pos_mm;
    std::array<std::int16_t, 3> vel_mmps;
    std::array<std::int16_t, 3> acc_mmps2;
    std::array<float, 4> quat_xyzw;  // after the 32-bit compression round trip
    std::array<std::int16_t, 3> rate_mradps;
};

struct ManualSetpoint {
    float roll;
    float pitch;
    float yawrate;
    std::uint16_t thrust;
    bool rate_mode;
};

struct CppmSetpoint {
    float roll;  // pulse values 1000..2000 on the wire (u16)
    float pitch;
    float yaw;
    float thrust;
    std::vector<std::uint16_t> aux;  // at most 10
};

struct StopSetpoint {};

using Setpoint =
    std::variant<StopSetpoint, FourFloatSetpoint, FullStateSetpoint, ManualSetpoint, CppmSetpoint>;

Result<Packet> encode_setpoint(const Setpoint& s);
/// kUnknownCommand for a type byte above 11 (the firmware treats it as stop).
Result<Setpoint> decode_setpoint(const Packet& p);

/// Channel 1 meta-command NOTIFY_SETPOINT_STOP: hand control back to the HL commander.
Packet notify_setpoint_stop(std::uint32_t remain_valid_ms = 0);

/// The firmware's 32-bit quaternion compression (x, y, z, w): the index of the largest
/// component in bits 31..30, then the others, 10 bits each (sign + 9-bit magnitude scaled by
/// 511 / sqrt(1/2)), in index order.
std::uint32_t compress_quaternion(const std::array<float, 4>& q_xyzw);
std::array<float, 4> decompress_quaternion(std::uint32_t c);

/// Legacy RPYT commander (port 3): roll, pitch (deg), yawrate (deg/s), thrust.
struct RpytSetpoint {
    float roll;
    float pitch;
    float yawrate;
    std::uint16_t thrust;
};
Packet encode_rpyt(const RpytSetpoint& s);
Result<RpytSetpoint> decode_rpyt(const Packet& p);

}  // namespace cfguard::gateway::crtp
