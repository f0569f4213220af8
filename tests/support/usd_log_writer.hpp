// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "cfguard/core/usd_log.hpp"

namespace cfguard::test {

/// Writes a uSD log byte by byte as the firmware's usddeck.c lays it out (reference §12).
class LogWriter {
public:
    explicit LogWriter(std::uint16_t version = 2, std::uint8_t magic = 0xBC)
        : version_(version), bytes_{magic, 0, 0, 0, 0} {
        std::memcpy(&bytes_[1], &version, 2);  // the event type count is patched by type()
    }
    void type(std::uint16_t id, const std::string& name, const std::vector<std::string>& vars) {
        ++types_;
        std::memcpy(&bytes_[3], &types_, 2);
        u16(id);
        str(name);
        u16(static_cast<std::uint16_t>(vars.size()));
        for (const auto& v : vars) {
            str(v);
        }
    }
    void record(std::uint16_t id, std::uint64_t t) {
        u16(id);
        if (version_ == 1) {
            raw(static_cast<std::uint32_t>(t));
        } else {
            raw(t);
        }
    }
    template <typename T>
    void raw(T v) {
        const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
        bytes_.insert(bytes_.end(), p, p + sizeof(T));
    }
    void u16(std::uint16_t v) { raw(v); }
    void str(const std::string& s) {
        bytes_.insert(bytes_.end(), s.begin(), s.end());
        bytes_.push_back(0);
    }
    /// The file: the bytes so far and their CRC-32.
    std::vector<std::uint8_t> finish() const {
        std::vector<std::uint8_t> out = bytes_;
        const std::uint32_t crc = core::crc32(bytes_);
        const auto* p = reinterpret_cast<const std::uint8_t*>(&crc);
        out.insert(out.end(), p, p + 4);
        return out;
    }

private:
    std::uint16_t version_;
    std::uint16_t types_ = 0;
    std::vector<std::uint8_t> bytes_;
};

}  // namespace cfguard::test
