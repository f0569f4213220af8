// SPDX-License-Identifier: Apache-2.0
// Log blocks (reference §3): created, started and stopped within the link budget.
#include "cfguard/session/session.hpp"

#include <algorithm>

#include "session_internal.hpp"

namespace cfguard::gateway::session {

using namespace detail;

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
                // Garbled on the way: whatever the vehicle did, the block is built again.
                error = "malformed reply creating " + spec.name + ": " + error_name(*err);
                doubtful = true;
                break;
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
        if (!error) {
            error = "block " + spec.name + " could not be built reliably over this link";
        }
    }
    if (error) {
        if (vars.size() > kVarsPerRequest) {
            request(crtp::delete_block(id), control(0x02));
        }
        return *error;
    }
    ++next_block_id_;
    blocks_[id] = Block{spec, layout, std::nullopt};
    // A refusal repeats; a reply garbled on a link without a checksum does not, and starting a
    // running block again only restarts its timer: asked again before the block is given up.
    for (int attempt = 0; attempt < options_.attempts; ++attempt) {
        const auto started = request(
            crtp::start_block_v2(id, static_cast<std::uint16_t>(spec.period_ms)), control(0x08));
        if (!started) {
            blocks_.erase(id);
            return "no reply starting block " + spec.name;
        }
        const auto sr = crtp::decode_control_reply(*started);
        if (std::holds_alternative<crtp::ControlReply>(sr) &&
            std::get<crtp::ControlReply>(sr).result == crtp::LogErrno::kOk) {
            if (blocks_.size() == 1) {
                last_log_ = clock_.now();  // the first block's samples are due from now
            }
            return id;
        }
    }
    blocks_.erase(id);
    return "the vehicle refused to start block " + spec.name;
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

}  // namespace cfguard::gateway::session
