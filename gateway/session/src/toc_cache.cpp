// SPDX-License-Identifier: Apache-2.0
// TOCs by CRC on disk, as cflib's rw_cache keeps them.
#include "cfguard/session/session.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "session_internal.hpp"

namespace cfguard::gateway::session {

using namespace detail;

const TocEntry* Toc::find(std::string_view full_name) const {
    for (const auto& e : entries) {
        if (e.group.size() + 1 + e.name.size() == full_name.size() &&
            full_name.substr(0, e.group.size()) == e.group && full_name[e.group.size()] == '.' &&
            full_name.substr(e.group.size() + 1) == e.name) {
            return &e;
        }
    }
    return nullptr;
}

// ---- TOC cache ----

std::filesystem::path TocCache::path(std::string_view kind, std::uint32_t crc) const {
    return dir_ / (std::string(kind) + "-" + hex8(crc) + ".json");
}

std::optional<Toc> TocCache::load(std::string_view kind, std::uint32_t crc) const {
    std::ifstream f(path(kind, crc), std::ios::binary);
    if (!f) {
        return std::nullopt;
    }
    const auto j = nlohmann::json::parse(f, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object() || !j.contains("crc") || !j["crc"].is_number_unsigned() ||
        j["crc"].get<std::uint64_t>() != crc || !j.contains("entries") ||
        !j["entries"].is_array()) {
        return std::nullopt;
    }
    Toc toc;
    toc.crc = crc;
    for (const auto& e : j["entries"]) {
        if (!e.is_array() || e.size() != 3 || !e[0].is_number_unsigned() ||
            e[0].get<std::uint64_t>() > 0xFF || !e[1].is_string() || !e[2].is_string()) {
            return std::nullopt;
        }
        toc.entries.push_back({static_cast<std::uint16_t>(toc.entries.size()),
                               e[0].get<std::uint8_t>(), e[1].get<std::string>(),
                               e[2].get<std::string>()});
    }
    return toc;
}

bool TocCache::store(std::string_view kind, const Toc& toc, std::string* error) const {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    nlohmann::json entries = nlohmann::json::array();
    for (const auto& e : toc.entries) {
        entries.push_back({e.type, e.group, e.name});
    }
    const nlohmann::json j{{"crc", toc.crc}, {"entries", entries}};
    // Written aside and renamed, so a reader never sees half a file.
    const auto target = path(kind, toc.crc);
    const auto temp = std::filesystem::path(target).concat(".tmp");
    {
        std::ofstream f(temp, std::ios::binary | std::ios::trunc);
        f << j.dump() << '\n';
        if (!f) {
            if (error != nullptr) {
                *error = "cannot write " + temp.string();
            }
            return false;
        }
    }
    std::filesystem::rename(temp, target, ec);
    if (ec && error != nullptr) {
        *error = "cannot write " + target.string() + ": " + ec.message();
    }
    return !ec;
}

}  // namespace cfguard::gateway::session
