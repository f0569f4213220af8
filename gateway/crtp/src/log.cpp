// SPDX-License-Identifier: Apache-2.0
#include "cfguard/crtp/log.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace cfguard::gateway::crtp {

namespace {
constexpr std::uint8_t kTocChannel = 0;
constexpr std::uint8_t kControlChannel = 1;
constexpr std::uint8_t kDataChannel = 2;
constexpr std::uint8_t kCmdGetItemV2 = 0x02;
constexpr std::uint8_t kCmdGetInfoV2 = 0x03;
constexpr std::size_t kMaxBlockBytes = 26;

Packet must(Result<Packet> r) { return std::get<Packet>(r); }  // sizes fixed at compile time

bool on(const Packet& p, std::uint8_t channel) {
    return p.port() == static_cast<std::uint8_t>(Port::kLog) && p.channel() == channel;
}

bool known_errno(std::uint8_t e) {
    return e == 0 || e == 2 || e == 7 || e == 8 || e == 12 || e == 17;
}

template <typename T>
T clamp_cast(double v) {
    if (std::isnan(v)) {
        return T{0};
    }
    const double lo = static_cast<double>(std::numeric_limits<T>::min());
    const double hi = static_cast<double>(std::numeric_limits<T>::max());
    return static_cast<T>(std::llround(std::clamp(v, lo, hi)));
}
}  // namespace

std::size_t log_type_size(std::uint8_t t) {
    switch (t) {
        case 1:
        case 4:
            return 1;
        case 2:
        case 5:
        case 8:
            return 2;
        case 3:
        case 6:
        case 7:
            return 4;
        default:
            return 0;
    }
}

float half_to_float(std::uint16_t h) {
    const std::uint32_t sign = (h & 0x8000u) << 16;
    const std::uint32_t exp = (h >> 10) & 0x1F;
    const std::uint32_t mant = h & 0x3FF;
    if (exp == 0) {
        // Zero or subnormal: mant * 2^-24.
        const float v = std::ldexp(static_cast<float>(mant), -24);
        return sign != 0 ? -v : v;
    }
    if (exp == 31) {
        return std::bit_cast<float>(sign | 0x7F800000u | (mant << 13));  // inf or NaN
    }
    return std::bit_cast<float>(sign | ((exp + 112) << 23) | (mant << 13));
}

std::uint16_t float_to_half(float f) {
    const std::uint32_t x = std::bit_cast<std::uint32_t>(f);
    const auto sign = static_cast<std::uint16_t>((x >> 16) & 0x8000u);
    if (std::isnan(f)) {
        return static_cast<std::uint16_t>(sign | 0x7E00u);
    }
    const float a = std::abs(f);
    if (a >= 65520.0f) {
        return static_cast<std::uint16_t>(sign | 0x7C00u);  // overflows to infinity
    }
    if (a < std::ldexp(1.0f, -24) / 2.0f) {
        return sign;
    }
    int e = 0;
    const float m = std::frexp(a, &e);  // a = m * 2^e, m in [0.5, 1)
    if (e - 1 < -14) {
        // Subnormal half: a / 2^-24, rounded to nearest even.
        return static_cast<std::uint16_t>(
            sign | static_cast<std::uint16_t>(std::nearbyint(std::ldexp(a, 24))));
    }
    // Normal: 10 mantissa bits, round to nearest even; a carry may bump the exponent.
    auto mant = static_cast<std::uint32_t>(std::nearbyint((m * 2.0f - 1.0f) * 1024.0f));
    auto exp = static_cast<std::uint32_t>(e - 1 + 15);
    if (mant == 1024) {
        mant = 0;
        ++exp;
    }
    if (exp >= 31) {
        return static_cast<std::uint16_t>(sign | 0x7C00u);
    }
    return static_cast<std::uint16_t>(sign | (exp << 10) | mant);
}

Packet toc_info_request() {
    const std::array<std::uint8_t, 1> b{kCmdGetInfoV2};
    return must(Packet::make(Port::kLog, kTocChannel, b));
}

Packet toc_item_request(std::uint16_t id) {
    const std::array<std::uint8_t, 3> b{kCmdGetItemV2, static_cast<std::uint8_t>(id),
                                        static_cast<std::uint8_t>(id >> 8)};
    return must(Packet::make(Port::kLog, kTocChannel, b));
}

Result<TocInfo> decode_toc_info(const Packet& p) {
    const auto fields = open_fields<std::uint16_t, std::uint32_t, std::uint8_t, std::uint8_t>(
        p, Port::kLog, kTocChannel, kCmdGetInfoV2);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [count, crc, blocks, ops] = std::get<0>(fields);
    return TocInfo{count, crc, blocks, ops};
}

Packet toc_info_reply(const TocInfo& info) {
    ByteWriter w;
    w.u8(kCmdGetInfoV2);
    w.u16(info.count);
    w.u32(info.crc);
    w.u8(info.max_blocks);
    w.u8(info.max_ops);
    return must(w.packet(Port::kLog, kTocChannel));
}

Result<Packet> toc_item_reply(Port port, std::uint16_t id, std::uint8_t type,
                              std::string_view group, std::string_view name) {
    if (group.empty() || name.empty()) {
        return Error::kBadName;
    }
    ByteWriter w;
    w.u8(kCmdGetItemV2);
    w.u16(id);
    w.u8(type);
    w.bytes({reinterpret_cast<const std::uint8_t*>(group.data()), group.size()});
    w.u8(0);
    w.bytes({reinterpret_cast<const std::uint8_t*>(name.data()), name.size()});
    w.u8(0);
    return w.packet(port, kTocChannel);
}

Packet toc_item_absent(Port port) {
    const std::array<std::uint8_t, 1> b{kCmdGetItemV2};
    return must(Packet::make(port, kTocChannel, b));
}

Result<std::optional<TocItem>> decode_toc_item(const Packet& p) {
    auto entry = open_toc_entry(p, Port::kLog, kTocChannel, kCmdGetItemV2);
    if (const auto* e = std::get_if<Error>(&entry)) {
        return *e;
    }
    const auto& item = std::get<std::optional<TocEntry>>(entry);
    if (!item) {
        return std::optional<TocItem>{};  // id out of range
    }
    const std::uint8_t t = item->type & 0x0F;  // the TOC strips the internal flags
    if (log_type_size(t) == 0) {
        return Error::kBadValue;
    }
    return std::optional<TocItem>(
        TocItem{item->id, static_cast<LogType>(t), item->group, item->name});
}

namespace {
Result<Packet> block_ops(std::uint8_t cmd, std::uint8_t block_id,
                         const std::vector<LogVariable>& vars, std::size_t bytes_already) {
    std::size_t bytes = bytes_already;
    ByteWriter w;
    w.u8(cmd);
    w.u8(block_id);
    for (const auto& v : vars) {
        bytes += log_type_size(static_cast<std::uint8_t>(v.fetch_as));
        w.u8(static_cast<std::uint8_t>(static_cast<std::uint8_t>(v.fetch_as) |
                                       (static_cast<std::uint8_t>(v.stored_as) << 4)));
        w.u16(v.id);
    }
    if (bytes > kMaxBlockBytes) {
        return Error::kTooLong;
    }
    return w.packet(Port::kLog, kControlChannel);
}
}  // namespace

Result<Packet> create_block(std::uint8_t block_id, const std::vector<LogVariable>& vars) {
    return block_ops(static_cast<std::uint8_t>(LogCommand::kCreateBlockV2), block_id, vars, 0);
}

Result<Packet> append_block(std::uint8_t block_id, const std::vector<LogVariable>& vars,
                            std::size_t bytes_already) {
    return block_ops(static_cast<std::uint8_t>(LogCommand::kAppendBlockV2), block_id, vars,
                     bytes_already);
}

Result<Packet> start_block(std::uint8_t block_id, std::uint32_t period_ms) {
    if (period_ms < 10 || period_ms > 2550) {
        return Error::kBadValue;
    }
    const std::array<std::uint8_t, 3> b{static_cast<std::uint8_t>(LogCommand::kStartBlock),
                                        block_id, static_cast<std::uint8_t>(period_ms / 10)};
    return Packet::make(Port::kLog, kControlChannel, b);
}

Packet start_block_v2(std::uint8_t block_id, std::uint16_t period_ms) {
    const std::array<std::uint8_t, 4> b{static_cast<std::uint8_t>(LogCommand::kStartBlockV2),
                                        block_id, static_cast<std::uint8_t>(period_ms),
                                        static_cast<std::uint8_t>(period_ms >> 8)};
    return must(Packet::make(Port::kLog, kControlChannel, b));
}

Packet stop_block(std::uint8_t block_id) {
    const std::array<std::uint8_t, 2> b{static_cast<std::uint8_t>(LogCommand::kStopBlock),
                                        block_id};
    return must(Packet::make(Port::kLog, kControlChannel, b));
}

Packet delete_block(std::uint8_t block_id) {
    const std::array<std::uint8_t, 2> b{static_cast<std::uint8_t>(LogCommand::kDeleteBlock),
                                        block_id};
    return must(Packet::make(Port::kLog, kControlChannel, b));
}

Packet reset_log() {
    const std::array<std::uint8_t, 1> b{static_cast<std::uint8_t>(LogCommand::kReset)};
    return must(Packet::make(Port::kLog, kControlChannel, b));
}

Result<ControlReply> decode_control_reply(const Packet& p) {
    const auto fields =
        open_fields<std::uint8_t, std::uint8_t, std::uint8_t>(p, Port::kLog, kControlChannel);
    if (const auto* e = std::get_if<Error>(&fields)) {
        return *e;
    }
    const auto [cmd, id, result] = std::get<0>(fields);
    if (cmd < 2 || cmd > 8) {
        return Error::kUnknownCommand;
    }
    if (!known_errno(result)) {
        return Error::kBadValue;
    }
    return ControlReply{static_cast<LogCommand>(cmd), id, static_cast<LogErrno>(result)};
}

Result<std::uint8_t> log_data_block(const Packet& p) {
    if (!on(p, kDataChannel)) {
        return Error::kWrongPort;
    }
    if (p.payload().size() < 4) {
        return Error::kTooShort;
    }
    return p.payload()[0];
}

Result<LogData> decode_log_data(const Packet& p, const std::vector<LogType>& layout) {
    auto opened = open_payload(p, Port::kLog, kDataChannel);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    ByteReader& r = std::get<ByteReader>(opened);
    const auto id = r.u8();
    const auto t0 = r.u8();
    const auto t1 = r.u8();
    const auto t2 = r.u8();
    if (!id || !t0 || !t1 || !t2) {
        return Error::kTooShort;
    }
    LogData d{*id, static_cast<std::uint32_t>(*t0 | (*t1 << 8) | (*t2 << 16)), {}};
    d.values.reserve(layout.size());
    for (const LogType t : layout) {
        std::optional<double> v;
        switch (t) {
            case LogType::kUint8:
                if (const auto x = r.u8()) v = *x;
                break;
            case LogType::kInt8:
                if (const auto x = r.u8()) v = static_cast<std::int8_t>(*x);
                break;
            case LogType::kUint16:
                if (const auto x = r.u16()) v = *x;
                break;
            case LogType::kInt16:
                if (const auto x = r.i16()) v = *x;
                break;
            case LogType::kUint32:
                if (const auto x = r.u32()) v = *x;
                break;
            case LogType::kInt32:
                if (const auto x = r.u32()) v = static_cast<std::int32_t>(*x);
                break;
            case LogType::kFloat:
                if (const auto x = r.f32()) v = *x;
                break;
            case LogType::kFp16:
                if (const auto x = r.u16()) v = half_to_float(*x);
                break;
            default:
                return Error::kBadValue;
        }
        if (!v) {
            return Error::kTooShort;
        }
        d.values.push_back(*v);
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return d;
}

Result<Packet> encode_log_data(std::uint8_t block_id, std::uint32_t timestamp_ms,
                               const std::vector<LogType>& layout,
                               const std::vector<double>& values) {
    if (layout.size() != values.size()) {
        return Error::kBadValue;
    }
    ByteWriter w;
    w.u8(block_id);
    w.u8(static_cast<std::uint8_t>(timestamp_ms));
    w.u8(static_cast<std::uint8_t>(timestamp_ms >> 8));
    w.u8(static_cast<std::uint8_t>(timestamp_ms >> 16));
    for (std::size_t i = 0; i < layout.size(); ++i) {
        const double v = values[i];
        switch (layout[i]) {
            case LogType::kUint8:
                w.u8(clamp_cast<std::uint8_t>(v));
                break;
            case LogType::kInt8:
                w.u8(static_cast<std::uint8_t>(clamp_cast<std::int8_t>(v)));
                break;
            case LogType::kUint16:
                w.u16(clamp_cast<std::uint16_t>(v));
                break;
            case LogType::kInt16:
                w.i16(clamp_cast<std::int16_t>(v));
                break;
            case LogType::kUint32:
                w.u32(clamp_cast<std::uint32_t>(v));
                break;
            case LogType::kInt32:
                w.u32(static_cast<std::uint32_t>(clamp_cast<std::int32_t>(v)));
                break;
            case LogType::kFloat:
                w.f32(static_cast<float>(v));
                break;
            case LogType::kFp16:
                w.u16(float_to_half(static_cast<float>(v)));
                break;
            default:
                return Error::kBadValue;
        }
    }
    return w.packet(Port::kLog, kDataChannel);
}

}  // namespace cfguard::gateway::crtp
