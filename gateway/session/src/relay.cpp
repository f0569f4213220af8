// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/relay.hpp"

#include <algorithm>
#include <array>

#include "cfguard/crtp/log.hpp"

namespace cfguard::gateway::session {

namespace {
using crtp::Packet;
using crtp::Port;

constexpr std::uint8_t code(crtp::LogCommand c) { return static_cast<std::uint8_t>(c); }
constexpr std::uint8_t kCreate = code(crtp::LogCommand::kCreateBlock);
constexpr std::uint8_t kAppend = code(crtp::LogCommand::kAppendBlock);
constexpr std::uint8_t kDelete = code(crtp::LogCommand::kDeleteBlock);
constexpr std::uint8_t kStart = code(crtp::LogCommand::kStartBlock);
constexpr std::uint8_t kStop = code(crtp::LogCommand::kStopBlock);
constexpr std::uint8_t kReset = code(crtp::LogCommand::kReset);
constexpr std::uint8_t kCreateV2 = code(crtp::LogCommand::kCreateBlockV2);
constexpr std::uint8_t kAppendV2 = code(crtp::LogCommand::kAppendBlockV2);
constexpr std::uint8_t kStartV2 = code(crtp::LogCommand::kStartBlockV2);
constexpr std::uint8_t kEnoent = static_cast<std::uint8_t>(crtp::LogErrno::kNoEntry);
constexpr std::uint8_t kEnomem = static_cast<std::uint8_t>(crtp::LogErrno::kNoMemory);
constexpr std::uint8_t kEexist = static_cast<std::uint8_t>(crtp::LogErrno::kExists);
constexpr std::size_t kEchoesKept = 16;

bool is_create(std::uint8_t cmd) { return cmd == kCreate || cmd == kCreateV2; }

/// `p` with payload byte `at` replaced, its header (link bits included) kept.
Packet with_byte(const Packet& p, std::size_t at, std::uint8_t value) {
    std::array<std::uint8_t, Packet::kMaxPayload + 1> raw{};
    const std::size_t n = p.serialize(raw);
    raw[1 + at] = value;
    return std::get<Packet>(Packet::parse(std::span<const std::uint8_t>(raw.data(), n)));
}

Packet control_reply(std::uint8_t cmd, std::uint8_t id, std::uint8_t result) {
    const std::array<std::uint8_t, 3> b{cmd, id, result};
    return std::get<Packet>(Packet::make(Port::kLog, 1, b));
}

/// The period a start asks for, in ms: legacy starts in 10 ms units, v2 in ms.
std::optional<std::uint32_t> start_period_ms(const Packet& p) {
    const auto b = p.payload();
    if (b[0] == kStart && b.size() == 3) {
        return std::uint32_t{b[2]} * 10u;
    }
    if (b[0] == kStartV2 && b.size() == 4) {
        return static_cast<std::uint32_t>(b[2] | (b[3] << 8));
    }
    return std::nullopt;
}

Uplink route_of(const Packet& p) {
    const auto b = p.payload();
    return uplink_route(p.port(), p.channel(),
                        b.empty() ? std::nullopt : std::optional<std::uint8_t>(b[0]));
}
}  // namespace

void Relay::answer(Out& out, const Packet& p) {
    ++stats_.answered;
    ++stats_.to_client;
    out.to_client.push_back(p);
}

void Relay::to_vehicle(Out& out, const Packet& p) {
    ++stats_.to_vehicle;
    out.to_vehicle.push_back(p);
}

void Relay::tell(Out& out, std::string_view text) {
    // Console text in packets of at most 30 bytes, as the firmware splits its own.
    for (std::size_t at = 0; at < text.size(); at += Packet::kMaxPayload) {
        const auto part = text.substr(at, Packet::kMaxPayload);
        out.to_client.push_back(std::get<Packet>(Packet::make(
            Port::kConsole, 0, {reinterpret_cast<const std::uint8_t*>(part.data()), part.size()})));
        ++stats_.to_client;
    }
}

double Relay::client_pps() const {
    double pps = 0.0;
    for (const auto& [id, b] : blocks_) {
        pps += b.pps;
    }
    return pps;
}

std::optional<std::uint8_t> Relay::free_vehicle_id() const {
    // From the top down, as the gateway counts its own from 1 up.
    for (int id = 255; id >= 0; --id) {
        const auto v = static_cast<std::uint8_t>(id);
        const bool gateway = std::find(v_.gateway_blocks.begin(), v_.gateway_blocks.end(), v) !=
                             v_.gateway_blocks.end();
        const bool ours = deleting_.contains(v) ||
                          std::any_of(blocks_.begin(), blocks_.end(),
                                      [v](const auto& b) { return b.second.vehicle_id == v; });
        if (!gateway && !ours) {
            return v;
        }
    }
    return std::nullopt;
}

std::map<std::uint8_t, Relay::Block>::iterator Relay::by_vehicle_id(std::uint8_t id) {
    return std::find_if(blocks_.begin(), blocks_.end(),
                        [id](const auto& b) { return b.second.vehicle_id == id; });
}

void Relay::attach(RelayVehicle v, Out& out) {
    v_ = std::move(v);
    vehicle_attached_ = true;
    deleting_.clear();  // the session reset the vehicle's logging at connect
    echoes_.clear();
    if (blocks_.empty()) {
        log_crc_ = v_.log_toc.crc;
        return;
    }
    if (log_crc_ != v_.log_toc.crc) {
        blocks_.clear();
        log_crc_ = v_.log_toc.crc;
        tell(out, "cfguard: " + vehicle_ +
                      " came back with another log TOC; your log blocks are gone, connect "
                      "again\n");
        return;
    }
    // The vehicle forgot every block at the reconnect: the client's are made again, under ids
    // the gateway's new blocks leave free, and their replies kept from the client.
    for (auto& [client_id, b] : blocks_) {
        b.vehicle_id = 0;
    }
    for (auto it = blocks_.begin(); it != blocks_.end();) {
        const auto id = free_vehicle_id();
        if (!id) {
            it = blocks_.erase(it);
            continue;
        }
        Block& b = it->second;
        b.vehicle_id = *id;
        b.replies_to_swallow = 0;
        for (auto& s : b.setup) {
            s = with_byte(s, 1, *id);
            to_vehicle(out, s);
            ++b.replies_to_swallow;
        }
        if (b.start) {
            b.start = with_byte(*b.start, 1, *id);
            to_vehicle(out, *b.start);
            ++b.replies_to_swallow;
        }
        ++stats_.blocks_recreated;
        ++it;
    }
}

void Relay::from_client(const Packet& p, Clock::time_point now, Out& out) {
    ++stats_.from_client;
    last_client_ = now;
    const Uplink route = route_of(p);
    if (route == Uplink::kNull) {
        // cflib's scan probe: a vehicle answers it whether or not its link is up.
        if (p.payload().empty()) {
            answer(out, p);
        }
        return;
    }
    if (!vehicle_attached_) {
        ++stats_.not_connected;
        return;
    }
    switch (route) {
        case Uplink::kForward:
        case Uplink::kEmergency:
            to_vehicle(out, p);
            return;
        case Uplink::kEcho: {
            const auto b = p.payload();
            echoes_.emplace_back(b.begin(), b.end());
            if (echoes_.size() > kEchoesKept) {
                echoes_.erase(echoes_.begin());  // lost on the way: never claimed
            }
            to_vehicle(out, p);
            return;
        }
        case Uplink::kCommand:
            if (holding_) {
                ++stats_.held;
                return;
            }
            to_vehicle(out, p);
            return;
        case Uplink::kLogToc:
        case Uplink::kParamToc: {
            const bool log = route == Uplink::kLogToc;
            const Toc& toc = log ? v_.log_toc : v_.param_toc;
            const Port port = log ? Port::kLog : Port::kParam;
            const auto b = p.payload();
            if (b.size() == 1 && b[0] == 0x03) {
                const auto count = static_cast<std::uint16_t>(toc.entries.size());
                answer(out, log ? crtp::toc_info_reply(
                                      crtp::TocInfo{count, toc.crc, toc.max_blocks, toc.max_ops})
                                : crtp::param_toc_info_reply(crtp::ParamTocInfo{count, toc.crc}));
                return;
            }
            if (b.size() == 3 && b[0] == 0x02) {
                const std::size_t id = b[1] | (b[2] << 8);
                if (id >= toc.entries.size()) {
                    answer(out, crtp::toc_item_absent(port));
                    return;
                }
                const TocEntry& e = toc.entries[id];
                const auto item = crtp::toc_item_reply(port, e.id, e.type, e.group, e.name);
                if (const auto* reply = std::get_if<Packet>(&item)) {
                    answer(out, *reply);
                    return;
                }
            }
            to_vehicle(out, p);  // v1 commands and the unknown: the vehicle's own answer
            return;
        }
        case Uplink::kLogControl:
            log_control(p, out);
            return;
        case Uplink::kRefused:
            ++stats_.refused;
            return;
        case Uplink::kNull:
            return;
    }
}

void Relay::log_control(const Packet& p, Out& out) {
    const auto b = p.payload();
    if (b.empty()) {
        to_vehicle(out, p);
        return;
    }
    const std::uint8_t cmd = b[0];
    if (cmd == kReset) {
        // The client's reset is of its own blocks only: the gateway's stay.
        for (const auto& [client_id, block] : blocks_) {
            deleting_.insert(block.vehicle_id);
            to_vehicle(out, crtp::delete_block(block.vehicle_id));
        }
        blocks_.clear();
        answer(out, control_reply(kReset, b.size() > 1 ? b[1] : std::uint8_t{0}, 0));
        return;
    }
    if (b.size() < 2) {
        to_vehicle(out, p);  // the vehicle answers a malformed command as it does
        return;
    }
    const std::uint8_t client_id = b[1];
    auto found = blocks_.find(client_id);
    if (is_create(cmd)) {
        if (found == blocks_.end()) {
            const auto id = free_vehicle_id();
            if (!id) {
                ++stats_.refused_blocks;
                answer(out, control_reply(cmd, client_id, kEnomem));
                return;
            }
            found = blocks_.emplace(client_id, Block{*id, {}, std::nullopt, 0.0, 0}).first;
        }
        // Created again under the same id: the vehicle says EEXIST, as it would to the client.
        const Packet sent = with_byte(p, 1, found->second.vehicle_id);
        if (found->second.setup.empty()) {
            found->second.setup.push_back(sent);
        }
        to_vehicle(out, sent);
        return;
    }
    if (found == blocks_.end()) {
        answer(out, control_reply(cmd, client_id, kEnoent));
        return;
    }
    Block& block = found->second;
    const Packet sent = with_byte(p, 1, block.vehicle_id);
    if (cmd == kAppend || cmd == kAppendV2) {
        block.setup.push_back(sent);
    } else if (cmd == kStart || cmd == kStartV2) {
        if (const auto period = start_period_ms(p)) {
            const double pps = *period > 0 ? 1000.0 / *period : 0.0;
            if (v_.gateway_pps + client_pps() - block.pps + pps > v_.budget_pps) {
                // The gateway's detection profile is never what makes room.
                ++stats_.refused_blocks;
                answer(out, control_reply(cmd, client_id, kEnomem));
                return;
            }
            block.pps = pps;
            block.start = sent;
        }
    } else if (cmd == kStop) {
        block.pps = 0.0;
        block.start.reset();
    }
    to_vehicle(out, sent);
}

bool Relay::claim(const Packet& p, Out& out) {
    if (!vehicle_attached_) {
        return false;
    }
    const auto b = p.payload();
    if (p.port() == static_cast<std::uint8_t>(Port::kLink) && p.channel() == 0) {
        const auto echo = std::find_if(echoes_.begin(), echoes_.end(), [&](const auto& e) {
            return std::equal(e.begin(), e.end(), b.begin(), b.end());
        });
        if (echo == echoes_.end()) {
            return false;  // the gateway's own ping
        }
        echoes_.erase(echo);
        ++stats_.to_client;
        out.to_client.push_back(p);
        return true;
    }
    if (p.port() != static_cast<std::uint8_t>(Port::kLog) || b.empty()) {
        return false;
    }
    if (p.channel() == 2) {
        const auto block = by_vehicle_id(b[0]);
        if (block == blocks_.end()) {
            return deleting_.contains(b[0]);  // a reset block's last samples: nobody's now
        }
        ++stats_.to_client;
        out.to_client.push_back(with_byte(p, 0, block->first));
        return true;
    }
    if (p.channel() != 1 || b.size() < 2) {
        return false;
    }
    const std::uint8_t cmd = b[0];
    const std::uint8_t id = b[1];
    if (deleting_.contains(id)) {
        if (cmd == kDelete) {
            deleting_.erase(id);
        }
        return true;
    }
    const auto it = by_vehicle_id(id);
    if (it == blocks_.end()) {
        return false;
    }
    Block& block = it->second;
    if (block.replies_to_swallow > 0) {
        --block.replies_to_swallow;  // the set-up made again: the client asked nothing
        return true;
    }
    ++stats_.to_client;
    out.to_client.push_back(with_byte(p, 1, it->first));
    const std::uint8_t result = b.size() > 2 ? b[2] : std::uint8_t{0};
    if ((is_create(cmd) && result != 0 && result != kEexist) || cmd == kDelete) {
        blocks_.erase(it);
    } else if ((cmd == kStart || cmd == kStartV2) && result != 0) {
        block.pps = 0.0;
        block.start.reset();
    }
    return true;
}

void Relay::forward(const Packet& p, Clock::time_point now, Out& out) {
    if (!vehicle_attached_ || !client_attached(now)) {
        return;
    }
    ++stats_.to_client;
    out.to_client.push_back(p);
}

void Relay::hold(std::string_view why, Out& out) {
    if (holding_) {
        return;
    }
    holding_ = true;
    if (last_client_) {
        tell(out, "cfguard: " + vehicle_ + " is under a " + std::string(why) +
                      " override; your setpoints and commands are held back until it ends\n");
    }
}

void Relay::release(Out& out) {
    if (!holding_) {
        return;
    }
    holding_ = false;
    if (last_client_) {
        tell(out, "cfguard: " + vehicle_ +
                      " override ended; send a new command or setpoint stream to fly\n");
    }
}

}  // namespace cfguard::gateway::session
