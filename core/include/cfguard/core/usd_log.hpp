// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cfguard/core/crc32.hpp"

namespace cfguard::core {

/// The Crazyflie uSD-card event log (reference §12; the firmware's `usddeck.c` writes it):
///
///   u8 0xBC | u16 version (1, 2) | u16 event types
///   per type: u16 id | name NUL | u16 variables | per variable "name(T)" NUL
///   records: u16 id | timestamp (v2: u64 us, v1: u32 ms) | variables, packed little-endian
///   u32 CRC-32 (zlib) of every byte before it
///
/// T is a Python struct letter: b B h H i I q Q f d, and e (IEEE half).
struct UsdVariable {
    std::string name;
    char type = 'f';
    std::size_t size = 4;  // [bytes]
    /// Whether the value is integral (printed without a fraction).
    [[nodiscard]] bool integral() const { return type != 'f' && type != 'd' && type != 'e'; }
};

struct UsdEventType {
    std::uint16_t id = 0;  // 0xFFFF: fixedFrequency
    std::string name;
    std::vector<UsdVariable> variables;
    std::size_t payload_size = 0;  // [bytes] sum of the variables' sizes
};

/// Where and why a log could not be read (further).
struct UsdLogError {
    std::size_t offset = 0;  // [bytes] from the start of the file
    std::string what;
};

/// One decoded record. `values` holds the variables in header order, as doubles (every
/// integer type the format has fits a double exactly except u64/i64 beyond 2^53).
struct UsdRecord {
    static constexpr std::size_t kMaxVariables = 64;
    std::size_t event = 0;  // index into UsdLog::events()
    std::uint64_t t_us = 0;
    std::size_t offset = 0;  // [bytes] where the record starts
    std::array<double, kMaxVariables> values{};
};

/// Decodes a uSD log held in memory. The header is parsed by `open`; records are read one at a
/// time by `next`. A damaged body (a record cut short, an id not in the header) ends the
/// records there: everything before it is delivered and `damage()` says where. A CRC that does
/// not match is reported by `crc_ok()` once the records are read. Pure: no I/O, no allocation
/// per record. Not thread safe.
class UsdLog {
public:
    static constexpr std::uint8_t kMagic = 0xBC;

    /// Parses the header; an error names the byte offset (wrong magic, unknown version, an
    /// unknown type letter, a header cut short, more than kMaxVariables variables).
    static std::optional<UsdLog> open(std::span<const std::uint8_t> data, UsdLogError& error);

    [[nodiscard]] int version() const { return version_; }
    [[nodiscard]] const std::vector<UsdEventType>& events() const { return events_; }
    /// The offset of the first record.
    [[nodiscard]] std::size_t records_offset() const { return records_offset_; }

    /// The next record into `out`; false at the end of the records or at damage.
    bool next(UsdRecord& out);
    /// Damage that ended the records early, if any.
    [[nodiscard]] const std::optional<UsdLogError>& damage() const { return damage_; }
    /// The CRC stored in the file and the CRC of the bytes before it (computed by `open`).
    [[nodiscard]] std::uint32_t crc_stored() const { return crc_stored_; }
    [[nodiscard]] std::uint32_t crc_computed() const { return crc_computed_; }
    [[nodiscard]] bool crc_ok() const { return crc_stored_ == crc_computed_; }
    [[nodiscard]] std::size_t crc_offset() const { return data_.size() - 4; }

private:
    explicit UsdLog(std::span<const std::uint8_t> data) : data_(data) {}

    std::span<const std::uint8_t> data_;
    int version_ = 2;
    std::vector<UsdEventType> events_;
    /// The event index of an id; nullopt for an id the header does not name.
    [[nodiscard]] std::optional<std::size_t> index_of(std::uint16_t id) const;

    std::vector<std::pair<std::uint16_t, std::size_t>> ids_;  // (id, index), sorted by id
    std::size_t records_offset_ = 0;
    std::size_t pos_ = 0;
    std::optional<UsdLogError> damage_;
    std::uint32_t crc_stored_ = 0;
    std::uint32_t crc_computed_ = 0;
};

/// The size in bytes of a type letter, 0 for a letter the format does not have.
std::size_t usd_type_size(char type);

}  // namespace cfguard::core
