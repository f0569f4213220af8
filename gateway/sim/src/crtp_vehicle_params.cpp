// SPDX-License-Identifier: Apache-2.0
// The param port (reference §4): TOC, read, write, and the misc channel's by-name access.
#include "crtp_vehicle_internal.hpp"

namespace cfguard::gateway::sim {

using namespace detail;

std::optional<double> CrtpVehicle::param(const std::string& full_name) const {
    for (std::size_t i = 0; i < params_.size(); ++i) {
        if (std::string(params_[i].group) + "." + params_[i].name == full_name) {
            return param_value(i);
        }
    }
    return std::nullopt;
}

double CrtpVehicle::param_value(std::size_t id) const {
    const Param& p = params_[id];
    return p.get != nullptr ? p.get(sim_) : p.value;
}

void CrtpVehicle::set_param(std::size_t id, double value) {
    Param& p = params_[id];
    p.value = value;
    const std::string_view group = p.group;
    const std::string_view name = p.name;
    if (group == "stabilizer" && name == "stop" && value != 0.0) {
        sim_.emergency_stop();
    }
    if (group == "cfguard" && name == "innovations" && value == 0.0) {
        pending_innovations_.clear();
    }
}

void CrtpVehicle::on_param(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    if (p.channel() == 0) {
        const auto cmd = r.u8();
        if (cmd == 0x03 && r.remaining() == 0) {
            out.push_back(crtp::param_toc_info_reply(
                crtp::ParamTocInfo{static_cast<std::uint16_t>(params_.size()), param_crc_}));
            return;
        }
        const auto id = cmd == 0x02 ? r.u16() : std::nullopt;
        if (!id || r.remaining() != 0) {
            refuse();
            return;
        }
        if (*id >= params_.size()) {
            out.push_back(crtp::toc_item_absent(Port::kParam));
        } else {
            out.push_back(std::get<Packet>(crtp::toc_item_reply(
                Port::kParam, *id, params_[*id].type, params_[*id].group, params_[*id].name)));
        }
        return;
    }
    const auto id = r.u16();
    if (!id) {
        refuse();
        return;
    }
    ByteWriter w;
    w.u16(*id);
    if (*id >= params_.size()) {
        if (p.channel() == 1 && r.remaining() != 0) {
            refuse();
            return;
        }
        w.u8(code(LogErrno::kNoEntry));
        out.push_back(reply(Port::kParam, p.channel(), w));
        return;
    }
    const crtp::ParamType type{params_[*id].type};
    if (p.channel() == 1) {  // READ
        if (r.remaining() != 0) {
            refuse();
            return;
        }
        w.u8(0);
        crtp::write_param_value(w, type, param_value(*id));
        out.push_back(reply(Port::kParam, 1, w));
        return;
    }
    // WRITE: a read-only param never answers (reference §4); a value of the wrong size is
    // refused in the same way, so a confused client cannot take silence for success.
    const auto value = crtp::read_param_value(r, type);
    if (type.read_only() || !value || r.remaining() != 0) {
        refuse();
        return;
    }
    set_param(*id, *value);
    out.push_back(p.with_link_bits(0));
}

void CrtpVehicle::on_param_misc(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (cmd == 0x00) {  // SET_BY_NAME
        const auto group = r.cstring();
        const auto name = group ? r.cstring() : std::nullopt;
        const auto type = name ? r.u8() : std::nullopt;
        if (!type) {
            refuse();
            return;
        }
        std::uint8_t result = code(LogErrno::kNoEntry);
        for (std::size_t i = 0; i < params_.size(); ++i) {
            if (*group != params_[i].group || *name != params_[i].name) {
                continue;
            }
            const crtp::ParamType t{params_[i].type};
            const auto value = crtp::read_param_value(r, t);
            if (t.read_only()) {
                result = 13;  // EACCES
            } else if ((*type & 0x0F) != (t.code & 0x0F) || !value || r.remaining() != 0) {
                result = 22;  // EINVAL: type mismatch
            } else {
                set_param(i, *value);
                result = 0;
            }
            break;
        }
        ByteWriter w;
        w.u8(0x00);
        w.bytes({reinterpret_cast<const std::uint8_t*>(group->data()), group->size() + 1});
        w.bytes({reinterpret_cast<const std::uint8_t*>(name->data()), name->size() + 1});
        w.u8(result);
        out.push_back(reply(Port::kParam, 3, w));
        return;
    }
    if (cmd == 0x07 || cmd == 0x02) {  // GET_EXTENDED_TYPE v2 / v1: nothing here is persistent
        const auto id = r.u16();
        if (!id || r.remaining() != 0) {
            refuse();
            return;
        }
        ByteWriter w;
        w.u8(*cmd);
        w.u16(*id);
        if (*cmd == 0x07) {
            w.u8(*id < params_.size() ? 0 : code(LogErrno::kNoEntry));
        }
        w.u8(0);
        out.push_back(reply(Port::kParam, 3, w));
        return;
    }
    refuse();
}

}  // namespace cfguard::gateway::sim
