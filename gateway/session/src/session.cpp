// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/session.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace cfguard::gateway::session {

using crtp::Packet;
using crtp::Port;

namespace {

bool on(const Packet& p, Port port, std::uint8_t channel) {
    return p.port() == static_cast<std::uint8_t>(port) && p.channel() == channel;
}

std::string hex8(std::uint32_t v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08x", v);
    return buf;
}

std::string error_name(crtp::Error e) {
    return std::string(crtp::kErrorNames[static_cast<std::size_t>(e)]);
}

const char* errno_text(crtp::LogErrno e) {
    switch (e) {
        case crtp::LogErrno::kOk:
            return "ok";
        case crtp::LogErrno::kNoEntry:
            return "no such block or variable (ENOENT)";
        case crtp::LogErrno::kTooBig:
            return "block too big: values exceed 26 bytes (E2BIG)";
        case crtp::LogErrno::kNoExec:
            return "command not supported (ENOEXEC)";
        case crtp::LogErrno::kNoMemory:
            return "out of log blocks or operations (ENOMEM)";
        case crtp::LogErrno::kExists:
            return "block id in use (EEXIST)";
    }
    return "unknown errno";
}

}  // namespace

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

// ---- session ----

Session::Session(std::unique_ptr<link::Link> link, SessionOptions options, const Clock& clock)
    : link_(std::move(link)), options_(std::move(options)), clock_(clock) {
    last_rx_ = clock_.now();
    last_ping_ = last_rx_;
}

void Session::count_error(crtp::Error) { ++stats_.malformed; }

bool Session::send(const Packet& p) { return link_->send(p.with_link_bits(3)); }

void Session::keep_alive() {
    const auto now = clock_.now();
    if (now - last_ping_ >= options_.ping_interval) {
        last_ping_ = now;
        const double t = std::chrono::duration<double>(now.time_since_epoch()).count();
        send(crtp::link_ping(t));
    }
}

std::optional<Packet> Session::receive_until(Clock::time_point deadline) {
    for (;;) {
        keep_alive();
        const auto now = clock_.now();
        if (now >= deadline) {
            return std::nullopt;
        }
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
        const auto wait =
            std::min(std::max(left, std::chrono::milliseconds(1)), options_.ping_interval);
        if (auto p = link_->receive(wait)) {
            last_rx_ = clock_.now();
            lost_ = false;
            return p;
        }
    }
}

std::optional<Packet> Session::request(const Packet& req, const Match& match) {
    for (int attempt = 0; attempt < options_.attempts; ++attempt) {
        if (attempt > 0) {
            ++stats_.resent;
        }
        send(req);
        const auto deadline = clock_.now() + options_.request_timeout;
        while (auto p = receive_until(deadline)) {
            if (match(*p)) {
                return p;
            }
            dispatch(*p);
        }
    }
    return std::nullopt;
}

void Session::dispatch(const Packet& p) {
    if (p.is_null() || (intercept && intercept(p))) {
        return;
    }
    if (on(p, Port::kLog, 2)) {
        const auto id = crtp::log_data_block(p);
        const auto found = std::holds_alternative<std::uint8_t>(id)
                               ? blocks_.find(std::get<std::uint8_t>(id))
                               : blocks_.end();
        if (found == blocks_.end()) {
            ++stats_.unexpected;  // a block of an earlier connection, or noise
            return;
        }
        auto decoded = crtp::decode_log_data(p, found->second.layout);
        if (const auto* e = std::get_if<crtp::Error>(&decoded)) {
            count_error(*e);
            return;
        }
        auto& data = std::get<crtp::LogData>(decoded);
        Block& b = found->second;
        if (b.last_ms && b.spec.period_ms > 0) {
            const std::uint32_t gap = (data.timestamp_ms - *b.last_ms) & 0xFFFFFFu;
            if (2 * gap > 3 * b.spec.period_ms) {
                ++stats_.log_gaps;
            }
        }
        b.last_ms = data.timestamp_ms;
        ++stats_.log_samples;
        if (on_log) {
            on_log(LogSample{data.block_id, &b.spec.name, &b.spec.variables, data.timestamp_ms,
                             std::move(data.values)});
        }
        return;
    }
    if (on(p, Port::kPlatform, crtp::kAppChannel) && p.payload().size() >= 2) {
        const auto type = static_cast<crtp::AppMessage>(p.payload()[1]);
        if (type == crtp::AppMessage::kInnovationBatch) {
            auto batch = crtp::decode_innovations(p);
            if (const auto* e = std::get_if<crtp::Error>(&batch)) {
                count_error(*e);
            } else {
                ++stats_.innovation_batches;
                if (on_innovations) {
                    on_innovations(std::get<crtp::InnovationBatch>(batch));
                }
            }
            return;
        }
        if (type == crtp::AppMessage::kOverrideAck) {
            auto ack = crtp::decode_override_ack(p);
            if (const auto* e = std::get_if<crtp::Error>(&ack)) {
                count_error(*e);
            } else {
                ++stats_.acks;
                if (on_ack) {
                    on_ack(std::get<crtp::OverrideAck>(ack));
                }
            }
            return;
        }
    }
    if (on(p, Port::kLink, 0)) {
        return;  // our own ping, echoed
    }
    ++stats_.unexpected;
    if (on_other) {
        on_other(p);
    }
}

std::optional<std::string> Session::fetch_toc(bool log) {
    const char* kind = log ? "log" : "param";
    const Port port = log ? Port::kLog : Port::kParam;
    // The TOC's size and CRC, asked again after a download to see it did not change meanwhile.
    crtp::TocInfo limits{};
    const auto toc_info =
        [&]() -> std::variant<std::pair<std::uint16_t, std::uint32_t>, std::string> {
        const auto info_reply = request(
            log ? crtp::toc_info_request() : crtp::param_toc_info_request(), [&](const Packet& p) {
                return on(p, port, 0) && !p.payload().empty() && p.payload()[0] == 0x03;
            });
        if (!info_reply) {
            return std::string("no reply to the ") + kind + " TOC info request";
        }
        if (log) {
            const auto info = crtp::decode_toc_info(*info_reply);
            if (const auto* e = std::get_if<crtp::Error>(&info)) {
                return "malformed log TOC info: " + error_name(*e);
            }
            limits = std::get<crtp::TocInfo>(info);
            return std::pair{limits.count, limits.crc};
        }
        const auto info = crtp::decode_param_toc_info(*info_reply);
        if (const auto* e = std::get_if<crtp::Error>(&info)) {
            return "malformed param TOC info: " + error_name(*e);
        }
        return std::pair{std::get<crtp::ParamTocInfo>(info).count,
                         std::get<crtp::ParamTocInfo>(info).crc};
    };
    const auto first = toc_info();
    if (const auto* e = std::get_if<std::string>(&first)) {
        return *e;
    }
    const auto [count, crc] = std::get<0>(first);
    Toc& toc = log ? log_toc_ : param_toc_;
    std::optional<TocCache> cache;
    if (options_.toc_cache) {
        cache.emplace(*options_.toc_cache);
        if (auto cached = cache->load(kind, crc); cached && cached->entries.size() == count) {
            toc = std::move(*cached);
            toc.max_blocks = limits.max_blocks;
            toc.max_ops = limits.max_ops;
            ++stats_.toc_cache_hits;
            return std::nullopt;
        }
    }
    toc = Toc{crc, {}, limits.max_blocks, limits.max_ops};
    for (std::uint16_t id = 0; id < count; ++id) {
        const auto reply =
            request(log ? crtp::toc_item_request(id) : crtp::param_toc_item_request(id),
                    [&](const Packet& p) {
                        const auto b = p.payload();
                        return on(p, port, 0) && !b.empty() && b[0] == 0x02 &&
                               (b.size() < 3 || (b[1] | (b[2] << 8)) == id);
                    });
        if (!reply) {
            return std::string("no reply for ") + kind + " TOC item " + std::to_string(id);
        }
        std::optional<TocEntry> entry;
        if (log) {
            const auto item = crtp::decode_toc_item(*reply);
            if (const auto* e = std::get_if<crtp::Error>(&item)) {
                return std::string("malformed log TOC item ") + std::to_string(id) + ": " +
                       error_name(*e);
            }
            if (const auto& i = std::get<std::optional<crtp::TocItem>>(item)) {
                entry = TocEntry{i->id, static_cast<std::uint8_t>(i->type), i->group, i->name};
            }
        } else {
            const auto item = crtp::decode_param_toc_item(*reply);
            if (const auto* e = std::get_if<crtp::Error>(&item)) {
                return std::string("malformed param TOC item ") + std::to_string(id) + ": " +
                       error_name(*e);
            }
            if (const auto& i = std::get<std::optional<crtp::ParamTocItem>>(item)) {
                entry = TocEntry{i->id, i->type.code, i->group, i->name};
            }
        }
        if (!entry || entry->id != id) {
            return std::string(kind) + " TOC item " + std::to_string(id) +
                   " is missing although the TOC has " + std::to_string(count);
        }
        toc.entries.push_back(std::move(*entry));
    }
    // A vehicle rebooted into other firmware mid-download would leave a TOC of two halves.
    const auto again = toc_info();
    if (const auto* e = std::get_if<std::string>(&again)) {
        return *e;
    }
    if (std::get<0>(again) != std::pair{count, crc}) {
        ++stats_.toc_changed;
        toc = Toc{};
        char text[160];
        std::snprintf(text, sizeof text,
                      "the %s TOC changed while it was downloaded (CRC %08x, %u entries, then "
                      "%08x, %u): did the vehicle reboot? Not cached; connect again",
                      kind, crc, static_cast<unsigned>(count), std::get<0>(again).second,
                      static_cast<unsigned>(std::get<0>(again).first));
        return std::string(text);
    }
    if (cache) {
        cache->store(kind, toc);  // a cache that cannot be written only costs time next connect
    }
    return std::nullopt;
}

std::optional<std::string> Session::connect() {
    info_ = VehicleInfo{};
    lost_ = false;
    last_rx_ = clock_.now();
    const auto source =
        request(crtp::link_source_request(), [](const Packet& p) { return on(p, Port::kLink, 1); });
    if (!source) {
        return "no reply from the vehicle (link source request)";
    }
    const auto text = crtp::decode_link_source(*source);
    if (!std::holds_alternative<std::string>(text) ||
        std::get<std::string>(text).rfind("Bitcraze Crazyflie", 0) != 0) {
        return "the other end does not say it is a Crazyflie";
    }
    const auto version_of = [](std::uint8_t cmd) {
        return [cmd](const Packet& p) {
            return on(p, Port::kPlatform, 1) && !p.payload().empty() && p.payload()[0] == cmd;
        };
    };
    const auto version = request(crtp::protocol_version_request(), version_of(0x00));
    if (!version) {
        return "no reply to the protocol version request";
    }
    const auto v = crtp::decode_protocol_version(*version);
    if (const auto* e = std::get_if<crtp::Error>(&v)) {
        return "malformed protocol version reply: " + error_name(*e);
    }
    info_.protocol_version = std::get<std::int32_t>(v);
    if (info_.protocol_version < 4) {
        return "protocol version " + std::to_string(info_.protocol_version) +
               " is too old: cfguard needs the v2 TOC (4 or later)";
    }
    if (const auto fw = request(crtp::firmware_version_request(), version_of(0x01))) {
        const auto t = crtp::decode_firmware_version(*fw);
        info_.firmware = std::holds_alternative<std::string>(t) ? std::get<std::string>(t) : "";
    }
    if (const auto dev = request(crtp::device_type_request(), version_of(0x02))) {
        const auto t = crtp::decode_device_type(*dev);
        info_.device = std::holds_alternative<std::string>(t) ? std::get<std::string>(t) : "";
    }
    const auto reset = request(crtp::reset_log(), [](const Packet& p) {
        return on(p, Port::kLog, 1) && !p.payload().empty() && p.payload()[0] == 0x05;
    });
    if (!reset) {
        return "no reply to the log reset";
    }
    blocks_.clear();
    next_block_id_ = 1;
    innovations_ = false;
    if (auto e = fetch_toc(true)) {
        return e;
    }
    const auto mem = request(
        std::get<Packet>(Packet::make(Port::kMemory, 0, std::array<std::uint8_t, 1>{0x01})),
        [](const Packet& p) {
            return on(p, Port::kMemory, 0) && !p.payload().empty() && p.payload()[0] == 0x01;
        });
    if (!mem) {
        return "no reply to the memory count request";
    }
    if (const auto count = crtp::decode_mem_count(*mem);
        std::holds_alternative<std::uint8_t>(count)) {
        read_memories(std::get<std::uint8_t>(count));
    }
    if (auto e = fetch_toc(false)) {
        return e;
    }
    if (param_toc_.find("cfguard.ext") != nullptr) {
        const auto ext = read_param("cfguard.ext");
        if (const auto* e = std::get_if<std::string>(&ext)) {
            return "cannot read cfguard.ext: " + *e;
        }
        info_.extension = static_cast<int>(std::get<double>(ext));
    }
    // The decks, as cflib reads them: one read-only `deck.bc<Name>` param per known deck, 1
    // when the deck was detected at boot.
    info_.decks.clear();
    std::vector<std::string> deck_params;
    for (const auto& e : param_toc_.entries) {
        if (e.group == "deck" && e.name.starts_with("bc")) {
            deck_params.push_back(e.name);
        }
    }
    for (const auto& name : deck_params) {
        const auto found = read_param("deck." + name);
        if (const auto* e = std::get_if<std::string>(&found)) {
            return "cannot read deck." + name + ": " + *e;
        }
        if (std::get<double>(found) != 0.0) {
            info_.decks.push_back(name);
        }
    }
    return std::nullopt;
}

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

std::optional<std::string> Session::reconnect() {
    std::vector<LogBlockSpec> specs;
    for (const auto& [id, b] : blocks_) {
        specs.push_back(b.spec);
    }
    const bool innovations = innovations_;
    if (auto e = connect()) {
        return e;
    }
    for (const auto& spec : specs) {
        const auto added = add_block(spec);
        if (const auto* e = std::get_if<std::string>(&added)) {
            return "block " + spec.name + ": " + *e;
        }
    }
    return innovations ? subscribe_innovations() : std::nullopt;
}

std::variant<double, std::string> Session::read_param(std::string_view full_name) {
    const TocEntry* e = param_toc_.find(full_name);
    if (e == nullptr) {
        return "no param " + std::string(full_name);
    }
    const std::uint16_t id = e->id;
    const auto reply = request(crtp::param_read_request(id), [id](const Packet& p) {
        const auto b = p.payload();
        return on(p, Port::kParam, 1) && b.size() >= 2 && (b[0] | (b[1] << 8)) == id;
    });
    if (!reply) {
        return "no reply reading " + std::string(full_name);
    }
    const auto v = crtp::decode_param_read(*reply, crtp::ParamType{e->type});
    if (const auto* err = std::get_if<crtp::Error>(&v)) {
        count_error(*err);
        return "malformed reply reading " + std::string(full_name) + ": " + error_name(*err);
    }
    const auto& pv = std::get<crtp::ParamValue>(v);
    if (pv.status != 0 || !pv.value) {
        return "the vehicle refused to read " + std::string(full_name) + " (errno " +
               std::to_string(pv.status) + ")";
    }
    return *pv.value;
}

std::variant<double, std::string> Session::write_param(std::string_view full_name, double value) {
    const TocEntry* e = param_toc_.find(full_name);
    if (e == nullptr) {
        return "no param " + std::string(full_name);
    }
    const crtp::ParamType type{e->type};
    if (type.read_only()) {
        return std::string(full_name) + " is read-only";
    }
    const auto req = crtp::param_write_request(e->id, type, value);
    if (std::holds_alternative<crtp::Error>(req)) {
        return "value out of range for " + std::string(full_name);
    }
    const std::uint16_t id = e->id;
    const auto reply = request(std::get<Packet>(req), [id](const Packet& p) {
        const auto b = p.payload();
        return on(p, Port::kParam, 2) && b.size() >= 2 && (b[0] | (b[1] << 8)) == id;
    });
    if (!reply) {
        return "no reply writing " + std::string(full_name);
    }
    const auto v = crtp::decode_param_write_ack(*reply, type);
    if (const auto* err = std::get_if<crtp::Error>(&v)) {
        count_error(*err);
        return "malformed ack writing " + std::string(full_name) + ": " + error_name(*err);
    }
    const auto& pv = std::get<crtp::ParamValue>(v);
    if (pv.status != 0 || !pv.value) {
        return "the vehicle refused to write " + std::string(full_name);
    }
    return *pv.value;
}

std::variant<std::uint8_t, std::string> Session::add_block(const LogBlockSpec& spec) {
    if (spec.variables.empty()) {
        return std::string("a block needs at least one variable");
    }
    if (!spec.fetch_as.empty() && spec.fetch_as.size() != spec.variables.size()) {
        return std::string("fetch_as must name a type for every variable");
    }
    if (spec.period_ms == 0 || spec.period_ms > 0xFFFF) {
        return std::string("the period must be 1..65535 ms");
    }
    std::vector<crtp::LogVariable> vars;
    std::vector<crtp::LogType> layout;
    for (std::size_t i = 0; i < spec.variables.size(); ++i) {
        const TocEntry* e = log_toc_.find(spec.variables[i]);
        if (e == nullptr) {
            return "no log variable " + spec.variables[i];
        }
        const auto stored = static_cast<crtp::LogType>(e->type);
        const auto fetch = spec.fetch_as.empty() ? stored : spec.fetch_as[i];
        vars.push_back({fetch, stored, e->id});
        layout.push_back(fetch);
    }
    if (blocks_.size() >= 16 || next_block_id_ == 0) {
        return std::string("out of log blocks");
    }
    std::size_t bytes = 0;
    for (const auto t : layout) {
        bytes += crtp::log_type_size(static_cast<std::uint8_t>(t));
    }
    if (bytes > 26) {
        return "the values of " + spec.name + " exceed the 26 bytes of a log packet";
    }
    const std::uint8_t id = next_block_id_;
    const auto control = [id](std::uint8_t cmd) -> Match {
        return [id, cmd](const Packet& p) {
            const auto b = p.payload();
            return on(p, Port::kLog, 1) && b.size() >= 2 && b[0] == cmd && b[1] == id;
        };
    };
    // A request carries 9 variables at most (2 + 9 x 3 bytes): the rest go in APPEND_BLOCK_V2.
    // An append that had to be resent may have been applied twice, which no reply would show:
    // then the block is deleted and built again (without safelink, resending is all a lossy
    // link offers).
    constexpr std::size_t kVarsPerRequest = 9;
    std::optional<std::string> error;
    for (int attempt = 0; attempt < options_.attempts; ++attempt) {
        error.reset();
        bool doubtful = false;
        std::size_t bytes_sent = 0;
        for (std::size_t first = 0; first < vars.size() && !error; first += kVarsPerRequest) {
            const std::vector<crtp::LogVariable> part(
                vars.begin() + static_cast<std::ptrdiff_t>(first),
                vars.begin() +
                    static_cast<std::ptrdiff_t>(std::min(vars.size(), first + kVarsPerRequest)));
            const bool creating = first == 0;
            const auto req =
                creating ? crtp::create_block(id, part) : crtp::append_block(id, part, bytes_sent);
            if (std::holds_alternative<crtp::Error>(req)) {
                return "cannot encode block " + spec.name;
            }
            for (const auto& v : part) {
                bytes_sent += crtp::log_type_size(static_cast<std::uint8_t>(v.fetch_as));
            }
            const std::uint64_t resent_before = stats_.resent;
            const auto reply = request(std::get<Packet>(req), control(creating ? 0x06 : 0x07));
            if (!reply) {
                return "no reply creating block " + spec.name;
            }
            const bool resent = stats_.resent > resent_before;
            const auto cr = crtp::decode_control_reply(*reply);
            if (const auto* err = std::get_if<crtp::Error>(&cr)) {
                return "malformed reply creating " + spec.name + ": " + error_name(*err);
            }
            const auto result = std::get<crtp::ControlReply>(cr).result;
            // EEXIST on a resent create means the first one arrived (cflib does the same).
            if (result != crtp::LogErrno::kOk &&
                !(creating && result == crtp::LogErrno::kExists && resent)) {
                error = "the vehicle refused block " + spec.name + ": " + errno_text(result);
                doubtful = !creating && resent;
            } else if (!creating && resent) {
                doubtful = true;
            }
        }
        if (!doubtful) {
            break;
        }
        request(crtp::delete_block(id), control(0x02));
        error = "block " + spec.name + " could not be built reliably over this link";
    }
    if (error) {
        if (vars.size() > kVarsPerRequest) {
            request(crtp::delete_block(id), control(0x02));
        }
        return *error;
    }
    ++next_block_id_;
    blocks_[id] = Block{spec, layout, std::nullopt};
    const auto started = request(
        crtp::start_block_v2(id, static_cast<std::uint16_t>(spec.period_ms)), control(0x08));
    if (!started) {
        return "no reply starting block " + spec.name;
    }
    const auto sr = crtp::decode_control_reply(*started);
    if (!std::holds_alternative<crtp::ControlReply>(sr) ||
        std::get<crtp::ControlReply>(sr).result != crtp::LogErrno::kOk) {
        blocks_.erase(id);
        return "the vehicle refused to start block " + spec.name;
    }
    return id;
}

std::optional<std::string> Session::stop_block(std::uint8_t id) {
    if (blocks_.find(id) == blocks_.end()) {
        return "no block " + std::to_string(id);
    }
    const auto reply = request(crtp::stop_block(id), [id](const Packet& p) {
        const auto b = p.payload();
        return on(p, Port::kLog, 1) && b.size() >= 2 && b[0] == 0x04 && b[1] == id;
    });
    if (!reply) {
        return "no reply stopping block " + std::to_string(id);
    }
    blocks_.erase(id);
    return std::nullopt;
}

std::vector<std::uint8_t> Session::block_ids() const {
    std::vector<std::uint8_t> ids;
    for (const auto& [id, b] : blocks_) {
        ids.push_back(id);
    }
    return ids;
}

double Session::log_load_pps() const {
    double pps = 0.0;
    for (const auto& [id, b] : blocks_) {
        pps += 1000.0 / b.spec.period_ms;
    }
    return pps;
}

double Session::downlink_pps() const {
    return log_load_pps() + (innovations_ ? kInnovationStreamPps : 0.0);
}

std::optional<std::string> Session::budget_warning() const {
    const double pps = downlink_pps();
    if (pps <= options_.downlink_budget_pps) {
        return std::nullopt;
    }
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "the log blocks%s need %.0f packets/s, more than the link's %.0f: samples "
                  "will be late or lost",
                  innovations_ ? " and innovations" : "", pps, options_.downlink_budget_pps);
    return std::string(buf);
}

std::optional<std::string> Session::subscribe_innovations() {
    if (info_.extension == 0) {
        return std::string("the vehicle has no cfguard supervisor extension (no cfguard.ext)");
    }
    const auto r = write_param("cfguard.innovations", 1.0);
    if (const auto* e = std::get_if<std::string>(&r)) {
        return *e;
    }
    innovations_ = true;
    return std::nullopt;
}

std::optional<std::string> Session::send_override(const crtp::Override& o) {
    if (info_.extension == 0) {
        return std::string("the vehicle has no cfguard supervisor extension");
    }
    const auto p = crtp::encode_override(o);
    if (const auto* e = std::get_if<crtp::Error>(&p)) {
        return "cannot encode the override: " + error_name(*e);
    }
    if (!send(std::get<Packet>(p))) {
        return std::string("the link refused the override");
    }
    return std::nullopt;
}

bool Session::poll(std::chrono::milliseconds timeout) {
    const auto deadline = clock_.now() + timeout;
    while (auto p = receive_until(deadline)) {
        dispatch(*p);
    }
    if (clock_.now() - last_rx_ > options_.link_timeout) {
        lost_ = true;
    }
    return !lost_;
}

bool Session::drain(std::size_t max_packets) {
    keep_alive();
    for (std::size_t i = 0; i < max_packets; ++i) {
        auto p = link_->receive(std::chrono::milliseconds(0));
        if (!p) {
            break;
        }
        last_rx_ = clock_.now();
        lost_ = false;
        dispatch(*p);
    }
    if (clock_.now() - last_rx_ > options_.link_timeout) {
        lost_ = true;
    }
    return !lost_;
}

}  // namespace cfguard::gateway::session
