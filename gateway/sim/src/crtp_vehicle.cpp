// SPDX-License-Identifier: Apache-2.0
// CrtpVehicle's construction, its dispatch by port, and the ports that are not in a file of
// their own (link, platform, supervisor, high-level commander, localization, the extension's
// app channel), and tick(): log blocks and innovation batches as they fall due, the watchdogs.
// The log, param, memory and setpoint ports: crtp_vehicle_{log,params,memory,setpoints}.cpp.
#include "cfguard/sim/crtp_vehicle.hpp"

#include <algorithm>
#include <cmath>

#include "crtp_vehicle_internal.hpp"

namespace cfguard::gateway::sim {

using namespace detail;

CrtpVehicle::CrtpVehicle(Simulator& sim, CrtpVehicleOptions options)
    : sim_(sim),
      options_(options),
      log_toc_(make_log_toc(options, sim)),
      params_(make_params(options)),
      log_crc_(log_toc_crc(log_toc_)),
      param_crc_(param_toc_crc(params_)) {
    options_.protocol_version = std::clamp(options_.protocol_version, 8, 12);
    // The decks at boot, in the order the deck params list them (vid 0xBC, pid from the
    // firmware's deck drivers: lighthouse4 0x10, flow2 0x0F).
    const std::array<crtp::DeckMemory, 2> kDecks{
        {{0, 0xBC, 0x10, "bcLighthouse4", "C"}, {0, 0xBC, 0x0F, "bcFlow2", "A"}}};
    for (int i = 0; i < std::min<int>(sim_.decks(), static_cast<int>(kDecks.size())); ++i) {
        deck_memories_.push_back(crtp::encode_deck_memory(kDecks[static_cast<std::size_t>(i)]));
    }
    // The firmware registers its Lighthouse memory with the Lighthouse deck (lighthouseCoreInit),
    // CONFIG_DECK_LIGHTHOUSE_MAX_N_BS stations (4 by default), those it was given valid.
    if (sim_.decks() >= 1) {
        constexpr std::size_t kStations = 4;
        lighthouse_geometry_.resize(kStations, crtp::encode_lighthouse_geometry({}));
        lighthouse_calibration_.resize(kStations, crtp::encode_lighthouse_calibration({}));
        for (std::size_t b = 0; b < sim_.stations().size(); ++b) {
            const core::BaseStation& bs = sim_.stations()[b];
            crtp::LighthouseGeometry g;
            for (int i = 0; i < 3; ++i) {
                g.origin[static_cast<std::size_t>(i)] = static_cast<float>(bs.pos_m[i]);
                for (int j = 0; j < 3; ++j) {
                    g.rotation[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
                        static_cast<float>(bs.rot(i, j));
                }
            }
            g.valid = true;
            lighthouse_geometry_[b] = crtp::encode_lighthouse_geometry(g);
            crtp::LighthouseCalibration c;
            for (std::size_t s = 0; s < 2; ++s) {
                c.sweep[s].phase = static_cast<float>(bs.calib[s].phase);
                c.sweep[s].tilt = static_cast<float>(bs.calib[s].tilt);
                c.sweep[s].gibmag = static_cast<float>(bs.calib[s].gibmag);
                c.sweep[s].gibphase = static_cast<float>(bs.calib[s].gibphase);
            }
            c.uid = 0x5117B500u + static_cast<std::uint32_t>(b);
            c.valid = true;
            lighthouse_calibration_[b] = crtp::encode_lighthouse_calibration(c);
        }
    }
}

std::int64_t CrtpVehicle::now_ms() const { return sim_.t_us() / 1000; }

void CrtpVehicle::receive(const Packet& p, std::vector<Packet>& out) {
    ++stats_.received;
    connected_ = true;
    last_rx_ms_ = now_ms();
    switch (static_cast<Port>(p.port())) {
        case Port::kLink:
            on_link(p, out);
            return;
        case Port::kPlatform:
            if (p.channel() == crtp::kAppChannel) {
                on_app(p, out);
            } else {
                on_platform(p, out);
            }
            return;
        case Port::kLog:
            if (p.channel() == 0) {
                on_log_toc(p, out);
            } else if (p.channel() == 1) {
                on_log_control(p, out);
            } else {
                refuse();  // the data channel only goes to the host
            }
            return;
        case Port::kParam:
            if (p.channel() == 3) {
                on_param_misc(p, out);
            } else {
                on_param(p, out);
            }
            return;
        case Port::kMemory:
            on_memory(p, out);
            return;
        case Port::kSupervisor:
            if (options_.protocol_version >= 12) {
                on_supervisor(p, out);
            } else {
                refuse();
            }
            return;
        case Port::kLocalization:
            on_localization(p);
            return;
        case Port::kHighLevel:
            on_high_level(p, out);
            return;
        case Port::kCommander:
        case Port::kGenericSetpoint:
            on_setpoint(p);
            return;
        case Port::kConsole:
            refuse();
            return;
    }
    refuse();  // a port the firmware does not have
}

void CrtpVehicle::on_link(const Packet& p, std::vector<Packet>& out) {
    switch (p.channel()) {
        case 0:  // echo, cflib's 10 Hz latency ping among others
            out.push_back(p.with_link_bits(0));
            return;
        case 1: {  // source: "Bitcraze Crazyflie" padded to 30 bytes
            ByteWriter w;
            constexpr std::string_view kSource = "Bitcraze Crazyflie";
            w.bytes({reinterpret_cast<const std::uint8_t*>(kSource.data()), kSource.size()});
            while (w.data().size() < Packet::kMaxPayload) {
                w.u8(0);
            }
            out.push_back(reply(Port::kLink, 1, w));
            return;
        }
        case 2:
            return;  // sink
        default:
            // Null packet: a one-byte 0xFF is cflib's scan probe, answered so a scan lists us.
            if (p.payload().empty()) {
                out.push_back(std::get<Packet>(Packet::parse(std::array<std::uint8_t, 1>{0xFF})));
            }
            return;
    }
}

void CrtpVehicle::on_platform(const Packet& p, std::vector<Packet>& out) {
    const auto b = p.payload();
    if (b.empty()) {
        refuse();
        return;
    }
    if (p.channel() == 1) {
        ByteWriter w;
        w.u8(b[0]);
        std::string_view text;
        switch (b[0]) {
            case 0x00:
                w.u32(static_cast<std::uint32_t>(options_.protocol_version));
                out.push_back(reply(Port::kPlatform, 1, w));
                return;
            case 0x01:
                text = "2026.08 +cfguard-sim";
                break;
            case 0x02:
                text = "CF2.1";
                break;
            default:
                refuse();
                return;
        }
        w.bytes({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
        out.push_back(reply(Port::kPlatform, 1, w));
        return;
    }
    if (p.channel() != 0) {
        refuse();
        return;
    }
    const std::uint16_t bits = sim_.supervisor_bits();
    switch (b[0]) {
        case 0x01:  // deprecated arm: the simulator auto-arms, so only the current state succeeds
            if (b.size() == 2) {
                const bool armed = (bits & crtp::supervisor_info::kIsArmed) != 0;
                out.push_back(
                    reply(Port::kPlatform, 0,
                          {0x01, static_cast<std::uint8_t>((b[1] != 0) == armed), armed}));
                return;
            }
            break;
        case 0x02:  // deprecated recover: nothing to recover unless crashed, which is final here
            if (b.size() == 1) {
                const bool crashed = (bits & crtp::supervisor_info::kIsCrashed) != 0;
                out.push_back(reply(Port::kPlatform, 0,
                                    {0x02, static_cast<std::uint8_t>(!crashed), !crashed}));
                return;
            }
            break;
        case 0x03:  // user notification LED: a 0-byte reply
            if (b.size() == 2) {
                out.push_back(reply(Port::kPlatform, 0, {}));
                return;
            }
            break;
        default:
            break;
    }
    refuse();
}

void CrtpVehicle::on_supervisor(const Packet& p, std::vector<Packet>& out) {
    const auto b = p.payload();
    if (b.empty()) {
        refuse();
        return;
    }
    const std::uint16_t bits = sim_.supervisor_bits();
    const auto cmd = static_cast<std::uint8_t>(b[0] | 0x80);
    if (p.channel() == 0) {
        if (b.size() != 1 || b[0] < 0x01 || b[0] > 0x0C) {
            refuse();
            return;
        }
        if (b[0] == 0x0C) {
            ByteWriter w;
            w.u8(cmd);
            w.u16(bits);
            out.push_back(reply(Port::kSupervisor, 0, w));
        } else {
            // 0x01 canBeArmed ... 0x0B HL disabled: bit (cmd - 1) of the bitfield.
            out.push_back(reply(Port::kSupervisor, 0,
                                {cmd, static_cast<std::uint8_t>((bits >> (b[0] - 1)) & 1u)}));
        }
        return;
    }
    if (p.channel() != 1) {
        refuse();
        return;
    }
    switch (b[0]) {
        case 0x01:
            if (b.size() == 2) {
                const bool armed = (bits & crtp::supervisor_info::kIsArmed) != 0;
                out.push_back(reply(Port::kSupervisor, 1,
                                    {cmd, static_cast<std::uint8_t>((b[1] != 0) == armed), armed}));
                return;
            }
            break;
        case 0x02:
            if (b.size() == 1) {
                const bool crashed = (bits & crtp::supervisor_info::kIsCrashed) != 0;
                out.push_back(reply(Port::kSupervisor, 1,
                                    {cmd, static_cast<std::uint8_t>(!crashed), !crashed}));
                return;
            }
            break;
        case 0x03:
            if (b.size() == 1) {
                sim_.emergency_stop();
                return;
            }
            break;
        case 0x04:
            if (b.size() == 1) {
                estop_watchdog_ms_ = now_ms();
                return;
            }
            break;
        default:
            break;
    }
    refuse();
}

void CrtpVehicle::on_high_level(const Packet& p, std::vector<Packet>& out) {
    if (p.channel() != 0 || p.payload().empty()) {
        refuse();
        return;
    }
    std::uint8_t result = 8;  // ENOEXEC: a command this planner does not run
    const auto decoded = crtp::decode_hl_command(p);
    if (const auto* c = std::get_if<crtp::HlCommand>(&decoded)) {
        // The craft runs group 0 and the groups of its mask (reference §6.4); others are
        // answered OK and ignored.
        const auto mask = static_cast<unsigned>(param("hlCommander.groupmask").value_or(0.0));
        if (c->group != 0 && (c->group & mask) == 0) {
            result = 0;
        } else {
            HlRequest r;
            using K = crtp::HlCommand::Kind;
            r.kind = c->kind == K::kTakeoff ? HlRequest::Kind::kTakeoff
                     : c->kind == K::kLand  ? HlRequest::Kind::kLand
                     : c->kind == K::kGoTo  ? HlRequest::Kind::kGoTo
                                            : HlRequest::Kind::kStop;
            r.target_m = {c->x, c->y, c->z};
            if (!c->use_current_yaw) {
                r.yaw_deg = c->yaw_rad * 180.0 / std::numbers::pi;
            }
            r.relative = c->relative;
            r.duration_s = c->duration_s;
            result = sim_.high_level(r);
        }
    } else if (std::get<crtp::Error>(decoded) != crtp::Error::kUnknownCommand) {
        refuse();  // malformed: nothing the planner could read
        return;
    }
    const auto& b = p.payload();
    out.push_back(reply(Port::kHighLevel, 0,
                        {b[0], b.size() > 1 ? b[1] : std::uint8_t{0},
                         b.size() > 2 ? b[2] : std::uint8_t{0}, result}));
}

void CrtpVehicle::on_localization(const Packet& p) {
    if (p.channel() != 1 || p.payload().size() != 1) {
        return;  // external positions are accepted and not used: Lighthouse is the only source
    }
    if (p.payload()[0] == 3) {
        sim_.emergency_stop();
    } else if (p.payload()[0] == 4) {
        estop_watchdog_ms_ = now_ms();
    } else {
        refuse();
    }
}

void CrtpVehicle::on_app(const Packet& p, std::vector<Packet>& out) {
    if (!options_.extension) {
        refuse();  // stock firmware has no app on this channel
        return;
    }
    if (p.payload().size() > 1 &&
        p.payload()[1] == static_cast<std::uint8_t>(crtp::AppMessage::kOverrideSetpoints)) {
        const auto s = crtp::decode_override_setpoints(p);
        const auto* o = std::get_if<crtp::OverrideSetpoints>(&s);
        if (o == nullptr) {
            refuse();
            return;
        }
        // Only for the override running now (a late packet for an older one is dropped).
        if (running_override_ == o->sequence) {
            sim_.retarget_override(o->levelout, o->descent);
            ++stats_.override_setpoints;
        }
        return;
    }
    const auto decoded = crtp::decode_override(p);
    if (const auto* e = std::get_if<crtp::Error>(&decoded)) {
        static_cast<void>(e);
        refuse();
        return;
    }
    const crtp::Override& o = std::get<crtp::Override>(decoded);
    ++stats_.overrides;
    crtp::AckStatus status = crtp::AckStatus::kRejected;
    if (o.action == core::Action::kNone || o.action == core::Action::kAlert) {
        // Nothing for the supervisor to do, but to give a running levelout back.
        if (o.action == core::Action::kNone) {
            sim_.release_override();
        }
        status = crtp::AckStatus::kDelivered;
    } else {
        // The packet carries the setpoints, not where a raw thrust came from.
        core::EmergencyPlan plan{o.levelout_timeout_ms, o.descent_timeout_ms, o.levelout, o.descent,
                                 std::nullopt};
        if (sim_.command_override(o.action, crtp::wire_reason_kind(o.reason), plan)) {
            status = crtp::AckStatus::kDelivered;
            running_override_ = o.sequence;
        }
    }
    out.push_back(crtp::encode_override_ack(
        {o.sequence, status, static_cast<std::uint8_t>(sim_.supervisor_state())}));
}

void CrtpVehicle::tick(std::vector<Packet>& out) {
    const std::int64_t t = now_ms();
    if (connected_ && t - last_rx_ms_ > kLinkTimeoutMs) {
        // The firmware's log subsystem resets itself when the link goes quiet (reference §1.4).
        connected_ = false;
        reset_log();
        pending_innovations_.clear();
        ++stats_.link_resets;
    }
    if (estop_watchdog_ms_ && t - *estop_watchdog_ms_ > kEstopWatchdogMs) {
        sim_.emergency_stop();
        estop_watchdog_ms_.reset();
    }
    for (auto& [id, block] : blocks_) {
        if (!block.running || t < block.next_due_ms) {
            continue;
        }
        std::vector<double> values;
        values.reserve(block.vars.size());
        for (const std::uint16_t v : block.vars) {
            values.push_back(log_toc_[v].get(sim_, *this));
        }
        const auto packet = crtp::encode_log_data(id, static_cast<std::uint32_t>(t) & 0xFFFFFFu,
                                                  block.fetch, values);
        if (const auto* pk = std::get_if<Packet>(&packet)) {
            out.push_back(*pk);
            ++stats_.log_packets;
        }
        if (block.period_ms == 0) {
            block.running = false;  // period 0: one sample
        } else {
            block.next_due_ms += block.period_ms;
            if (block.next_due_ms <= t) {
                block.next_due_ms = t + block.period_ms;  // fell behind: no burst to catch up
            }
        }
    }
    const auto innovations = param("cfguard.innovations");
    if (!connected_ || !innovations || *innovations == 0.0) {
        return;
    }
    for (const UpdateRecord& u : sim_.updates()) {
        crtp::InnovationSample s{};
        s.channel = u.channel == UpdateRecord::Channel::kSweep ? crtp::WireChannel::kSweep
                                                               : crtp::WireChannel::kHeading;
        s.sensor = static_cast<std::uint8_t>(u.sensor);
        s.basestation = static_cast<std::uint8_t>(u.basestation);
        s.accepted = true;
        s.t_ms = static_cast<std::uint32_t>(t);
        s.nis =
            u.variance > 0.0 ? static_cast<float>(u.innovation * u.innovation / u.variance) : 0.0f;
        pending_innovations_.push_back(s);
    }
    // Full batches at once; a partial one when its oldest update has waited kInnovationFlushMs.
    while (
        pending_innovations_.size() >= crtp::kInnovationsPerPacket ||
        (!pending_innovations_.empty() &&
         t - static_cast<std::int64_t>(pending_innovations_.front().t_ms) >= kInnovationFlushMs)) {
        const std::size_t n = std::min(pending_innovations_.size(), crtp::kInnovationsPerPacket);
        crtp::InnovationBatch batch;
        batch.samples.assign(pending_innovations_.begin(),
                             pending_innovations_.begin() + static_cast<std::ptrdiff_t>(n));
        pending_innovations_.erase(pending_innovations_.begin(),
                                   pending_innovations_.begin() + static_cast<std::ptrdiff_t>(n));
        const auto packet = crtp::encode_innovations(batch);
        if (const auto* pk = std::get_if<Packet>(&packet)) {
            out.push_back(*pk);
            ++stats_.innovation_packets;
        }
    }
}

}  // namespace cfguard::gateway::sim
