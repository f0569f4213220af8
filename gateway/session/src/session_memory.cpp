// SPDX-License-Identifier: Apache-2.0
// The memories read at connect: the one-wire decks and the Lighthouse base stations.
#include "cfguard/session/session.hpp"

#include <algorithm>

#include "session_internal.hpp"

namespace cfguard::gateway::session {

using namespace detail;

bool VehicleInfo::has_lighthouse_deck() const {
    if (std::find(decks.begin(), decks.end(), "bcLighthouse4") != decks.end()) {
        return true;
    }
    return std::any_of(deck_memories.begin(), deck_memories.end(),
                       [](const crtp::DeckMemory& d) { return d.vid == 0xBC && d.pid == 0x10; });
}

std::string VehicleInfo::deck_names() const {
    std::vector<std::string> names = decks;
    if (names.empty()) {
        for (const auto& d : deck_memories) {
            names.push_back(d.name.empty()
                                ? "vid " + std::to_string(d.vid) + " pid " + std::to_string(d.pid)
                                : d.name);
        }
    }
    std::string s;
    for (const auto& n : names) {
        s += (s.empty() ? "" : ", ") + (n.starts_with("bc") ? n.substr(2) : n);
    }
    return s;
}

void Session::read_memories(std::uint8_t count) {
    for (std::uint8_t id = 0; id < count; ++id) {
        const auto info_reply = request(crtp::mem_info_request(id), [id](const Packet& p) {
            const auto b = p.payload();
            return on(p, Port::kMemory, 0) && b.size() >= 2 && b[0] == 0x02 && b[1] == id;
        });
        const auto info = info_reply ? crtp::decode_mem_info(*info_reply)
                                     : crtp::Result<crtp::MemInfo>(crtp::Error::kTooShort);
        const auto* mi = std::get_if<crtp::MemInfo>(&info);
        if (mi == nullptr) {
            info_.memory_errors.push_back("memory " + std::to_string(id) +
                                          ": no readable info reply");
            continue;
        }
        if (mi->type == crtp::kMemTypeLighthouse) {
            read_lighthouse_memory(id, mi->size);
            continue;
        }
        if (mi->type != crtp::kMemTypeOneWire) {
            continue;
        }
        const auto raw = read_memory(id, 0, crtp::kDeckMemorySize);
        const auto deck = raw ? crtp::decode_deck_memory(*raw)
                              : crtp::Result<crtp::DeckMemory>(crtp::Error::kTooShort);
        if (const auto* d = std::get_if<crtp::DeckMemory>(&deck)) {
            info_.deck_memories.push_back(*d);
        } else {
            info_.memory_errors.push_back(
                "deck memory " + std::to_string(id) + ": " +
                (raw ? error_name(std::get<crtp::Error>(deck)) : std::string("could not be read")));
        }
    }
}

std::optional<std::vector<std::uint8_t>> Session::read_memory(std::uint8_t id,
                                                              std::uint32_t address,
                                                              std::size_t length) {
    std::vector<std::uint8_t> raw;
    while (raw.size() < length) {
        const auto at = static_cast<std::uint32_t>(address + raw.size());
        const auto n = static_cast<std::uint8_t>(std::min(crtp::kMemReadMax, length - raw.size()));
        const auto reply =
            request(std::get<Packet>(crtp::mem_read_request(id, at, n)), [id, at](const Packet& p) {
                const auto b = p.payload();
                return on(p, Port::kMemory, 1) && b.size() >= 5 && b[0] == id &&
                       (b[1] | b[2] << 8 | b[3] << 16 | static_cast<std::uint32_t>(b[4]) << 24) ==
                           at;
            });
        const auto read = reply ? crtp::decode_mem_read(*reply)
                                : crtp::Result<crtp::MemReply>(crtp::Error::kTooShort);
        const auto* r = std::get_if<crtp::MemReply>(&read);
        if (r == nullptr || r->status != 0 || r->data.size() != n) {
            return std::nullopt;
        }
        raw.insert(raw.end(), r->data.begin(), r->data.end());
    }
    return raw;
}

void Session::read_lighthouse_memory(std::uint8_t id, std::uint32_t size) {
    info_.lighthouse.clear();
    const std::size_t stations = crtp::lighthouse_station_count(size);
    if (stations == 0) {
        info_.memory_errors.push_back("lighthouse memory " + std::to_string(id) + ": size " +
                                      std::to_string(size) + " is no whole number of stations");
        return;
    }
    const auto fail = [&](std::size_t bs, const std::string& what) {
        info_.memory_errors.push_back("lighthouse memory " + std::to_string(id) +
                                      ", base station " + std::to_string(bs) + ": " + what);
    };
    // Geometry first, the calibration only where there is a station to calibrate.
    for (std::size_t bs = 0; bs < stations; ++bs) {
        const auto page = static_cast<std::uint32_t>(bs) * crtp::kLighthousePage;
        const auto geo_raw = read_memory(id, page, crtp::kLighthouseGeometrySize);
        if (!geo_raw) {
            fail(bs, "the geometry could not be read");
            continue;
        }
        const auto geo = crtp::decode_lighthouse_geometry(*geo_raw);
        if (const auto* e = std::get_if<crtp::Error>(&geo)) {
            fail(bs, "geometry " + error_name(*e));
            continue;
        }
        LighthouseStation station{static_cast<int>(bs), std::get<crtp::LighthouseGeometry>(geo),
                                  std::nullopt};
        if (!station.geometry.valid) {
            continue;
        }
        const auto cal_raw = read_memory(id, crtp::kLighthouseCalibrationAddress + page,
                                         crtp::kLighthouseCalibrationSize);
        const auto cal = cal_raw
                             ? crtp::decode_lighthouse_calibration(*cal_raw)
                             : crtp::Result<crtp::LighthouseCalibration>(crtp::Error::kTooShort);
        if (const auto* c = std::get_if<crtp::LighthouseCalibration>(&cal)) {
            if (c->valid) {
                station.calibration = *c;
            }
        } else {
            fail(bs, cal_raw ? "calibration " + error_name(std::get<crtp::Error>(cal))
                             : std::string("the calibration could not be read"));
        }
        info_.lighthouse.push_back(station);
    }
}

}  // namespace cfguard::gateway::session
