// SPDX-License-Identifier: Apache-2.0
// The memory port (reference §5): the one-wire deck memories and the Lighthouse memory.
#include "crtp_vehicle_internal.hpp"

#include <algorithm>

namespace cfguard::gateway::sim {

using namespace detail;

void CrtpVehicle::on_memory(const Packet& p, std::vector<Packet>& out) {
    // The one-wire deck memories, then the Lighthouse memory (reference §5): count, info, reads.
    const std::size_t lighthouse_id = deck_memories_.size();
    const std::size_t count = lighthouse_id + (lighthouse_geometry_.empty() ? 0 : 1);
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (p.channel() == 0 && cmd == 0x01 && r.remaining() == 0) {
        out.push_back(reply(Port::kMemory, 0, {0x01, static_cast<std::uint8_t>(count)}));
        return;
    }
    if (p.channel() == 0 && cmd == 0x02) {
        const auto id = r.u8();
        if (!id || r.remaining() != 0 || *id >= count) {
            refuse();
            return;
        }
        const bool lighthouse = *id == lighthouse_id;
        ByteWriter w;
        w.u8(0x02);
        w.u8(*id);
        w.u8(lighthouse ? crtp::kMemTypeLighthouse : crtp::kMemTypeOneWire);
        // handleMemGetSize: the calibration pages' start and the calibrations themselves.
        w.u32(lighthouse ? static_cast<std::uint32_t>(crtp::kLighthouseCalibrationAddress +
                                                      lighthouse_calibration_.size() *
                                                          crtp::kLighthouseCalibrationSize)
                         : static_cast<std::uint32_t>(crtp::kDeckMemorySize));
        w.u32(lighthouse ? 0 : 0xBC000000u + *id);  // a one-wire EEPROM's serial, low word
        w.u32(0);
        out.push_back(reply(Port::kMemory, 0, w));
        return;
    }
    if (p.channel() == 1) {
        const auto id = cmd;
        const auto address = r.u32();
        const auto length = r.u8();
        if (!id || !address || !length || r.remaining() != 0 || *id >= count) {
            refuse();
            return;
        }
        const auto data = *id == lighthouse_id ? lighthouse_read(*address, *length)
                                               : deck_read(*id, *address, *length);
        ByteWriter w;
        w.u8(*id);
        w.u32(*address);
        if (!data) {
            w.u8(5);  // EIO, as crtp_mem.c answers a read its handler refuses
        } else {
            w.u8(0);
            w.bytes(*data);
        }
        out.push_back(reply(Port::kMemory, 1, w));
        return;
    }
    refuse();
}

std::optional<std::span<const std::uint8_t>> CrtpVehicle::deck_read(std::uint8_t id,
                                                                    std::uint32_t address,
                                                                    std::uint8_t length) const {
    if (length > crtp::kMemReadMax || address + length > crtp::kDeckMemorySize) {
        return std::nullopt;
    }
    return std::span<const std::uint8_t>(deck_memories_[id]).subspan(address, length);
}

std::optional<std::span<const std::uint8_t>> CrtpVehicle::lighthouse_read(
    std::uint32_t address, std::uint8_t length) const {
    // handleMemRead: a page per station; a read must stay inside its page's struct.
    const bool calibration = address >= crtp::kLighthouseCalibrationAddress;
    const std::uint32_t offset =
        calibration ? address - crtp::kLighthouseCalibrationAddress : address;
    const std::size_t index = offset / crtp::kLighthousePage;
    const std::size_t in_page = offset % crtp::kLighthousePage;
    const std::size_t size =
        calibration ? crtp::kLighthouseCalibrationSize : crtp::kLighthouseGeometrySize;
    if (length > crtp::kMemReadMax || index >= lighthouse_geometry_.size() ||
        in_page + length > size) {
        return std::nullopt;
    }
    const std::span<const std::uint8_t> page =
        calibration ? std::span<const std::uint8_t>(lighthouse_calibration_[index])
                    : std::span<const std::uint8_t>(lighthouse_geometry_[index]);
    return page.subspan(in_page, length);
}

}  // namespace cfguard::gateway::sim
