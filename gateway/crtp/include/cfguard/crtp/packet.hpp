// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <variant>

namespace cfguard::gateway::crtp {

/// Why bytes were refused. Every decoder returns one of these instead of reading out of bounds.
enum class Error : std::uint8_t {
    kEmpty,           // no header byte
    kTooLong,         // more than 30 payload bytes
    kTooShort,        // fewer bytes than the message needs
    kTrailingBytes,   // more bytes than the message has
    kWrongPort,       // not the port/channel this decoder is for
    kUnknownCommand,  // a command or type byte this protocol version does not define
    kBadValue,        // a field outside its range (log type, errno, quaternion index, ...)
    kBadName,         // a TOC name that is not NUL-terminated, empty or not UTF-8
    kBadCrc,          // a cfguard message whose CRC does not match
    kUnknownVersion,  // a cfguard message of a version this build does not speak
};
inline constexpr std::array<std::string_view, 10> kErrorNames{
    "empty",           "too_long",  "too_short", "trailing_bytes", "wrong_port",
    "unknown_command", "bad_value", "bad_name",  "bad_crc",        "unknown_version"};

template <typename T>
using Result = std::variant<T, Error>;

/// CRTP ports (reference §1.2).
enum class Port : std::uint8_t {
    kConsole = 0,
    kParam = 2,
    kCommander = 3,
    kMemory = 4,
    kLog = 5,
    kLocalization = 6,
    kGenericSetpoint = 7,
    kHighLevel = 8,
    kSupervisor = 9,
    kPlatform = 13,
    kLink = 15,
};

/// One CRTP packet: a header byte (port bits 7..4, link bits 3..2, channel bits 1..0) and at
/// most 30 payload bytes (reference §1.1). A value type; the payload is stored inline.
class Packet {
public:
    static constexpr std::size_t kMaxPayload = 30;

    /// Validates the size before copying anything.
    static Result<Packet> make(Port port, std::uint8_t channel,
                               std::span<const std::uint8_t> payload);
    /// A packet as received: header byte then payload.
    static Result<Packet> parse(std::span<const std::uint8_t> bytes);

    [[nodiscard]] std::uint8_t header() const { return header_; }
    [[nodiscard]] std::uint8_t port() const { return header_ >> 4; }
    [[nodiscard]] std::uint8_t channel() const { return header_ & 0x03; }
    [[nodiscard]] std::uint8_t link_bits() const { return (header_ >> 2) & 0x03; }
    /// Port 15 channel 3 ((h & 0xF3) == 0xF3): out-of-band link traffic, to be ignored.
    [[nodiscard]] bool is_null() const { return (header_ & 0xF3) == 0xF3; }
    [[nodiscard]] std::span<const std::uint8_t> payload() const { return {data_.data(), size_}; }
    /// cflib sets the link bits to 11 on everything it sends (reference §1.1).
    [[nodiscard]] Packet with_link_bits(std::uint8_t bits) const;
    /// Header then payload, as sent.
    [[nodiscard]] std::size_t serialize(std::span<std::uint8_t, kMaxPayload + 1> out) const;

    bool operator==(const Packet& o) const {
        return header_ == o.header_ && size_ == o.size_ &&
               std::equal(data_.begin(), data_.begin() + size_, o.data_.begin());
    }

private:
    std::uint8_t header_ = 0xFF;
    std::uint8_t size_ = 0;
    std::array<std::uint8_t, kMaxPayload> data_{};
};

/// Little-endian reading that never passes the end: every read returns nullopt past it.
class ByteReader {
public:
    explicit ByteReader(std::span<const std::uint8_t> b) : b_(b) {}
    std::optional<std::uint8_t> u8();
    std::optional<std::uint16_t> u16();
    std::optional<std::uint32_t> u32();
    std::optional<std::int16_t> i16();
    std::optional<float> f32();
    /// A NUL-terminated string within the remaining bytes.
    std::optional<std::string_view> cstring();
    /// One fixed-size field by type: u8, u16, u32, i16 or f32.
    template <class T>
    std::optional<T> read() {
        if constexpr (std::is_same_v<T, std::uint8_t>) {
            return u8();
        } else if constexpr (std::is_same_v<T, std::uint16_t>) {
            return u16();
        } else if constexpr (std::is_same_v<T, std::uint32_t>) {
            return u32();
        } else if constexpr (std::is_same_v<T, std::int16_t>) {
            return i16();
        } else {
            static_assert(std::is_same_v<T, float>, "no wire form for this type");
            return f32();
        }
    }
    [[nodiscard]] std::size_t remaining() const { return b_.size() - pos_; }
    [[nodiscard]] std::span<const std::uint8_t> rest() const { return b_.subspan(pos_); }

private:
    std::span<const std::uint8_t> b_;
    std::size_t pos_ = 0;
};

/// Little-endian writing into at most 30 bytes; false once it would overflow.
class ByteWriter {
public:
    bool u8(std::uint8_t v);
    bool u16(std::uint16_t v);
    bool u32(std::uint32_t v);
    bool i16(std::int16_t v);
    bool f32(float v);
    bool bytes(std::span<const std::uint8_t> v);
    [[nodiscard]] bool ok() const { return ok_; }
    [[nodiscard]] std::span<const std::uint8_t> data() const { return {buf_.data(), size_}; }
    /// The packet, or kTooLong if anything overflowed.
    [[nodiscard]] Result<Packet> packet(Port port, std::uint8_t channel) const;

private:
    std::array<std::uint8_t, Packet::kMaxPayload> buf_{};
    std::size_t size_ = 0;
    bool ok_ = true;
};

/// The start of every decoder: the packet is on `port` and `channel` and, when given, its first
/// byte is `command` (kWrongPort, kTooShort, kUnknownCommand otherwise). Returns a reader past
/// what was checked.
Result<ByteReader> open_payload(const Packet& p, Port port, std::uint8_t channel,
                                std::optional<std::uint8_t> command = std::nullopt);

/// The fields of a fixed layout, in order, filling the rest exactly: kTooShort when one is
/// missing, kTrailingBytes when bytes are left over.
template <class... T>
Result<std::tuple<T...>> read_exact(ByteReader& r) {
    // Braced initialisation reads the fields left to right.
    const std::tuple<std::optional<T>...> fields{r.read<T>()...};
    if (!std::apply([](const auto&... f) { return (f.has_value() && ...); }, fields)) {
        return Error::kTooShort;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return std::apply([](const auto&... f) { return std::tuple<T...>{*f...}; }, fields);
}

/// open_payload followed by read_exact: the whole decoder of a fixed-layout reply.
template <class... T>
Result<std::tuple<T...>> open_fields(const Packet& p, Port port, std::uint8_t channel,
                                     std::optional<std::uint8_t> command = std::nullopt) {
    auto opened = open_payload(p, port, channel, command);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    return read_exact<T...>(std::get<ByteReader>(opened));
}

/// A TOC entry as the log and param TOCs send it: [id u16, type, group\0, name\0], names
/// non-empty UTF-8; nullopt when nothing follows (the reply for an id beyond the TOC).
struct TocEntry {
    std::uint16_t id;
    std::uint8_t type;
    std::string group;
    std::string name;
};
Result<std::optional<TocEntry>> read_toc_entry(ByteReader& r);
/// open_payload followed by read_toc_entry: a TOC item reply, log or param.
Result<std::optional<TocEntry>> open_toc_entry(const Packet& p, Port port, std::uint8_t channel,
                                               std::uint8_t command);

/// True when the bytes are structurally valid UTF-8 (lead and continuation bytes).
bool valid_utf8(std::string_view s);

}  // namespace cfguard::gateway::crtp
