// SPDX-License-Identifier: Apache-2.0
// The log port (reference §3): TOC, and blocks created, appended, started, stopped, deleted.
#include "crtp_vehicle_internal.hpp"

#include <algorithm>

namespace cfguard::gateway::sim {

using namespace detail;

void CrtpVehicle::on_log_toc(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (cmd == 0x03 && r.remaining() == 0) {
        out.push_back(crtp::toc_info_reply(crtp::TocInfo{
            static_cast<std::uint16_t>(log_toc_.size()), log_crc_,
            static_cast<std::uint8_t>(kMaxBlocks), static_cast<std::uint8_t>(kMaxOps)}));
        return;
    }
    const auto id = cmd == 0x02 ? r.u16() : std::nullopt;
    if (!id || r.remaining() != 0) {
        refuse();  // v1 TOC commands are gone in 2026.04+ firmware, as here
        return;
    }
    if (*id >= log_toc_.size()) {
        out.push_back(crtp::toc_item_absent(Port::kLog));
    } else {
        const LogVariable& v = log_toc_[*id];
        out.push_back(std::get<Packet>(crtp::toc_item_reply(
            Port::kLog, *id, static_cast<std::uint8_t>(v.type), v.group, v.name)));
    }
}

bool CrtpVehicle::add_variables(Block& b, ByteReader& r, std::uint8_t& error) {
    Block next = b;
    while (r.remaining() > 0) {
        const auto type = r.u8();
        const auto id = r.u16();
        if (!type || !id) {
            error = code(LogErrno::kNoEntry);  // a truncated variable
            return false;
        }
        const std::size_t size = crtp::log_type_size(*type & 0x0F);
        if (*id >= log_toc_.size() || size == 0) {
            error = code(LogErrno::kNoEntry);  // raw-memory variables (0xFFFF) are not simulated
            return false;
        }
        next.vars.push_back(*id);
        next.fetch.push_back(static_cast<LogType>(*type & 0x0F));
        next.bytes += size;
    }
    if (next.bytes > kMaxBlockBytes) {
        error = code(LogErrno::kTooBig);
        return false;
    }
    std::size_t ops = 0;
    for (const auto& [id, block] : blocks_) {
        ops += block.vars.size();
    }
    if (ops - b.vars.size() + next.vars.size() > kMaxOps) {
        error = code(LogErrno::kNoMemory);
        return false;
    }
    b = std::move(next);
    return true;
}

void CrtpVehicle::reset_log() { blocks_.clear(); }

void CrtpVehicle::on_log_control(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (!cmd) {
        refuse();
        return;
    }
    if (*cmd == 0x05) {  // RESET
        reset_log();
        out.push_back(reply(Port::kLog, 1, {0x05, 0x00, 0x00}));
        return;
    }
    const auto id = r.u8();
    if (!id) {
        refuse();
        return;
    }
    const auto answer = [&](std::uint8_t result) {
        out.push_back(reply(Port::kLog, 1, {*cmd, *id, result}));
    };
    const auto found = blocks_.find(*id);
    switch (*cmd) {
        case 0x06: {  // CREATE_BLOCK_V2
            if (found != blocks_.end()) {
                answer(code(LogErrno::kExists));
                return;
            }
            if (blocks_.size() >= kMaxBlocks) {
                answer(code(LogErrno::kNoMemory));
                return;
            }
            Block b;
            std::uint8_t error = 0;
            if (!add_variables(b, r, error)) {
                answer(error);
                return;
            }
            blocks_[*id] = std::move(b);
            answer(0);
            return;
        }
        case 0x07: {  // APPEND_BLOCK_V2
            if (found == blocks_.end()) {
                answer(code(LogErrno::kNoEntry));
                return;
            }
            std::uint8_t error = 0;
            answer(add_variables(found->second, r, error) ? 0 : error);
            return;
        }
        case 0x02:  // DELETE_BLOCK
            if (r.remaining() != 0) {
                break;
            }
            if (found == blocks_.end()) {
                answer(code(LogErrno::kNoEntry));
                return;
            }
            blocks_.erase(found);
            answer(0);
            return;
        case 0x03:    // START_BLOCK, period in 10 ms units
        case 0x08: {  // START_BLOCK_V2, period in ms
            const std::optional<std::uint32_t> period =
                *cmd == 0x03
                    ? (r.remaining() == 1 ? std::optional<std::uint32_t>(*r.u8() * 10u)
                                          : std::nullopt)
                    : (r.remaining() == 2 ? std::optional<std::uint32_t>(*r.u16()) : std::nullopt);
            if (!period) {
                break;
            }
            if (found == blocks_.end()) {
                answer(code(LogErrno::kNoEntry));
                return;
            }
            found->second.period_ms = *period;
            found->second.running = true;
            // The firmware's timer: the first sample one period after the start (period 0:
            // the one sample at the next tick).
            found->second.next_due_ms = now_ms() + *period;
            answer(0);
            return;
        }
        case 0x04:  // STOP_BLOCK
            if (r.remaining() != 0) {
                break;
            }
            if (found == blocks_.end()) {
                answer(code(LogErrno::kNoEntry));
                return;
            }
            found->second.running = false;
            answer(0);
            return;
        default:
            answer(code(LogErrno::kNoExec));  // v1 CREATE/APPEND are gone in 2026.04+ firmware
            return;
    }
    refuse();
}

}  // namespace cfguard::gateway::sim
