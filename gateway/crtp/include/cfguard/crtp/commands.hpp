// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/crtp/packet.hpp"

namespace cfguard::gateway::crtp {

// ---- link (port 15), reference §1.3 ----
/// cflib's 10 Hz latency ping on the echo channel: [0x00, float64 time].
Packet link_ping(double host_time_s);
/// The time of an echoed ping; kUnknownCommand for other echo traffic.
Result<double> decode_link_ping(const Packet& p);
Packet link_source_request();
/// The source channel's 30-byte "Bitcraze Crazyflie" reply, as text without the NULs.
Result<std::string> decode_link_source(const Packet& p);

// ---- platform (port 13), reference §6.7 ----
Packet protocol_version_request();  // ch1 [0x00]
Packet firmware_version_request();  // ch1 [0x01]
Packet device_type_request();       // ch1 [0x02]
Result<std::int32_t> decode_protocol_version(const Packet& p);
Result<std::string> decode_firmware_version(const Packet& p);  // ASCII, no NUL
Result<std::string> decode_device_type(const Packet& p);       // "CF2.1", "CF20", ...

// ---- params (port 2), reference §4 ----
/// The param type byte: bits 1..0 size (1, 2, 4, 8 bytes), bit 2 float, bit 3 unsigned; flags
/// 0x10 extended, 0x20 core, 0x40 read-only.
struct ParamType {
    std::uint8_t code;
    [[nodiscard]] std::size_t size() const { return std::size_t{1} << (code & 0x03); }
    [[nodiscard]] bool is_float() const { return (code & 0x04) != 0; }
    [[nodiscard]] bool is_unsigned() const { return (code & 0x08) != 0; }
    [[nodiscard]] bool read_only() const { return (code & 0x40) != 0; }
    [[nodiscard]] bool extended() const { return (code & 0x10) != 0; }
};
/// One value in the type's wire form (little-endian; FP16 for 2-byte floats): false when it
/// does not fit the type (out of range, not finite, 64-bit ints) or the writer is full.
bool write_param_value(ByteWriter& w, ParamType t, double v);
std::optional<double> read_param_value(ByteReader& r, ParamType t);

struct ParamTocInfo {
    std::uint16_t count;
    std::uint32_t crc;
};
struct ParamTocItem {
    std::uint16_t id;
    ParamType type;
    std::string group;
    std::string name;
};
Packet param_toc_info_request();
Packet param_toc_item_request(std::uint16_t id);
Result<ParamTocInfo> decode_param_toc_info(const Packet& p);
/// The vehicle's side: [0x03, count u16, crc u32] (items: toc_item_reply in log.hpp).
Packet param_toc_info_reply(const ParamTocInfo& info);
Result<std::optional<ParamTocItem>> decode_param_toc_item(const Packet& p);

/// A param value as a double, encoded and decoded by its type (int, unsigned, float, FP16).
Packet param_read_request(std::uint16_t id);
Result<Packet> param_write_request(std::uint16_t id, ParamType type, double value);
struct ParamValue {
    std::uint16_t id;
    std::uint8_t status;  // 0 OK, 2 ENOENT (then no value)
    std::optional<double> value;
};
/// Read replies ([id, status, value]); the value is decoded with the item's type.
Result<ParamValue> decode_param_read(const Packet& p, ParamType type);
/// Write acks echo the request ([id, value]) or report ENOENT ([id, 2]).
Result<ParamValue> decode_param_write_ack(const Packet& p, ParamType type);
/// MISC VALUE_UPDATED push: [0x01, id, value].
Result<ParamValue> decode_param_value_updated(const Packet& p, ParamType type);
/// MISC SET_BY_NAME: [0x00, group\0, name\0, type, value] and its reply's result (errno).
Result<Packet> param_set_by_name(const std::string& group, const std::string& name, ParamType type,
                                 double value);
Result<std::uint8_t> decode_param_set_by_name_reply(const Packet& p);

// ---- high-level commander (port 8), reference §6.4 ----
Packet hl_takeoff(float height_m, float yaw_rad, bool use_current_yaw, float duration_s,
                  std::uint8_t group = 0);  // TAKEOFF_2
Packet hl_land(float height_m, float yaw_rad, bool use_current_yaw, float duration_s,
               std::uint8_t group = 0);  // LAND_2
Packet hl_stop(std::uint8_t group = 0);
Packet hl_go_to(float x, float y, float z, float yaw_rad, float duration_s, bool relative,
                bool linear = false, std::uint8_t group = 0);  // GO_TO_2, protocol >= 8
/// GO_TO (4), the only go-to below protocol 8 (GO_TO_2 came with 8, firmware 2024.09; GO_TO is
/// deprecated since and still answered).
Packet hl_go_to_v1(float x, float y, float z, float yaw_rad, float duration_s, bool relative,
                   std::uint8_t group = 0);
/// A high-level commander request as the firmware reads it: the commands cflib sends
/// (TAKEOFF_2, LAND_2, STOP, GO_TO_2, and GO_TO as kGoTo with linear false). Other command bytes
/// are kUnknownCommand (the firmware answers them ENOEXEC); a non-finite number is kBadValue.
struct HlCommand {
    enum class Kind : std::uint8_t { kTakeoff = 7, kLand = 8, kStop = 3, kGoTo = 12 };
    Kind kind = Kind::kStop;
    std::uint8_t group = 0;
    float x = 0.0f, y = 0.0f, z = 0.0f;  // go-to target; takeoff/land height in z
    float yaw_rad = 0.0f;
    bool use_current_yaw = false;  // takeoff/land
    bool relative = false;         // go-to
    bool linear = false;           // go-to
    float duration_s = 0.0f;
};
Result<HlCommand> decode_hl_command(const Packet& p);
struct HlReply {
    std::uint8_t command;
    std::uint8_t result;  // 0 OK, 1 planner refused, 8 ENOEXEC, 16 EBUSY
};
Result<HlReply> decode_hl_reply(const Packet& p);

// ---- localization (port 6), reference §6.5: the pre-protocol-12 e-stop path ----
Packet loc_emergency_stop();           // generic type 3
Packet loc_emergency_stop_watchdog();  // generic type 4
Packet loc_ext_position(float x, float y, float z);

// ---- supervisor (port 9), protocol >= 12, reference §6.6 ----
Packet sup_arm(bool arm);              // ch1 [0x01, doArm]
Packet sup_recover();                  // ch1 [0x02]
Packet sup_emergency_stop();           // ch1 [0x03], latches until reboot
Packet sup_emergency_stop_watchdog();  // ch1 [0x04], then one at least every 1000 ms
Packet sup_state_request();            // ch0 [0x0C]
struct SupCommandReply {
    std::uint8_t command;  // without the 0x80 bit
    bool success;
    bool state;  // isArmed (arm) or !isCrashed (recover)
};
Result<SupCommandReply> decode_sup_command_reply(const Packet& p);
/// The supervisor state bitfield (reference §6.6, the firmware's supervisor.c): the [0x0C]
/// answer and the log variable supervisor.info carry the same bits. The one copy of the layout
/// for the gateway, which reads it, and the simulator, which writes it.
namespace supervisor_info {
inline constexpr std::uint16_t kCanBeArmed = 1u << 0;
inline constexpr std::uint16_t kIsArmed = 1u << 1;
inline constexpr std::uint16_t kAutoArm = 1u << 2;
inline constexpr std::uint16_t kCanFly = 1u << 3;
inline constexpr std::uint16_t kIsFlying = 1u << 4;
inline constexpr std::uint16_t kIsTumbled = 1u << 5;
inline constexpr std::uint16_t kIsLocked = 1u << 6;
inline constexpr std::uint16_t kIsCrashed = 1u << 7;
inline constexpr std::uint16_t kHlFlying = 1u << 8;
inline constexpr std::uint16_t kHlFinished = 1u << 9;
inline constexpr std::uint16_t kHlDisabled = 1u << 10;
inline constexpr std::uint16_t kDeckFault = 1u << 11;
}  // namespace supervisor_info

struct SupervisorBits {
    std::uint16_t bits;
    [[nodiscard]] bool can_be_armed() const { return has(supervisor_info::kCanBeArmed); }
    [[nodiscard]] bool armed() const { return has(supervisor_info::kIsArmed); }
    [[nodiscard]] bool can_fly() const { return has(supervisor_info::kCanFly); }
    [[nodiscard]] bool flying() const { return has(supervisor_info::kIsFlying); }
    [[nodiscard]] bool tumbled() const { return has(supervisor_info::kIsTumbled); }
    [[nodiscard]] bool locked() const { return has(supervisor_info::kIsLocked); }
    [[nodiscard]] bool crashed() const { return has(supervisor_info::kIsCrashed); }
    [[nodiscard]] bool deck_fault() const { return has(supervisor_info::kDeckFault); }
    [[nodiscard]] bool has(std::uint16_t bit) const { return (bits & bit) != 0; }
};
Result<SupervisorBits> decode_sup_state(const Packet& p);

// ---- memory (port 4), reference §5 ----
Packet mem_count_request();                              // ch0 [0x01]
Result<std::uint8_t> decode_mem_count(const Packet& p);  // ch0 [0x01, n]
Packet mem_info_request(std::uint8_t id);                // ch0 [0x02, id]
struct MemInfo {
    std::uint8_t id;
    std::uint8_t type;  // MEM_TYPE_* (e.g. one-wire deck EEPROM, trajectory)
    std::uint32_t size;
    std::uint64_t address;  // e.g. a one-wire deck's 64-bit id
};
Result<MemInfo> decode_mem_info(const Packet& p);  // ch0 [0x02, id, type, size u32, addr u64]
/// Data bytes that fit one read reply (30 - id - addr - status) and one write request.
inline constexpr std::size_t kMemReadMax = 24;
inline constexpr std::size_t kMemWriteMax = 25;
/// ch1 [id, addr u32, len]; kBadValue when len is 0 or above kMemReadMax.
Result<Packet> mem_read_request(std::uint8_t id, std::uint32_t address, std::uint8_t length);
struct MemReply {
    std::uint8_t id;
    std::uint32_t address;
    std::uint8_t status;             // 0 OK, an errno otherwise (EIO 5)
    std::vector<std::uint8_t> data;  // read replies only; empty when status is not 0
};
Result<MemReply> decode_mem_read(const Packet& p);  // ch1 [id, addr u32, status, data...]

/// A one-wire deck memory (MEM_TYPE_OW, 112 bytes) as the firmware decodes it at boot
/// (`deck_info.c` infoDecode): header 0xEB, the used pins u32, vid, pid, the low byte of the
/// CRC-32 of those 7 bytes; then TLV version 0, its length L, L bytes of elements (type,
/// length, value: 1 the board name, 2 its revision), the low CRC-32 byte of version, length and
/// elements. kBadValue for another header byte or an element past the area, kBadCrc for either
/// check, kUnknownVersion for another TLV version, kTooShort below 112 bytes.
inline constexpr std::uint8_t kMemTypeOneWire = 0x01;
inline constexpr std::size_t kDeckMemorySize = 112;
struct DeckMemory {
    std::uint32_t used_pins = 0;
    std::uint8_t vid = 0;
    std::uint8_t pid = 0;
    std::string name;      // e.g. "bcLighthouse4"; empty when the memory names none
    std::string revision;  // e.g. "C"
};
Result<DeckMemory> decode_deck_memory(std::span<const std::uint8_t> raw);
/// The 112 bytes a deck's EEPROM holds, as decode_deck_memory reads them (for the simulated
/// vehicle's memories): the header and its CRC byte, the TLV elements name (1) and revision (2)
/// and their CRC byte, the rest 0xFF as unwritten EEPROM.
std::array<std::uint8_t, kDeckMemorySize> encode_deck_memory(const DeckMemory& d);

/// The Lighthouse memory (MEM_TYPE_LH): the geometry and calibration of each base station the
/// vehicle knows, as the firmware holds them (`lighthouse_position_est.c` handleMemRead; the
/// official client's `LighthouseMemory`). Station n's geometry is at n * kLighthousePage, its
/// calibration at kLighthouseCalibrationAddress + n * kLighthousePage; the memory's size is
/// kLighthouseCalibrationAddress + stations * kLighthouseCalibrationSize.
inline constexpr std::uint8_t kMemTypeLighthouse = 0x14;
inline constexpr std::uint32_t kLighthousePage = 0x100;
inline constexpr std::uint32_t kLighthouseCalibrationAddress = 0x1000;
/// baseStationGeometry_t, packed: origin (3 float), the rotation matrix by rows (9 float: the
/// station's rotor frame to the world), valid (bool).
inline constexpr std::size_t kLighthouseGeometrySize = 49;
struct LighthouseGeometry {
    std::array<float, 3> origin{};
    std::array<std::array<float, 3>, 3> rotation{};
    bool valid = false;
};
Result<LighthouseGeometry> decode_lighthouse_geometry(std::span<const std::uint8_t> raw);
std::array<std::uint8_t, kLighthouseGeometrySize> encode_lighthouse_geometry(
    const LighthouseGeometry& g);
/// lighthouseCalibration_t, packed: per sweep phase, tilt, curve, gibmag, gibphase, ogeemag,
/// ogeephase (7 float); then the station's uid (u32) and valid (bool).
inline constexpr std::size_t kLighthouseCalibrationSize = 61;
struct LighthouseSweepCalibration {
    float phase = 0, tilt = 0, curve = 0, gibmag = 0, gibphase = 0, ogeemag = 0, ogeephase = 0;
};
struct LighthouseCalibration {
    std::array<LighthouseSweepCalibration, 2> sweep{};
    std::uint32_t uid = 0;
    bool valid = false;
};
/// kTooShort below the size, kBadValue for a valid byte other than 0 or 1 (the bool as the
/// firmware stores it); bytes past the size are ignored, as the firmware never reads them.
Result<LighthouseCalibration> decode_lighthouse_calibration(std::span<const std::uint8_t> raw);
std::array<std::uint8_t, kLighthouseCalibrationSize> encode_lighthouse_calibration(
    const LighthouseCalibration& c);
/// The base stations a Lighthouse memory of `size` bytes holds (0 for a size that is not one).
std::size_t lighthouse_station_count(std::uint32_t size);

/// ch2 [id, addr u32, data...]; kBadValue when data is empty or above kMemWriteMax.
Result<Packet> mem_write_request(std::uint8_t id, std::uint32_t address,
                                 std::span<const std::uint8_t> data);
Result<MemReply> decode_mem_write(const Packet& p);  // ch2 [id, addr u32, status]

}  // namespace cfguard::gateway::crtp
