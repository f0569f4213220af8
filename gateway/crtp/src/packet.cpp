// SPDX-License-Identifier: Apache-2.0
#include "cfguard/crtp/packet.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

namespace cfguard::gateway::crtp {

Result<Packet> Packet::make(Port port, std::uint8_t channel,
                            std::span<const std::uint8_t> payload) {
    if (payload.size() > kMaxPayload) {
        return Error::kTooLong;
    }
    if (channel > 3) {
        return Error::kBadValue;
    }
    Packet p;
    p.header_ = static_cast<std::uint8_t>((static_cast<std::uint8_t>(port) << 4) | channel);
    p.size_ = static_cast<std::uint8_t>(payload.size());
    std::copy(payload.begin(), payload.end(), p.data_.begin());
    return p;
}

Result<Packet> Packet::parse(std::span<const std::uint8_t> bytes) {
    if (bytes.empty()) {
        return Error::kEmpty;
    }
    if (bytes.size() - 1 > kMaxPayload) {
        return Error::kTooLong;
    }
    Packet p;
    p.header_ = bytes[0];
    p.size_ = static_cast<std::uint8_t>(bytes.size() - 1);
    std::copy(bytes.begin() + 1, bytes.end(), p.data_.begin());
    return p;
}

Packet Packet::with_link_bits(std::uint8_t bits) const {
    Packet p = *this;
    p.header_ = static_cast<std::uint8_t>((header_ & 0xF3) | ((bits & 0x03) << 2));
    return p;
}

std::size_t Packet::serialize(std::span<std::uint8_t, kMaxPayload + 1> out) const {
    out[0] = header_;
    std::copy(data_.begin(), data_.begin() + size_, out.begin() + 1);
    return size_ + 1u;
}

std::optional<std::uint8_t> ByteReader::u8() {
    if (remaining() < 1) {
        return std::nullopt;
    }
    return b_[pos_++];
}

std::optional<std::uint16_t> ByteReader::u16() {
    if (remaining() < 2) {
        return std::nullopt;
    }
    const auto v = static_cast<std::uint16_t>(b_[pos_] | (b_[pos_ + 1] << 8));
    pos_ += 2;
    return v;
}

std::optional<std::uint32_t> ByteReader::u32() {
    if (remaining() < 4) {
        return std::nullopt;
    }
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) {
        v = (v << 8) | b_[pos_ + static_cast<std::size_t>(i)];
    }
    pos_ += 4;
    return v;
}

std::optional<std::int16_t> ByteReader::i16() {
    const auto v = u16();
    return v ? std::optional<std::int16_t>(static_cast<std::int16_t>(*v)) : std::nullopt;
}

std::optional<float> ByteReader::f32() {
    const auto v = u32();
    return v ? std::optional<float>(std::bit_cast<float>(*v)) : std::nullopt;
}

std::optional<std::string_view> ByteReader::cstring() {
    const auto rest_bytes = rest();
    const auto nul = std::find(rest_bytes.begin(), rest_bytes.end(), std::uint8_t{0});
    if (nul == rest_bytes.end()) {
        return std::nullopt;
    }
    const auto len = static_cast<std::size_t>(nul - rest_bytes.begin());
    const std::string_view s(reinterpret_cast<const char*>(rest_bytes.data()), len);
    pos_ += len + 1;
    return s;
}

bool ByteWriter::bytes(std::span<const std::uint8_t> v) {
    if (!ok_ || size_ + v.size() > buf_.size()) {
        ok_ = false;
        return false;
    }
    std::copy(v.begin(), v.end(), buf_.begin() + static_cast<std::ptrdiff_t>(size_));
    size_ += v.size();
    return true;
}

bool ByteWriter::u8(std::uint8_t v) { return bytes(std::span<const std::uint8_t>(&v, 1)); }

bool ByteWriter::u16(std::uint16_t v) {
    const std::array<std::uint8_t, 2> b{static_cast<std::uint8_t>(v),
                                        static_cast<std::uint8_t>(v >> 8)};
    return bytes(b);
}

bool ByteWriter::u32(std::uint32_t v) {
    const std::array<std::uint8_t, 4> b{
        static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
        static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 24)};
    return bytes(b);
}

bool ByteWriter::i16(std::int16_t v) { return u16(static_cast<std::uint16_t>(v)); }

bool ByteWriter::f32(float v) { return u32(std::bit_cast<std::uint32_t>(v)); }

Result<Packet> ByteWriter::packet(Port port, std::uint8_t channel) const {
    if (!ok_) {
        return Error::kTooLong;
    }
    return Packet::make(port, channel, data());
}

Result<ByteReader> open_payload(const Packet& p, Port port, std::uint8_t channel,
                                std::optional<std::uint8_t> command) {
    if (p.port() != static_cast<std::uint8_t>(port) || p.channel() != channel) {
        return Error::kWrongPort;
    }
    ByteReader r(p.payload());
    if (command) {
        const auto first = r.u8();
        if (!first) {
            return Error::kTooShort;
        }
        if (*first != *command) {
            return Error::kUnknownCommand;
        }
    }
    return r;
}

Result<std::optional<TocEntry>> read_toc_entry(ByteReader& r) {
    if (r.remaining() == 0) {
        return std::optional<TocEntry>{};
    }
    const auto id = r.u16();
    const auto type = r.u8();
    if (!id || !type) {
        return Error::kTooShort;
    }
    const auto group = r.cstring();
    const auto name = group ? r.cstring() : std::nullopt;
    if (!group || !name || group->empty() || name->empty() || !valid_utf8(*group) ||
        !valid_utf8(*name)) {
        return Error::kBadName;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return std::optional<TocEntry>(TocEntry{*id, *type, std::string(*group), std::string(*name)});
}

Result<std::optional<TocEntry>> open_toc_entry(const Packet& p, Port port, std::uint8_t channel,
                                               std::uint8_t command) {
    auto opened = open_payload(p, port, channel, command);
    if (const auto* e = std::get_if<Error>(&opened)) {
        return *e;
    }
    return read_toc_entry(std::get<ByteReader>(opened));
}

bool valid_utf8(std::string_view s) {
    std::size_t i = 0;
    while (i < s.size()) {
        const auto c = static_cast<unsigned char>(s[i]);
        std::size_t continuation = 0;
        if (c < 0x80) {
            continuation = 0;
        } else if ((c & 0xE0) == 0xC0 && c >= 0xC2) {
            continuation = 1;
        } else if ((c & 0xF0) == 0xE0) {
            continuation = 2;
        } else if ((c & 0xF8) == 0xF0 && c <= 0xF4) {
            continuation = 3;
        } else {
            return false;
        }
        if (i + continuation >= s.size() && continuation > 0) {
            return false;  // truncated sequence
        }
        for (std::size_t k = 1; k <= continuation; ++k) {
            if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) {
                return false;
            }
        }
        i += continuation + 1;
    }
    return true;
}

}  // namespace cfguard::gateway::crtp
