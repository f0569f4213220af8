// SPDX-License-Identifier: Apache-2.0
#include "cfguard/crtp/setpoint.hpp"

#include <algorithm>
#include <cmath>

namespace cfguard::gateway::crtp {

namespace {
constexpr std::uint8_t kSetpointChannel = 0;
constexpr std::uint8_t kMetaChannel = 1;
constexpr std::uint8_t kNotifySetpointStop = 0;
constexpr std::size_t kMaxAux = 10;
constexpr float kSqrtHalf = 0.70710678f;

// Index of the yaw rate in the four floats, or -1 (altHold, position carry no rate to negate).
int yawrate_index(SetpointType t) {
    switch (t) {
        case SetpointType::kVelocityWorldLegacy:
        case SetpointType::kZDistanceLegacy:
        case SetpointType::kHoverLegacy:
            return t == SetpointType::kVelocityWorldLegacy ? 3 : 2;
        default:
            return -1;
    }
}
bool four_float(SetpointType t) {
    switch (t) {
        case SetpointType::kVelocityWorldLegacy:
        case SetpointType::kZDistanceLegacy:
        case SetpointType::kAltHold:
        case SetpointType::kHoverLegacy:
        case SetpointType::kPosition:
        case SetpointType::kVelocityWorld:
        case SetpointType::kZDistance:
        case SetpointType::kHover:
            return true;
        default:
            return false;
    }
}
}  // namespace

std::uint32_t compress_quaternion(const std::array<float, 4>& q) {
    std::size_t largest = 0;
    for (std::size_t i = 1; i < 4; ++i) {
        if (std::abs(q[i]) > std::abs(q[largest])) {
            largest = i;
        }
    }
    const bool negate = q[largest] < 0.0f;  // the largest component is sent as positive
    std::uint32_t c = 0;
    for (std::size_t i = 0; i < 4; ++i) {
        if (i == largest) {
            continue;
        }
        const bool negative = (q[i] < 0.0f) != negate;
        const auto mag = static_cast<std::uint32_t>(
            std::min(511L, std::lround(511.0f * std::abs(q[i]) / kSqrtHalf)));
        c = (c << 10) | (negative ? 0x200u : 0u) | mag;
    }
    return c | (static_cast<std::uint32_t>(largest) << 30);
}

std::array<float, 4> decompress_quaternion(std::uint32_t c) {
    const std::size_t largest = c >> 30;
    std::array<float, 4> q{};
    float sum = 0.0f;
    std::uint32_t bits = c;
    for (int i = 3; i >= 0; --i) {
        const auto idx = static_cast<std::size_t>(i);
        if (idx == largest) {
            continue;
        }
        const std::uint32_t group = bits & 0x3FFu;
        bits >>= 10;
        const float mag = kSqrtHalf * static_cast<float>(group & 0x1FFu) / 511.0f;
        q[idx] = (group & 0x200u) != 0 ? -mag : mag;
        sum += mag * mag;
    }
    q[largest] = std::sqrt(std::max(0.0f, 1.0f - sum));
    return q;
}

Result<Packet> encode_setpoint(const Setpoint& s) {
    ByteWriter w;
    if (std::holds_alternative<StopSetpoint>(s)) {
        w.u8(static_cast<std::uint8_t>(SetpointType::kStop));
    } else if (const auto* f = std::get_if<FourFloatSetpoint>(&s)) {
        if (!four_float(f->type)) {
            return Error::kBadValue;
        }
        w.u8(static_cast<std::uint8_t>(f->type));
        for (int i = 0; i < 4; ++i) {
            const float v = f->v[static_cast<std::size_t>(i)];
            w.f32(i == yawrate_index(f->type) ? -v : v);
        }
    } else if (const auto* fs = std::get_if<FullStateSetpoint>(&s)) {
        w.u8(static_cast<std::uint8_t>(SetpointType::kFullState));
        for (const auto* a : {&fs->pos_mm, &fs->vel_mmps, &fs->acc_mmps2}) {
            for (const auto v : *a) {
                w.i16(v);
            }
        }
        w.u32(compress_quaternion(fs->quat_xyzw));
        for (const auto v : fs->rate_mradps) {
            w.i16(v);
        }
    } else if (const auto* m = std::get_if<ManualSetpoint>(&s)) {
        w.u8(static_cast<std::uint8_t>(SetpointType::kManual));
        w.f32(m->roll);
        w.f32(m->pitch);
        w.f32(m->yawrate);
        w.u16(m->thrust);
        w.u8(m->rate_mode ? 1 : 0);
    } else if (const auto* c = std::get_if<CppmSetpoint>(&s)) {
        if (c->aux.size() > kMaxAux) {
            return Error::kTooLong;
        }
        w.u8(static_cast<std::uint8_t>(SetpointType::kCppmEmu));
        w.u8(static_cast<std::uint8_t>(c->aux.size()));
        for (const float v : {c->roll, c->pitch, c->yaw, c->thrust}) {
            w.u16(static_cast<std::uint16_t>(std::clamp(std::lround(v), 0L, 65535L)));
        }
        for (const auto v : c->aux) {
            w.u16(v);
        }
    }
    return w.packet(Port::kGenericSetpoint, kSetpointChannel);
}

Result<Setpoint> decode_setpoint(const Packet& p) {
    if (p.port() != static_cast<std::uint8_t>(Port::kGenericSetpoint) ||
        p.channel() != kSetpointChannel) {
        return Error::kWrongPort;
    }
    ByteReader r(p.payload());
    const auto type_byte = r.u8();
    if (!type_byte) {
        return Error::kTooShort;
    }
    if (*type_byte > static_cast<std::uint8_t>(SetpointType::kManual)) {
        return Error::kUnknownCommand;
    }
    const auto type = static_cast<SetpointType>(*type_byte);
    Setpoint out = StopSetpoint{};
    if (type == SetpointType::kStop) {
        // nothing follows
    } else if (four_float(type)) {
        FourFloatSetpoint f{type, {}};
        for (int i = 0; i < 4; ++i) {
            const auto v = r.f32();
            if (!v) {
                return Error::kTooShort;
            }
            f.v[static_cast<std::size_t>(i)] = i == yawrate_index(type) ? -*v : *v;
        }
        out = f;
    } else if (type == SetpointType::kFullState) {
        FullStateSetpoint fs{};
        for (auto* a : {&fs.pos_mm, &fs.vel_mmps, &fs.acc_mmps2}) {
            for (auto& v : *a) {
                const auto x = r.i16();
                if (!x) {
                    return Error::kTooShort;
                }
                v = *x;
            }
        }
        const auto q = r.u32();
        if (!q) {
            return Error::kTooShort;
        }
        fs.quat_xyzw = decompress_quaternion(*q);
        for (auto& v : fs.rate_mradps) {
            const auto x = r.i16();
            if (!x) {
                return Error::kTooShort;
            }
            v = *x;
        }
        out = fs;
    } else if (type == SetpointType::kManual) {
        const auto roll = r.f32();
        const auto pitch = r.f32();
        const auto yawrate = r.f32();
        const auto thrust = r.u16();
        const auto rate = r.u8();
        if (!roll || !pitch || !yawrate || !thrust || !rate) {
            return Error::kTooShort;
        }
        if (*rate > 1) {
            return Error::kBadValue;
        }
        out = ManualSetpoint{*roll, *pitch, *yawrate, *thrust, *rate == 1};
    } else if (type == SetpointType::kCppmEmu) {
        const auto hdr = r.u8();
        if (!hdr) {
            return Error::kTooShort;
        }
        const std::size_t n = *hdr & 0x0F;
        if (n > kMaxAux) {
            return Error::kBadValue;
        }
        std::array<std::uint16_t, 4> main{};
        for (auto& v : main) {
            const auto x = r.u16();
            if (!x) {
                return Error::kTooShort;
            }
            v = *x;
        }
        CppmSetpoint c{static_cast<float>(main[0]),
                       static_cast<float>(main[1]),
                       static_cast<float>(main[2]),
                       static_cast<float>(main[3]),
                       {}};
        for (std::size_t i = 0; i < n; ++i) {
            const auto x = r.u16();
            if (!x) {
                return Error::kTooShort;
            }
            c.aux.push_back(*x);
        }
        out = c;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return out;
}

Packet notify_setpoint_stop(std::uint32_t remain_valid_ms) {
    ByteWriter w;
    w.u8(kNotifySetpointStop);
    w.u32(remain_valid_ms);
    return std::get<Packet>(w.packet(Port::kGenericSetpoint, kMetaChannel));
}

Packet encode_rpyt(const RpytSetpoint& s) {
    ByteWriter w;
    w.f32(s.roll);
    w.f32(s.pitch);
    w.f32(s.yawrate);
    w.u16(s.thrust);
    return std::get<Packet>(w.packet(Port::kCommander, 0));
}

Result<RpytSetpoint> decode_rpyt(const Packet& p) {
    if (p.port() != static_cast<std::uint8_t>(Port::kCommander) || p.channel() != 0) {
        return Error::kWrongPort;
    }
    ByteReader r(p.payload());
    const auto roll = r.f32();
    const auto pitch = r.f32();
    const auto yaw = r.f32();
    const auto thrust = r.u16();
    if (!roll || !pitch || !yaw || !thrust) {
        return Error::kTooShort;
    }
    if (r.remaining() != 0) {
        return Error::kTrailingBytes;
    }
    return RpytSetpoint{*roll, *pitch, *yaw, *thrust};
}

}  // namespace cfguard::gateway::crtp
