// SPDX-License-Identifier: Apache-2.0
#include "cfguard/crtp/commands.hpp"

#include <bit>
#include <cmath>
#include <limits>
#include <optional>

#include "cfguard/core/crc32.hpp"
#include "cfguard/crtp/log.hpp"

namespace cfguard::gateway::crtp {

namespace {

bool on(const Packet& p, Port port, std::uint8_t channel) {
    return p.port() == static_cast<std::uint8_t>(port) && p.channel() == channel;
}

Packet build(Port port, std::uint8_t channel, const ByteWriter& w) {
    return std::get<Packet>(w.packet(port, channel));  // callers write well under 30 bytes
}

Packet bytes(Port port, std::uint8_t channel, std::initializer_list<std::uint8_t> b) {
    ByteWriter w;
    for (const auto x : b) {
        w.u8(x);
    }
    return build(port, channel, w);
}

std::string printable(std::span<const std::uint8_t> b) {
    std::string s(b.begin(), b.end());
    while (!s.empty() && s.back() == '\0') {
        s.pop_back();
    }
    return s;
}

}  // namespace

// ---- param values by type ----
bool write_param_value(ByteWriter& w, ParamType t, double v) {
    if (!std::isfinite(v)) {
        return false;
    }
    if (t.is_float()) {
        switch (t.size()) {
            case 2:
                return w.u16(float_to_half(static_cast<float>(v)));
            case 4:
                return w.f32(static_cast<float>(v));
            case 8:
                return w.u32(static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(v))) &&
                       w.u32(static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(v) >> 32));
            default:
                return false;
        }
    }
    const double r = std::nearbyint(v);
    const double lo = t.is_unsigned() ? 0.0 : -std::ldexp(1.0, 8 * static_cast<int>(t.size()) - 1);
    const double hi = t.is_unsigned() ? std::ldexp(1.0, 8 * static_cast<int>(t.size())) - 1.0
                                      : std::ldexp(1.0, 8 * static_cast<int>(t.size()) - 1) - 1.0;
    if (r < lo || r > hi || t.size() == 8) {
        return false;  // out of range (64-bit ints are not used by the firmware)
    }
    const auto bits = static_cast<std::uint64_t>(static_cast<std::int64_t>(r));
    for (std::size_t i = 0; i < t.size(); ++i) {
        w.u8(static_cast<std::uint8_t>(bits >> (8 * i)));
    }
    return w.ok();
}

std::optional<double> read_param_value(ByteReader& r, ParamType t) {
    if (t.is_float()) {
        switch (t.size()) {
            case 2: {
                const auto h = r.u16();
                return h ? std::optional<double>(half_to_float(*h)) : std::nullopt;
            }
            case 4: {
                const auto f = r.f32();
                return f ? std::optional<double>(*f) : std::nullopt;
            }
            case 8: {
                const auto lo = r.u32();
                const auto hi = r.u32();
                if (!lo || !hi) {
                    return std::nullopt;
                }
                return std::bit_cast<double>((static_cast<std::uint64_t>(*hi) << 32) | *lo);
            }
            default:
                return std::nullopt;
        }
    }
    std::uint64_t bits = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        const auto b = r.u8();
        if (!b) {
            return std::nullopt;
        }
        bits |= static_cast<std::uint64_t>(*b) << (8 * i);
    }
    if (t.is_unsigned()) {
        return static_cast<double>(bits);
    }
    const int shift = 64 - 8 * static_cast<int>(t.size());
    return static_cast<double>(static_cast<std::int64_t>(bits << shift) >> shift);
}

namespace {

/// A read reply: [id, status, value] (status 0) or [id, status] (an errno).
Result<ParamValue> read_reply(const Packet& p, ParamType t) {
    auto opened = open_payload(p, Port::kParam, 1);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    const auto id = r.u16();
    const auto status = r.u8();
    if (!id || !status) {
        return Error::kTooShort;
    }
    if (*status != 0) {
        if (r.remaining() != 0) {
            return Error::kTrailingBytes;
        }
        return ParamValue{*id, *status, std::nullopt};
    }
    const auto v = read_param_value(r, t);
    if (!v) {
        return Error::kTooShort;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return ParamValue{*id, 0, *v};
}

}  // namespace

// ---- link ----
Packet link_ping(double host_time_s) {
    ByteWriter w;
    w.u8(0x00);
    const auto bits = std::bit_cast<std::uint64_t>(host_time_s);
    w.u32(static_cast<std::uint32_t>(bits));
    w.u32(static_cast<std::uint32_t>(bits >> 32));
    return build(Port::kLink, 0, w);
}

Result<double> decode_link_ping(const Packet& p) {
    const auto fields = open_fields<std::uint32_t, std::uint32_t>(p, Port::kLink, 0, 0x00);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [lo, hi] = std::get<0>(fields);
    return std::bit_cast<double>((static_cast<std::uint64_t>(hi) << 32) | lo);
}

Packet link_source_request() { return bytes(Port::kLink, 1, {}); }

Result<std::string> decode_link_source(const Packet& p) {
    if (!on(p, Port::kLink, 1)) {
        return Error::kWrongPort;
    }
    std::string s = printable(p.payload());
    if (s.empty() || !valid_utf8(s)) {
        return Error::kBadName;
    }
    return s;
}

// ---- platform ----
Packet protocol_version_request() { return bytes(Port::kPlatform, 1, {0x00}); }
Packet firmware_version_request() { return bytes(Port::kPlatform, 1, {0x01}); }
Packet device_type_request() { return bytes(Port::kPlatform, 1, {0x02}); }

Result<std::int32_t> decode_protocol_version(const Packet& p) {
    auto opened = open_payload(p, Port::kPlatform, 1, 0x00);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    // Older firmware sends a single byte; cflib reads only data[1] (reference §6.7).
    if (r.remaining() == 1) {
        return static_cast<std::int32_t>(*r.u8());
    }
    const auto v = r.u32();
    if (!v) {
        return Error::kTooShort;
    }
    return static_cast<std::int32_t>(*v);
}

namespace {
Result<std::string> platform_text(const Packet& p, std::uint8_t cmd) {
    auto opened = open_payload(p, Port::kPlatform, 1, cmd);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    std::string s = printable(std::get<ByteReader>(opened).rest());
    if (s.empty() || !valid_utf8(s)) {
        return Error::kBadName;
    }
    return s;
}
}  // namespace

Result<std::string> decode_firmware_version(const Packet& p) { return platform_text(p, 0x01); }
Result<std::string> decode_device_type(const Packet& p) { return platform_text(p, 0x02); }

// ---- params ----
Packet param_toc_info_request() { return bytes(Port::kParam, 0, {0x03}); }

Packet param_toc_item_request(std::uint16_t id) {
    return bytes(Port::kParam, 0,
                 {0x02, static_cast<std::uint8_t>(id), static_cast<std::uint8_t>(id >> 8)});
}

Packet param_toc_info_reply(const ParamTocInfo& info) {
    ByteWriter w;
    w.u8(0x03);
    w.u16(info.count);
    w.u32(info.crc);
    return std::get<Packet>(w.packet(Port::kParam, 0));  // 7 bytes
}

Result<ParamTocInfo> decode_param_toc_info(const Packet& p) {
    const auto fields = open_fields<std::uint16_t, std::uint32_t>(p, Port::kParam, 0, 0x03);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [count, crc] = std::get<0>(fields);
    return ParamTocInfo{count, crc};
}

Result<std::optional<ParamTocItem>> decode_param_toc_item(const Packet& p) {
    auto entry = open_toc_entry(p, Port::kParam, 0, 0x02);
    if (const auto* e = std::get_if<Error>(&entry)) {
        return *e;
    }
    const auto& item = std::get<std::optional<TocEntry>>(entry);
    if (!item) {
        return std::optional<ParamTocItem>{};
    }
    if ((item->type & 0x80) != 0) {
        return Error::kBadValue;  // group entries never go on the wire
    }
    return std::optional<ParamTocItem>(
        ParamTocItem{item->id, ParamType{item->type}, item->group, item->name});
}

Packet param_read_request(std::uint16_t id) {
    return bytes(Port::kParam, 1,
                 {static_cast<std::uint8_t>(id), static_cast<std::uint8_t>(id >> 8)});
}

Result<Packet> param_write_request(std::uint16_t id, ParamType type, double value) {
    if (type.read_only()) {
        return Error::kBadValue;  // the firmware would not even answer
    }
    ByteWriter w;
    w.u16(id);
    if (!write_param_value(w, type, value)) {
        return Error::kBadValue;
    }
    return w.packet(Port::kParam, 2);
}

Result<ParamValue> decode_param_read(const Packet& p, ParamType type) {
    return read_reply(p, type);
}

Result<ParamValue> decode_param_write_ack(const Packet& p, ParamType type) {
    // The ack echoes [id, value]; an unknown id gets [id, errno]. With a 1-byte type both are
    // 3 bytes: it is read as the echo, since the writer took the id from the TOC.
    auto opened = open_payload(p, Port::kParam, 2);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    const auto id = r.u16();
    if (!id) {
        return Error::kTooShort;
    }
    if (r.remaining() == type.size()) {
        const auto v = read_param_value(r, type);
        return ParamValue{*id, 0, v};
    }
    if (r.remaining() == 1) {
        const auto status = r.u8();
        if (*status == 0) {
            return Error::kBadValue;
        }
        return ParamValue{*id, *status, std::nullopt};
    }
    return r.remaining() < type.size() ? Error::kTooShort : Error::kTrailingBytes;
}

Result<ParamValue> decode_param_value_updated(const Packet& p, ParamType type) {
    auto opened = open_payload(p, Port::kParam, 3, 0x01);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    const auto id = r.u16();
    if (!id) {
        return Error::kTooShort;
    }
    const auto v = read_param_value(r, type);
    if (!v) {
        return Error::kTooShort;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return ParamValue{*id, 0, *v};
}

Result<Packet> param_set_by_name(const std::string& group, const std::string& name, ParamType type,
                                 double value) {
    if (group.empty() || name.empty() || !valid_utf8(group) || !valid_utf8(name) ||
        group.find('\0') != std::string::npos || name.find('\0') != std::string::npos) {
        return Error::kBadName;
    }
    ByteWriter w;
    w.u8(0x00);
    w.bytes(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(group.data()),
                                          group.size()));
    w.u8(0);
    w.bytes(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(name.data()),
                                          name.size()));
    w.u8(0);
    w.u8(type.code & 0x0F);
    if (!write_param_value(w, type, value)) {
        return w.ok() ? Error::kBadValue : Error::kTooLong;
    }
    return w.packet(Port::kParam, 3);
}

Result<std::uint8_t> decode_param_set_by_name_reply(const Packet& p) {
    auto opened = open_payload(p, Port::kParam, 3, 0x00);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    const auto group = r.cstring();
    const auto name = group ? r.cstring() : std::nullopt;
    if (!group || !name) {
        return Error::kBadName;
    }
    const auto result = r.u8();
    if (!result) {
        return Error::kTooShort;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return *result;
}

// ---- high-level commander ----
namespace {
Packet hl_takeoff_or_land(std::uint8_t cmd, float height, float yaw, bool use_current_yaw,
                          float duration, std::uint8_t group) {
    ByteWriter w;
    w.u8(cmd);
    w.u8(group);
    w.f32(height);
    w.f32(yaw);
    w.u8(use_current_yaw ? 1 : 0);
    w.f32(duration);
    return build(Port::kHighLevel, 0, w);
}
}  // namespace

Packet hl_takeoff(float height_m, float yaw_rad, bool use_current_yaw, float duration_s,
                  std::uint8_t group) {
    return hl_takeoff_or_land(7, height_m, yaw_rad, use_current_yaw, duration_s, group);
}

Packet hl_land(float height_m, float yaw_rad, bool use_current_yaw, float duration_s,
               std::uint8_t group) {
    return hl_takeoff_or_land(8, height_m, yaw_rad, use_current_yaw, duration_s, group);
}

Packet hl_stop(std::uint8_t group) { return bytes(Port::kHighLevel, 0, {3, group}); }

Packet hl_go_to(float x, float y, float z, float yaw_rad, float duration_s, bool relative,
                bool linear, std::uint8_t group) {
    ByteWriter w;
    w.u8(12);
    w.u8(group);
    w.u8(relative ? 1 : 0);
    w.u8(linear ? 1 : 0);
    for (const float v : {x, y, z, yaw_rad, duration_s}) {
        w.f32(v);
    }
    return build(Port::kHighLevel, 0, w);
}

Packet hl_go_to_v1(float x, float y, float z, float yaw_rad, float duration_s, bool relative,
                   std::uint8_t group) {
    ByteWriter w;
    w.u8(4);
    w.u8(group);
    w.u8(relative ? 1 : 0);
    for (const float v : {x, y, z, yaw_rad, duration_s}) {
        w.f32(v);
    }
    return build(Port::kHighLevel, 0, w);
}

Result<HlCommand> decode_hl_command(const Packet& p) {
    auto opened = open_payload(p, Port::kHighLevel, 0);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    auto& r = std::get<ByteReader>(opened);
    const auto cmd = r.u8();
    if (!cmd) {
        return Error::kTooShort;
    }
    HlCommand c;
    switch (*cmd) {
        case 7:
        case 8: {  // group, height, yaw, useCurrentYaw, duration
            const auto f = read_exact<std::uint8_t, float, float, std::uint8_t, float>(r);
            if (const auto* e = std::get_if<Error>(&f)) {
                return *e;
            }
            const auto [group, height, yaw, current, duration] = std::get<0>(f);
            c.kind = *cmd == 7 ? HlCommand::Kind::kTakeoff : HlCommand::Kind::kLand;
            c.group = group;
            c.z = height;
            c.yaw_rad = yaw;
            c.use_current_yaw = current != 0;
            c.duration_s = duration;
            break;
        }
        case 3: {  // group
            const auto f = read_exact<std::uint8_t>(r);
            if (const auto* e = std::get_if<Error>(&f)) {
                return *e;
            }
            c.kind = HlCommand::Kind::kStop;
            c.group = std::get<0>(std::get<0>(f));
            break;
        }
        case 4:     // GO_TO: group, relative, x, y, z, yaw, duration
        case 12: {  // GO_TO_2: group, relative, linear, x, y, z, yaw, duration
            const auto group = r.read<std::uint8_t>();
            const auto relative = r.read<std::uint8_t>();
            const auto linear =
                *cmd == 12 ? r.read<std::uint8_t>() : std::optional<std::uint8_t>(0);
            const auto f = read_exact<float, float, float, float, float>(r);
            if (const auto* e = std::get_if<Error>(&f)) {
                return *e;
            }
            if (!group || !relative || !linear) {
                return Error::kTooShort;
            }
            const auto [x, y, z, yaw, duration] = std::get<0>(f);
            c.kind = HlCommand::Kind::kGoTo;
            c.group = *group;
            c.relative = *relative != 0;
            c.linear = *linear != 0;
            c.x = x;
            c.y = y;
            c.z = z;
            c.yaw_rad = yaw;
            c.duration_s = duration;
            break;
        }
        default:
            return Error::kUnknownCommand;
    }
    for (const float v : {c.x, c.y, c.z, c.yaw_rad, c.duration_s}) {
        if (!std::isfinite(v)) {
            return Error::kBadValue;
        }
    }
    return c;
}

Result<HlReply> decode_hl_reply(const Packet& p) {
    if (!on(p, Port::kHighLevel, 0)) {
        return Error::kWrongPort;
    }
    if (p.payload().size() < 4) {
        return Error::kTooShort;
    }
    if (p.payload().size() > 4) {
        return Error::kTrailingBytes;
    }
    const std::uint8_t result = p.payload()[3];
    if (result != 0 && result != 1 && result != 8 && result != 16) {
        return Error::kBadValue;
    }
    return HlReply{p.payload()[0], result};
}

// ---- localization ----
Packet loc_emergency_stop() { return bytes(Port::kLocalization, 1, {3}); }
Packet loc_emergency_stop_watchdog() { return bytes(Port::kLocalization, 1, {4}); }

Packet loc_ext_position(float x, float y, float z) {
    ByteWriter w;
    w.f32(x);
    w.f32(y);
    w.f32(z);
    return build(Port::kLocalization, 0, w);
}

// ---- supervisor ----
Packet sup_arm(bool arm) {
    return bytes(Port::kSupervisor, 1, {0x01, static_cast<std::uint8_t>(arm ? 1 : 0)});
}
Packet sup_recover() { return bytes(Port::kSupervisor, 1, {0x02}); }
Packet sup_emergency_stop() { return bytes(Port::kSupervisor, 1, {0x03}); }
Packet sup_emergency_stop_watchdog() { return bytes(Port::kSupervisor, 1, {0x04}); }
Packet sup_state_request() { return bytes(Port::kSupervisor, 0, {0x0C}); }

Result<SupCommandReply> decode_sup_command_reply(const Packet& p) {
    const auto fields =
        open_fields<std::uint8_t, std::uint8_t, std::uint8_t>(p, Port::kSupervisor, 1);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [cmd, success, state] = std::get<0>(fields);
    const std::uint8_t c = cmd & 0x7F;
    if ((cmd & 0x80) == 0 || (c != 0x01 && c != 0x02)) {
        return Error::kUnknownCommand;
    }
    if (success > 1 || state > 1) {
        return Error::kBadValue;
    }
    return SupCommandReply{c, success == 1, state == 1};
}

Result<SupervisorBits> decode_sup_state(const Packet& p) {
    const auto fields = open_fields<std::uint16_t>(p, Port::kSupervisor, 0, 0x8C);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [bits] = std::get<0>(fields);
    if ((bits & 0xF000) != 0) {
        return Error::kBadValue;  // bits 12..15 are not defined
    }
    return SupervisorBits{bits};
}

}  // namespace cfguard::gateway::crtp

namespace cfguard::gateway::crtp {

// ---- memory (port 4) ----

Packet mem_count_request() { return bytes(Port::kMemory, 0, {0x01}); }

Result<std::uint8_t> decode_mem_count(const Packet& p) {
    const auto fields = open_fields<std::uint8_t>(p, Port::kMemory, 0, 0x01);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    return std::get<0>(std::get<0>(fields));
}

Packet mem_info_request(std::uint8_t id) { return bytes(Port::kMemory, 0, {0x02, id}); }

Result<DeckMemory> decode_deck_memory(std::span<const std::uint8_t> raw) {
    constexpr std::size_t kHeader = 7;  // header, used pins, vid, pid
    constexpr std::size_t kTlv = 8;     // TLV version, length, elements, CRC byte
    if (raw.size() < kDeckMemorySize) {
        return Error::kTooShort;
    }
    if (raw[0] != 0xEB) {
        return Error::kBadValue;
    }
    if ((core::crc32(raw.first(kHeader)) & 0xFFU) != raw[kHeader]) {
        return Error::kBadCrc;
    }
    if (raw[kTlv] != 0) {
        return Error::kUnknownVersion;
    }
    const std::size_t length = raw[kTlv + 1];
    if (kTlv + 2 + length >= kDeckMemorySize) {
        return Error::kBadValue;
    }
    if ((core::crc32(raw.subspan(kTlv, length + 2)) & 0xFFU) != raw[kTlv + 2 + length]) {
        return Error::kBadCrc;
    }
    DeckMemory d;
    d.used_pins = static_cast<std::uint32_t>(raw[1]) | static_cast<std::uint32_t>(raw[2]) << 8 |
                  static_cast<std::uint32_t>(raw[3]) << 16 |
                  static_cast<std::uint32_t>(raw[4]) << 24;
    d.vid = raw[5];
    d.pid = raw[6];
    const auto elements = raw.subspan(kTlv + 2, length);
    for (std::size_t i = 0; i + 2 <= elements.size();) {
        const std::uint8_t type = elements[i];
        const std::size_t len = elements[i + 1];
        if (i + 2 + len > elements.size()) {
            return Error::kBadValue;
        }
        const std::string value(reinterpret_cast<const char*>(elements.data() + i + 2), len);
        if (type == 1) {
            d.name = value;
        } else if (type == 2) {
            d.revision = value;
        }
        i += 2 + len;
    }
    return d;
}

namespace {

/// Little-endian floats and words of the firmware's packed structs.
std::uint32_t u32_at(std::span<const std::uint8_t> raw, std::size_t at) {
    return static_cast<std::uint32_t>(raw[at]) | static_cast<std::uint32_t>(raw[at + 1]) << 8 |
           static_cast<std::uint32_t>(raw[at + 2]) << 16 |
           static_cast<std::uint32_t>(raw[at + 3]) << 24;
}
float f32_at(std::span<const std::uint8_t> raw, std::size_t at) {
    return std::bit_cast<float>(u32_at(raw, at));
}
void put_u32(std::span<std::uint8_t> raw, std::size_t at, std::uint32_t v) {
    for (std::size_t i = 0; i < 4; ++i) {
        raw[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
    }
}
void put_f32(std::span<std::uint8_t> raw, std::size_t at, float v) {
    put_u32(raw, at, std::bit_cast<std::uint32_t>(v));
}
std::optional<bool> bool_at(std::span<const std::uint8_t> raw, std::size_t at) {
    return raw[at] <= 1 ? std::optional<bool>(raw[at] == 1) : std::nullopt;
}

/// The seven floats of one lighthouseCalibrationSweep_t, in the struct's order.
std::array<float*, 7> fields(LighthouseSweepCalibration& s) {
    return {&s.phase, &s.tilt, &s.curve, &s.gibmag, &s.gibphase, &s.ogeemag, &s.ogeephase};
}

}  // namespace

Result<LighthouseGeometry> decode_lighthouse_geometry(std::span<const std::uint8_t> raw) {
    if (raw.size() < kLighthouseGeometrySize) {
        return Error::kTooShort;
    }
    const auto valid = bool_at(raw, 48);
    if (!valid) {
        return Error::kBadValue;
    }
    LighthouseGeometry g;
    for (std::size_t i = 0; i < 3; ++i) {
        g.origin[i] = f32_at(raw, 4 * i);
        for (std::size_t j = 0; j < 3; ++j) {
            g.rotation[i][j] = f32_at(raw, 12 + 12 * i + 4 * j);
        }
    }
    g.valid = *valid;
    return g;
}

std::array<std::uint8_t, kLighthouseGeometrySize> encode_lighthouse_geometry(
    const LighthouseGeometry& g) {
    std::array<std::uint8_t, kLighthouseGeometrySize> raw{};
    for (std::size_t i = 0; i < 3; ++i) {
        put_f32(raw, 4 * i, g.origin[i]);
        for (std::size_t j = 0; j < 3; ++j) {
            put_f32(raw, 12 + 12 * i + 4 * j, g.rotation[i][j]);
        }
    }
    raw[48] = g.valid ? 1 : 0;
    return raw;
}

Result<LighthouseCalibration> decode_lighthouse_calibration(std::span<const std::uint8_t> raw) {
    if (raw.size() < kLighthouseCalibrationSize) {
        return Error::kTooShort;
    }
    const auto valid = bool_at(raw, 60);
    if (!valid) {
        return Error::kBadValue;
    }
    LighthouseCalibration c;
    for (std::size_t s = 0; s < 2; ++s) {
        const auto f = fields(c.sweep[s]);
        for (std::size_t i = 0; i < f.size(); ++i) {
            *f[i] = f32_at(raw, 28 * s + 4 * i);
        }
    }
    c.uid = u32_at(raw, 56);
    c.valid = *valid;
    return c;
}

std::array<std::uint8_t, kLighthouseCalibrationSize> encode_lighthouse_calibration(
    const LighthouseCalibration& c) {
    std::array<std::uint8_t, kLighthouseCalibrationSize> raw{};
    for (std::size_t s = 0; s < 2; ++s) {
        auto copy = c.sweep[s];
        const auto f = fields(copy);
        for (std::size_t i = 0; i < f.size(); ++i) {
            put_f32(raw, 28 * s + 4 * i, *f[i]);
        }
    }
    put_u32(raw, 56, c.uid);
    raw[60] = c.valid ? 1 : 0;
    return raw;
}

std::size_t lighthouse_station_count(std::uint32_t size) {
    if (size <= kLighthouseCalibrationAddress ||
        (size - kLighthouseCalibrationAddress) % kLighthouseCalibrationSize != 0) {
        return 0;
    }
    return (size - kLighthouseCalibrationAddress) / kLighthouseCalibrationSize;
}

std::array<std::uint8_t, kDeckMemorySize> encode_deck_memory(const DeckMemory& d) {
    std::array<std::uint8_t, kDeckMemorySize> raw{};
    raw.fill(0xFF);
    raw[0] = 0xEB;
    for (int i = 0; i < 4; ++i) {
        raw[static_cast<std::size_t>(1 + i)] = static_cast<std::uint8_t>(d.used_pins >> (8 * i));
    }
    raw[5] = d.vid;
    raw[6] = d.pid;
    raw[7] = static_cast<std::uint8_t>(core::crc32(std::span<const std::uint8_t>(raw).first(7)));
    std::vector<std::uint8_t> elements;
    for (const auto& [type, value] :
         {std::pair<std::uint8_t, const std::string*>{1, &d.name},
          std::pair<std::uint8_t, const std::string*>{2, &d.revision}}) {
        if (!value->empty()) {
            elements.push_back(type);
            elements.push_back(static_cast<std::uint8_t>(value->size()));
            elements.insert(elements.end(), value->begin(), value->end());
        }
    }
    raw[8] = 0;  // TLV version
    raw[9] = static_cast<std::uint8_t>(elements.size());
    std::copy(elements.begin(), elements.end(), raw.begin() + 10);
    raw[10 + elements.size()] = static_cast<std::uint8_t>(
        core::crc32(std::span<const std::uint8_t>(raw).subspan(8, elements.size() + 2)));
    return raw;
}

Result<MemInfo> decode_mem_info(const Packet& p) {
    const auto fields =
        open_fields<std::uint8_t, std::uint8_t, std::uint32_t, std::uint32_t, std::uint32_t>(
            p, Port::kMemory, 0, 0x02);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [id, type, size, addr_lo, addr_hi] = std::get<0>(fields);
    return MemInfo{id, type, size, (std::uint64_t{addr_hi} << 32) | addr_lo};
}

Result<Packet> mem_read_request(std::uint8_t id, std::uint32_t address, std::uint8_t length) {
    if (length == 0 || length > kMemReadMax) {
        return Error::kBadValue;
    }
    ByteWriter w;
    w.u8(id);
    w.u32(address);
    w.u8(length);
    return w.packet(Port::kMemory, 1);
}

Result<MemReply> decode_mem_read(const Packet& p) {
    auto opened = open_payload(p, Port::kMemory, 1);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    auto& r = std::get<ByteReader>(opened);
    const auto id = r.u8();
    const auto address = r.u32();
    const auto status = r.u8();
    if (!id || !address || !status) {
        return Error::kTooShort;
    }
    if (*status != 0 && r.remaining() != 0) {
        return Error::kTrailingBytes;  // a failed read carries no data
    }
    const auto rest = r.rest();
    return MemReply{*id, *address, *status, std::vector<std::uint8_t>(rest.begin(), rest.end())};
}

Result<Packet> mem_write_request(std::uint8_t id, std::uint32_t address,
                                 std::span<const std::uint8_t> data) {
    if (data.empty() || data.size() > kMemWriteMax) {
        return Error::kBadValue;
    }
    ByteWriter w;
    w.u8(id);
    w.u32(address);
    w.bytes(data);
    return w.packet(Port::kMemory, 2);
}

Result<MemReply> decode_mem_write(const Packet& p) {
    const auto fields = open_fields<std::uint8_t, std::uint32_t, std::uint8_t>(p, Port::kMemory, 2);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [id, address, status] = std::get<0>(fields);
    return MemReply{id, address, status, {}};
}

}  // namespace cfguard::gateway::crtp
