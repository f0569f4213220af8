// SPDX-License-Identifier: Apache-2.0
#include "cfguard/crtp/app.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "cfguard/core/pair_table.hpp"
#include "cfguard/crtp/log.hpp"

namespace cfguard::gateway::crtp {

namespace {
constexpr std::size_t kMaxAxesPerPhase = 4;  // 2 mode bits each in one byte

// The fault kinds the extension's override carries as a code (docs/protocol.md); the others
// (station_lost, reboot: never an override's reason) go as kOther.
constexpr std::array<std::pair<core::FaultKind, WireReason>, 7> kReasons{{
    {core::FaultKind::kRunTest, WireReason::kRunTest},
    {core::FaultKind::kScalarFreq, WireReason::kScalarFreq},
    {core::FaultKind::kOw, WireReason::kOw},
    {core::FaultKind::kUser, WireReason::kUser},
    {core::FaultKind::kUnbalance, WireReason::kUnbalance},
    {core::FaultKind::kDetectorLost, WireReason::kDetectorLost},
    {core::FaultKind::kTumble, WireReason::kTumble},
}};

bool on_app(const Packet& p) {
    return p.port() == static_cast<std::uint8_t>(Port::kPlatform) && p.channel() == kAppChannel;
}

/// Checks port, version, type and CRC; returns a reader past the type byte and before the CRC.
Result<ByteReader> open_message(const Packet& p, AppMessage type) {
    if (!on_app(p)) {
        return Error::kWrongPort;
    }
    const auto b = p.payload();
    if (b.size() < 3) {
        return Error::kTooShort;
    }
    if ((b[0] & 0xF0) != kAppMagic || (b[0] & 0x0F) != kAppVersion) {
        return Error::kUnknownVersion;
    }
    if (b[1] != static_cast<std::uint8_t>(type)) {
        return Error::kUnknownCommand;
    }
    if (crc8(b.first(b.size() - 1)) != b.back()) {
        return Error::kBadCrc;
    }
    ByteReader r(b.subspan(2, b.size() - 3));
    return r;
}

Result<Packet> close_message(ByteWriter& w) {
    const auto data = w.data();
    const std::uint8_t crc = crc8(data);
    w.u8(crc);
    return w.packet(Port::kPlatform, kAppChannel);
}

void begin(ByteWriter& w, AppMessage type) {
    w.u8(kAppMagic | kAppVersion);
    w.u8(static_cast<std::uint8_t>(type));
}

bool write_setpoints(ByteWriter& w, const core::Setpoints& s) {
    std::uint8_t mask = 0;
    std::uint8_t modes = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < s.axes.size(); ++i) {
        if (s.axes[i]) {
            if (n == kMaxAxesPerPhase) {
                return false;
            }
            mask = static_cast<std::uint8_t>(mask | (1u << i));
            modes = static_cast<std::uint8_t>(
                modes | (static_cast<std::uint8_t>(s.axes[i]->mode) << (2 * n)));
            ++n;
        }
    }
    w.u8(mask);
    w.u8(modes);
    for (const auto& a : s.axes) {
        if (!a) {
            continue;
        }
        // Raw thrust is an integer PWM ratio; everything else fits half precision.
        if (a->mode == core::AxisMode::kRaw) {
            w.u16(static_cast<std::uint16_t>(std::clamp(std::lround(a->value), 0L, 65535L)));
        } else {
            w.u16(float_to_half(static_cast<float>(a->value)));
        }
    }
    return w.ok();
}

bool read_setpoints(ByteReader& r, core::Setpoints& s) {
    const auto mask = r.u8();
    const auto modes = r.u8();
    if (!mask || !modes || (*mask & 0xE0) != 0) {
        return false;
    }
    std::size_t n = 0;
    for (std::size_t i = 0; i < s.axes.size(); ++i) {
        if ((*mask & (1u << i)) == 0) {
            continue;
        }
        if (n == kMaxAxesPerPhase) {
            return false;
        }
        const auto mode = static_cast<core::AxisMode>((*modes >> (2 * n)) & 0x03);
        ++n;
        const auto v = r.u16();
        if (!v) {
            return false;
        }
        const double value = mode == core::AxisMode::kRaw ? static_cast<double>(*v)
                                                          : static_cast<double>(half_to_float(*v));
        if (!std::isfinite(value)) {
            return false;
        }
        s.axes[i] = core::AxisSetpoint{mode, value};
    }
    return true;
}
/// The levelout and descent setpoints that end an override message, and nothing after them.
std::optional<Error> read_phases(ByteReader& r, core::Setpoints& levelout,
                                 core::Setpoints& descent) {
    if (!read_setpoints(r, levelout) || !read_setpoints(r, descent)) {
        return Error::kBadValue;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return std::nullopt;
}
}  // namespace

std::uint8_t crc8(std::span<const std::uint8_t> bytes) {
    std::uint8_t crc = 0;
    for (const std::uint8_t b : bytes) {
        crc ^= b;
        for (int i = 0; i < 8; ++i) {
            crc = static_cast<std::uint8_t>((crc & 0x80) != 0 ? (crc << 1) ^ 0x07 : crc << 1);
        }
    }
    return crc;
}

WireReason wire_reason(std::string_view kind) {
    const auto k = core::fault_kind(kind);
    return k ? core::second_of(kReasons, *k).value_or(WireReason::kOther) : WireReason::kOther;
}

std::string_view wire_reason_kind(WireReason r) {
    const auto k = core::first_of(kReasons, r);
    return k ? core::to_string(*k) : "other";
}

Result<Packet> encode_override(const Override& o) {
    ByteWriter w;
    begin(w, AppMessage::kOverride);
    w.u16(o.sequence);
    w.u8(static_cast<std::uint8_t>(o.action));
    w.u8(static_cast<std::uint8_t>(o.reason));
    w.u16(o.levelout_timeout_ms);
    w.u16(o.descent_timeout_ms);
    if (!write_setpoints(w, o.levelout) || !write_setpoints(w, o.descent)) {
        return Error::kTooLong;
    }
    return close_message(w);
}

Result<Override> decode_override(const Packet& p) {
    auto opened = open_message(p, AppMessage::kOverride);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader r = std::get<ByteReader>(opened);
    const auto seq = r.u16();
    const auto action = r.u8();
    const auto reason = r.u8();
    const auto lt = r.u16();
    const auto dt = r.u16();
    if (!seq || !action || !reason || !lt || !dt) {
        return Error::kTooShort;
    }
    if (*action > static_cast<std::uint8_t>(core::Action::kFreefall)) {
        return Error::kBadValue;
    }
    Override o{
        *seq, static_cast<core::Action>(*action), static_cast<WireReason>(*reason), *lt, *dt, {},
        {}};
    if (const auto e = read_phases(r, o.levelout, o.descent)) {
        return *e;
    }
    return o;
}

Result<Packet> encode_override_setpoints(const OverrideSetpoints& o) {
    ByteWriter w;
    begin(w, AppMessage::kOverrideSetpoints);
    w.u16(o.sequence);
    if (!write_setpoints(w, o.levelout) || !write_setpoints(w, o.descent)) {
        return Error::kTooLong;
    }
    return close_message(w);
}

Result<OverrideSetpoints> decode_override_setpoints(const Packet& p) {
    auto opened = open_message(p, AppMessage::kOverrideSetpoints);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader r = std::get<ByteReader>(opened);
    const auto seq = r.u16();
    if (!seq) {
        return Error::kTooShort;
    }
    OverrideSetpoints o{*seq, {}, {}};
    if (const auto e = read_phases(r, o.levelout, o.descent)) {
        return *e;
    }
    return o;
}

Packet encode_override_ack(const OverrideAck& a) {
    ByteWriter w;
    begin(w, AppMessage::kOverrideAck);
    w.u16(a.sequence);
    w.u8(static_cast<std::uint8_t>(a.status));
    w.u8(a.supervisor_state);
    return std::get<Packet>(close_message(w));
}

Result<OverrideAck> decode_override_ack(const Packet& p) {
    auto opened = open_message(p, AppMessage::kOverrideAck);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    const auto fields =
        read_exact<std::uint16_t, std::uint8_t, std::uint8_t>(std::get<ByteReader>(opened));
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [seq, status, state] = std::get<0>(fields);
    if (status > static_cast<std::uint8_t>(AckStatus::kUnsupported)) {
        return Error::kBadValue;
    }
    return OverrideAck{seq, static_cast<AckStatus>(status), state};
}

Result<Packet> encode_innovations(const InnovationBatch& b) {
    if (b.samples.empty() || b.samples.size() > kInnovationsPerPacket) {
        return Error::kTooLong;
    }
    const std::uint32_t base = b.samples.front().t_ms;
    ByteWriter w;
    begin(w, AppMessage::kInnovationBatch);
    w.u32(base);
    w.u8(static_cast<std::uint8_t>(b.samples.size()));
    for (const auto& s : b.samples) {
        if (s.t_ms < base || s.t_ms - base > 255 || s.sensor > 3 || s.basestation > 3) {
            return Error::kBadValue;
        }
        w.u8(static_cast<std::uint8_t>(static_cast<std::uint8_t>(s.channel) | (s.sensor << 2) |
                                       (s.basestation << 4) | (s.accepted ? 0x40 : 0)));
        w.u8(static_cast<std::uint8_t>(s.t_ms - base));
        w.u16(float_to_half(s.nis));
    }
    return close_message(w);
}

Result<InnovationBatch> decode_innovations(const Packet& p) {
    auto opened = open_message(p, AppMessage::kInnovationBatch);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader r = std::get<ByteReader>(opened);
    const auto base = r.u32();
    const auto count = r.u8();
    if (!base || !count) {
        return Error::kTooShort;
    }
    if (*count == 0 || *count > kInnovationsPerPacket) {
        return Error::kBadValue;
    }
    InnovationBatch b;
    for (std::uint8_t i = 0; i < *count; ++i) {
        const auto flags = r.u8();
        const auto dt = r.u8();
        const auto nis = r.u16();
        if (!flags || !dt || !nis) {
            return Error::kTooShort;
        }
        if ((*flags & 0x80) != 0) {
            return Error::kBadValue;
        }
        b.samples.push_back({static_cast<WireChannel>(*flags & 0x03),
                             static_cast<std::uint8_t>((*flags >> 2) & 0x03),
                             static_cast<std::uint8_t>((*flags >> 4) & 0x03), (*flags & 0x40) != 0,
                             *base + *dt, half_to_float(*nis)});
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return b;
}

std::vector<InnovationBatch> batch_innovations(const std::vector<InnovationSample>& samples) {
    std::vector<InnovationBatch> out;
    for (const auto& s : samples) {
        if (out.empty() || out.back().samples.size() == kInnovationsPerPacket ||
            s.t_ms < out.back().samples.front().t_ms ||
            s.t_ms - out.back().samples.front().t_ms > 255) {
            out.emplace_back();
        }
        out.back().samples.push_back(s);
    }
    return out;
}

}  // namespace cfguard::gateway::crtp
