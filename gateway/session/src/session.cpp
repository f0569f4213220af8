// SPDX-License-Identifier: Apache-2.0
// The conversation: requests and their replies, dispatch of what arrives, the connect
// sequence, pings and link loss. Log blocks, params, memories and the TOC cache: session_*.cpp
// and toc_cache.cpp.
#include "cfguard/session/session.hpp"

#include <algorithm>

#include "session_internal.hpp"

namespace cfguard::gateway::session {

using namespace detail;

// ---- session ----

Session::Session(std::unique_ptr<link::Link> link, SessionOptions options, const Clock& clock)
    : link_(std::move(link)),
      options_(std::move(options)),
      clock_(clock),
      request_timer_(options_.request_timeout) {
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
            received();
            return p;
        }
    }
}

std::optional<Packet> Session::request(const Packet& req, const Match& match) {
    const auto give_up = clock_.now() + options_.attempts * options_.request_timeout;
    for (int sends = 0;; ++sends) {
        if (sends > 0) {
            ++stats_.resent;
        }
        send(req);
        const auto sent_at = clock_.now();
        const auto deadline = std::min(give_up, sent_at + request_timer_.wait());
        while (auto p = receive_until(deadline)) {
            if (match(*p)) {
                if (sends == 0) {  // a reply after a resend could answer either send
                    request_timer_.on_round_trip(
                        std::chrono::duration_cast<RequestTimer::duration>(clock_.now() - sent_at));
                }
                return p;
            }
            dispatch(*p);
        }
        if (clock_.now() >= give_up) {
            break;
        }
        request_timer_.on_timeout();
    }
    ++stats_.unanswered;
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
        last_log_ = clock_.now();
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
    loss_ = LinkLoss::kNone;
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
    return check_link();
}

bool Session::drain(std::size_t max_packets) {
    keep_alive();
    for (std::size_t i = 0; i < max_packets; ++i) {
        auto p = link_->receive(std::chrono::milliseconds(0));
        if (!p) {
            break;
        }
        received();
        dispatch(*p);
    }
    return check_link();
}

void Session::received() {
    last_rx_ = clock_.now();
    if (loss_ == LinkLoss::kSilent) {
        loss_ = LinkLoss::kNone;  // a packet ends a silence; it does not bring blocks back
    }
}

std::chrono::milliseconds Session::log_limit() const {
    std::chrono::milliseconds limit = options_.log_timeout;
    if (!blocks_.empty()) {
        const auto fastest =
            std::min_element(blocks_.begin(), blocks_.end(), [](const auto& a, const auto& b) {
                return a.second.spec.period_ms < b.second.spec.period_ms;
            });
        limit = std::max(limit, 3 * std::chrono::milliseconds(fastest->second.spec.period_ms));
    }
    return limit;
}

bool Session::check_link() {
    const auto now = clock_.now();
    if (now - last_rx_ > options_.link_timeout) {
        loss_ = LinkLoss::kSilent;
    } else if (loss_ == LinkLoss::kNone && !blocks_.empty() && now - last_log_ > log_limit()) {
        loss_ = LinkLoss::kLogStopped;
    }
    return loss_ == LinkLoss::kNone;
}

}  // namespace cfguard::gateway::session
