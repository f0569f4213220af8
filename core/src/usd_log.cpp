// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/usd_log.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace cfguard::core {

namespace {

template <typename T>
T load(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;  // the format and every host we build for are little-endian
}
static_assert(std::endian::native == std::endian::little);

/// IEEE 754 binary16 to double.
double half_to_double(std::uint16_t h) {
    const int sign = (h & 0x8000U) != 0 ? -1 : 1;
    const int exp = (h >> 10U) & 0x1F;
    const int frac = h & 0x3FF;
    if (exp == 0) {
        return sign * std::ldexp(frac, -24);
    }
    if (exp == 31) {
        return frac == 0 ? sign * std::numeric_limits<double>::infinity()
                         : std::numeric_limits<double>::quiet_NaN();
    }
    return sign * std::ldexp(frac + 1024, exp - 25);
}

double read_value(const std::uint8_t* p, char type) {
    switch (type) {
        case 'b':
            return load<std::int8_t>(p);
        case 'B':
            return load<std::uint8_t>(p);
        case 'h':
            return load<std::int16_t>(p);
        case 'H':
            return load<std::uint16_t>(p);
        case 'i':
            return load<std::int32_t>(p);
        case 'I':
            return load<std::uint32_t>(p);
        case 'q':
            return static_cast<double>(load<std::int64_t>(p));
        case 'Q':
            return static_cast<double>(load<std::uint64_t>(p));
        case 'f':
            return load<float>(p);
        case 'd':
            return load<double>(p);
        case 'e':
            return half_to_double(load<std::uint16_t>(p));
        default:
            return 0.0;  // open() admits no other letter
    }
}

/// A NUL-terminated string at `pos`; advances past the NUL. nullopt when no NUL before `end`.
std::optional<std::string_view> read_string(std::span<const std::uint8_t> d, std::size_t& pos,
                                            std::size_t end) {
    const std::size_t start = pos;
    while (pos < end && d[pos] != 0) {
        ++pos;
    }
    if (pos >= end) {
        return std::nullopt;
    }
    const std::string_view s(reinterpret_cast<const char*>(d.data() + start), pos - start);
    ++pos;
    return s;
}

}  // namespace

std::size_t usd_type_size(char type) {
    switch (type) {
        case 'b':
        case 'B':
            return 1;
        case 'h':
        case 'H':
        case 'e':
            return 2;
        case 'i':
        case 'I':
        case 'f':
            return 4;
        case 'q':
        case 'Q':
        case 'd':
            return 8;
        default:
            return 0;
    }
}

std::optional<UsdLog> UsdLog::open(std::span<const std::uint8_t> data, UsdLogError& error) {
    // Magic, version, type count, and the CRC after the records.
    constexpr std::size_t kFixed = 1 + 2 + 2 + 4;
    if (data.empty() || data[0] != kMagic) {
        error = {0, data.empty() ? "empty file, not a uSD log"
                                 : "not a uSD log: first byte is not 0xBC"};
        return std::nullopt;
    }
    if (data.size() < kFixed) {
        error = {data.size(), "file ends inside the header"};
        return std::nullopt;
    }
    UsdLog log(data);
    const std::size_t end = data.size() - 4;
    log.version_ = load<std::uint16_t>(&data[1]);
    if (log.version_ != 1 && log.version_ != 2) {
        error = {1, "unsupported version " + std::to_string(log.version_) + " (1 or 2)"};
        return std::nullopt;
    }
    const std::uint16_t types = load<std::uint16_t>(&data[3]);
    std::size_t pos = 5;
    const auto cut = [&](std::size_t at) {
        error = {at, "header cut short (file ends inside event type " +
                         std::to_string(log.events_.size()) + ")"};
    };
    for (std::uint16_t i = 0; i < types; ++i) {
        UsdEventType ev;
        if (pos + 2 > end) {
            cut(pos);
            return std::nullopt;
        }
        ev.id = load<std::uint16_t>(&data[pos]);
        pos += 2;
        const auto name = read_string(data, pos, end);
        if (!name || pos + 2 > end) {
            cut(pos);
            return std::nullopt;
        }
        ev.name = *name;
        const std::uint16_t vars = load<std::uint16_t>(&data[pos]);
        pos += 2;
        if (vars > UsdRecord::kMaxVariables) {
            error = {pos - 2, "event type '" + ev.name + "' has " + std::to_string(vars) +
                                  " variables (at most " +
                                  std::to_string(UsdRecord::kMaxVariables) + ")"};
            return std::nullopt;
        }
        for (std::uint16_t v = 0; v < vars; ++v) {
            const std::size_t at = pos;
            const auto desc = read_string(data, pos, end);
            if (!desc) {
                cut(at);
                return std::nullopt;
            }
            // "name(T)": the decoders take name = desc[:-3] and T = desc[-2].
            if (desc->size() < 4 || desc->back() != ')' || (*desc)[desc->size() - 3] != '(') {
                error = {at, "variable '" + std::string(*desc) + "' of event '" + ev.name +
                                 "' is not of the form name(T)"};
                return std::nullopt;
            }
            UsdVariable var;
            var.name = desc->substr(0, desc->size() - 3);
            var.type = (*desc)[desc->size() - 2];
            var.size = usd_type_size(var.type);
            if (var.size == 0) {
                error = {at + desc->size() - 2, std::string("unknown type code '") + var.type +
                                                    "' of variable '" + var.name + "' of event '" +
                                                    ev.name + "'"};
                return std::nullopt;
            }
            ev.payload_size += var.size;
            ev.variables.push_back(std::move(var));
        }
        if (log.index_of(ev.id)) {
            error = {pos, "event id " + std::to_string(ev.id) + " appears twice in the header"};
            return std::nullopt;
        }
        const auto at = std::lower_bound(log.ids_.begin(), log.ids_.end(),
                                         std::pair<std::uint16_t, std::size_t>{ev.id, 0});
        log.ids_.insert(at, {ev.id, log.events_.size()});
        log.events_.push_back(std::move(ev));
    }
    log.records_offset_ = pos;
    log.pos_ = pos;
    log.crc_stored_ = load<std::uint32_t>(&data[end]);
    log.crc_computed_ = crc32(data.first(end));
    return log;
}

std::optional<std::size_t> UsdLog::index_of(std::uint16_t id) const {
    const auto it =
        std::lower_bound(ids_.begin(), ids_.end(), std::pair<std::uint16_t, std::size_t>{id, 0});
    if (it == ids_.end() || it->first != id) {
        return std::nullopt;
    }
    return it->second;
}

bool UsdLog::next(UsdRecord& out) {
    const std::size_t end = data_.size() - 4;
    if (damage_ || pos_ >= end) {
        return false;
    }
    const std::size_t stamp = version_ == 1 ? 4 : 8;
    const std::size_t left = end - pos_;
    if (left < 2 + stamp) {
        damage_ = UsdLogError{pos_, "last record cut short (" + std::to_string(left) +
                                        " bytes before the CRC, a record header needs " +
                                        std::to_string(2 + stamp) + ")"};
        return false;
    }
    const std::uint16_t id = load<std::uint16_t>(&data_[pos_]);
    const auto index = index_of(id);
    if (!index) {
        damage_ = UsdLogError{
            pos_, "record with event id " + std::to_string(id) + " that the header does not name"};
        return false;
    }
    const UsdEventType& ev = events_[*index];
    if (left < 2 + stamp + ev.payload_size) {
        damage_ = UsdLogError{
            pos_, "last record (" + ev.name + ") cut short: " + std::to_string(left) + " of " +
                      std::to_string(2 + stamp + ev.payload_size) + " bytes before the CRC"};
        return false;
    }
    out.event = *index;
    out.offset = pos_;
    const std::uint8_t* p = &data_[pos_ + 2];
    // Version 1 stamped milliseconds (the decoders leave them as they are), version 2 us.
    out.t_us =
        version_ == 1 ? std::uint64_t{load<std::uint32_t>(p)} * 1000U : load<std::uint64_t>(p);
    p += stamp;
    for (std::size_t i = 0; i < ev.variables.size(); ++i) {
        out.values[i] = read_value(p, ev.variables[i].type);
        p += ev.variables[i].size;
    }
    pos_ += 2 + stamp + ev.payload_size;
    return true;
}

}  // namespace cfguard::core
