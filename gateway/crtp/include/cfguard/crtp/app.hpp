// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "cfguard/core/fault_kind.hpp"
#include "cfguard/core/plan.hpp"
#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::crtp {

/// cfguard's own messages between the gateway and firmware with the thesis' supervisor
/// extension, on the platform port's app channel (port 13, channel 2). Byte layouts and
/// versioning: docs/protocol.md. Every message: [0xC0 | version][type] ... [CRC-8].
inline constexpr std::uint8_t kAppVersion = 1;
/// The high nibble of every message's first byte.
inline constexpr std::uint8_t kAppMagic = 0xC0;
inline constexpr std::uint8_t kAppChannel = 2;

enum class AppMessage : std::uint8_t {
    kOverride = 1,
    kOverrideAck = 2,
    kInnovationBatch = 3,
    kOverrideSetpoints = 4,  // from extension revision 2 (cfguard.ext >= 2)
};
/// The `cfguard.ext` revision from which a vehicle takes kOverrideSetpoints.
inline constexpr std::uint8_t kExtensionWithSetpoints = 2;

/// Fault kinds on the wire (the arbiter's reason): core::FaultKind's codes.
enum class WireReason : std::uint8_t {
    kRunTest = 0,
    kScalarFreq = 1,
    kOw = 2,
    kUser = 3,
    kUnbalance = 4,
    kDetectorLost = 5,
    kTumble = 6,
    kOther = 255,
};
/// The code of a fault kind's name (core::kFaultKindNames); kOther for any other name.
WireReason wire_reason(std::string_view kind);
/// The fault kind a wire reason stands for ("other" for kOther and unknown codes).
std::string_view wire_reason_kind(WireReason r);

/// An override: the arbiter's decision for the vehicle's supervisor.
struct Override {
    std::uint16_t sequence;
    core::Action action;
    WireReason reason;
    std::uint16_t levelout_timeout_ms;
    std::uint16_t descent_timeout_ms;
    core::Setpoints levelout;  // at most 3 axes each (Algorithm 4 never sets more)
    core::Setpoints descent;
};

/// New setpoints (axes, modes, values) for the running override `sequence`, whose phases and
/// timeouts stay: the gateway's velocity correction during an outage (docs/arbiter.md). Not
/// acked: it is re-sent at 20 Hz, and a vehicle not running that sequence ignores it.
struct OverrideSetpoints {
    std::uint16_t sequence;
    core::Setpoints levelout;
    core::Setpoints descent;
};

enum class AckStatus : std::uint8_t { kDelivered = 0, kRejected = 1, kUnsupported = 2 };
struct OverrideAck {
    std::uint16_t sequence;
    AckStatus status;
    std::uint8_t supervisor_state;
};

/// One scalar EKF update as the innovation stream carries it.
enum class WireChannel : std::uint8_t { kSweep = 0, kHeading = 1, kPosition = 2, kOther = 3 };
struct InnovationSample {
    WireChannel channel;
    std::uint8_t sensor;       // 0..3
    std::uint8_t basestation;  // 0..3
    bool accepted;
    std::uint32_t t_ms;  // vehicle time
    float nis;           // FP16 on the wire
};
/// A batch: up to kInnovationsPerPacket updates within 255 ms of the first.
inline constexpr std::size_t kInnovationsPerPacket = 5;
struct InnovationBatch {
    std::vector<InnovationSample> samples;
};

/// CRC-8 (polynomial 0x07, init 0) over the message bytes before the CRC.
std::uint8_t crc8(std::span<const std::uint8_t> bytes);

Result<Packet> encode_override(const Override& o);
Result<Override> decode_override(const Packet& p);
Result<Packet> encode_override_setpoints(const OverrideSetpoints& o);
Result<OverrideSetpoints> decode_override_setpoints(const Packet& p);
Packet encode_override_ack(const OverrideAck& a);
Result<OverrideAck> decode_override_ack(const Packet& p);
/// kTooLong beyond kInnovationsPerPacket samples or a time span over 255 ms.
Result<Packet> encode_innovations(const InnovationBatch& b);
Result<InnovationBatch> decode_innovations(const Packet& p);
/// Splits updates (in time order) into as few batches as the format allows.
std::vector<InnovationBatch> batch_innovations(const std::vector<InnovationSample>& samples);

}  // namespace cfguard::gateway::crtp
