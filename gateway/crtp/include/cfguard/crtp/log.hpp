// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::crtp {

/// Log variable types (reference §3.1).
enum class LogType : std::uint8_t {
    kUint8 = 1,
    kUint16 = 2,
    kUint32 = 3,
    kInt8 = 4,
    kInt16 = 5,
    kInt32 = 6,
    kFloat = 7,
    kFp16 = 8,
};
/// Bytes of a value of `t` on the wire; 0 for a code that is not a log type.
std::size_t log_type_size(std::uint8_t t);

/// IEEE 754 half precision <-> float (the firmware's FP16 log type).
float half_to_float(std::uint16_t h);
std::uint16_t float_to_half(float f);

// ---- TOC, channel 0 (v2 commands only: v1 is gone in 2026.04+) ----
struct TocInfo {
    std::uint16_t count;
    std::uint32_t crc;
    std::uint8_t max_blocks;
    std::uint8_t max_ops;
};
struct TocItem {
    std::uint16_t id;
    LogType type;
    std::string group;
    std::string name;
};

Packet toc_info_request();                  // [0x03]
Packet toc_item_request(std::uint16_t id);  // [0x02, id]
Result<TocInfo> decode_toc_info(const Packet& p);
/// nullopt item: the vehicle's reply for an id beyond the TOC ([0x02] alone).
Result<std::optional<TocItem>> decode_toc_item(const Packet& p);

/// The vehicle's side, for whoever answers from a TOC it holds (the simulator, the gateway's
/// relay): [0x03, count u16, crc u32, maxBlocks, maxOps].
Packet toc_info_reply(const TocInfo& info);
/// [0x02, id u16, type, group\0, name\0] on the TOC channel of `port` (the log and the param
/// TOC items share the layout; `type` is the TOC's type byte); kTooLong for names over 26
/// bytes together, kBadName for an empty one.
Result<Packet> toc_item_reply(Port port, std::uint16_t id, std::uint8_t type,
                              std::string_view group, std::string_view name);
/// [0x02] alone: the reply for an id beyond the TOC.
Packet toc_item_absent(Port port);

// ---- control, channel 1 ----
/// errno replies of the log control channel (reference §3.3).
enum class LogErrno : std::uint8_t {
    kOk = 0,
    kNoEntry = 2,    // ENOENT
    kTooBig = 7,     // E2BIG
    kNoExec = 8,     // ENOEXEC
    kNoMemory = 12,  // ENOMEM
    kExists = 17,    // EEXIST
};
enum class LogCommand : std::uint8_t {
    kCreateBlock = 0,  // v1 (8-bit variable ids), gone in 2026.04+; a client may still send it
    kAppendBlock = 1,  // v1
    kDeleteBlock = 2,
    kStartBlock = 3,
    kStopBlock = 4,
    kReset = 5,
    kCreateBlockV2 = 6,
    kAppendBlockV2 = 7,
    kStartBlockV2 = 8,
};
struct LogVariable {
    LogType fetch_as;
    LogType stored_as;  // from the TOC
    std::uint16_t id;
};
struct ControlReply {
    LogCommand command;
    std::uint8_t block_id;
    LogErrno result;
};

/// The values of a block must fit 26 bytes (reference §3.3): kTooLong otherwise.
Result<Packet> create_block(std::uint8_t block_id, const std::vector<LogVariable>& vars);
Result<Packet> append_block(std::uint8_t block_id, const std::vector<LogVariable>& vars,
                            std::size_t bytes_already);
/// Legacy start: period in 10 ms units, 10..2550 ms (what cflib sends); kBadValue outside.
Result<Packet> start_block(std::uint8_t block_id, std::uint32_t period_ms);
/// v2 start: period in ms (0 = one sample).
Packet start_block_v2(std::uint8_t block_id, std::uint16_t period_ms);
Packet stop_block(std::uint8_t block_id);
Packet delete_block(std::uint8_t block_id);
Packet reset_log();
Result<ControlReply> decode_control_reply(const Packet& p);

// ---- data, channel 2 ----
struct LogData {
    std::uint8_t block_id;
    std::uint32_t timestamp_ms;  // 24-bit tick, wraps at 2^24 ms
    std::vector<double> values;
};
/// The block id of a data packet, to find its layout.
Result<std::uint8_t> log_data_block(const Packet& p);
/// Decodes a data packet against the block's "fetch as" types, in block order.
Result<LogData> decode_log_data(const Packet& p, const std::vector<LogType>& layout);
/// The simulator's side: a data packet for the values (converted to each type).
Result<Packet> encode_log_data(std::uint8_t block_id, std::uint32_t timestamp_ms,
                               const std::vector<LogType>& layout,
                               const std::vector<double>& values);

}  // namespace cfguard::gateway::crtp
