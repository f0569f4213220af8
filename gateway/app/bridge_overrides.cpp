// SPDX-License-Identifier: Apache-2.0
// The arbiter's overrides executed: the extension's override with its ack and resends and the
// velocity correction of its plan; on stock firmware the setpoint stream, the high-level
// hand-over and the repeated emergency stop.
#include "vehicle_bridge.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/setpoint.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::gateway::app {

using namespace std::chrono_literals;

namespace {

constexpr auto kAckTimeout = 300ms;
constexpr int kOverrideAttempts = 4;
// The stock emergency stop's repeats: at the 50 Hz of the streamed setpoints, for 0.5 s.
constexpr auto kEmergencyStopRepeatPeriod = 20ms;
constexpr auto kEmergencyStopRepeatFor = 500ms;
namespace info = crtp::supervisor_info;

std::uint16_t clamp_ms(std::uint32_t ms) {
    return static_cast<std::uint16_t>(std::min<std::uint32_t>(ms, 0xFFFF));
}

}  // namespace

crtp::Override to_wire(const msg::OverrideCommand& c, std::uint16_t sequence) {
    crtp::Override o{};
    o.sequence = sequence;
    o.action = wire::to_core(c.action());
    o.reason = crtp::wire_reason(c.reason().c_str());
    o.levelout_timeout_ms = clamp_ms(c.levelout_timeout_ms());
    o.descent_timeout_ms = clamp_ms(c.descent_timeout_ms());
    o.levelout = wire::to_core(c.levelout());
    o.descent = wire::to_core(c.descent());
    return o;
}

void VehicleBridge::on_other(const crtp::Packet& p) {
    if (relay_) {
        relay_->relay().forward(p, clock_.now(), relay_out_);
    }
    const auto reply = crtp::decode_hl_reply(p);
    const auto* r = std::get_if<crtp::HlReply>(&reply);
    if (r == nullptr || !stock_) {
        return;
    }
    const auto before = stock_->handover();
    if (auto next = stock_->on_hl_reply(r->command, r->result, clock_.now())) {
        session_->send(*next);
    }
    const auto after = stock_->handover();
    if (after == session::StockOverride::Handover::kLanding &&
        before != session::StockOverride::Handover::kLanding) {
        spdlog::info(
            "{}: descent handed to the vehicle's high-level commander: LAND_2 over {:.1f} s", name_,
            stock_->land_duration_s());
    } else if (after == session::StockOverride::Handover::kFailed &&
               before != session::StockOverride::Handover::kFailed) {
        spdlog::warn(
            "{}: the high-level commander refused the landing (result {}); streaming "
            "the descent instead",
            name_, r->result);
    }
}

void VehicleBridge::publish_ack(const msg::OverrideCommand& c, msg::AckStatus status,
                                const std::string& via, const std::string& detail,
                                std::uint8_t supervisor_state) {
    msg::OverrideAck a;
    a.vehicle(name_);
    a.seq(c.seq());
    a.status(status);
    a.via(via);
    wire::put(a.detail(), detail);
    a.supervisor_state(supervisor_state);
    a.hops(c.hops());
    if (a.hops().override_sent_ns() == 0 && status != msg::ACK_SHADOW) {
        a.hops().override_sent_ns(clock_.stamp_ns());
    }
    a.hops().acked_ns(clock_.stamp_ns());
    w_.ack(a);
}

void VehicleBridge::on_ack(const crtp::OverrideAck& a) {
    const auto found = unacked_.find(a.sequence);
    if (found == unacked_.end()) {
        return;  // an ack for a resend already acknowledged
    }
    msg::OverrideCommand c = found->second.command;
    c.hops().override_sent_ns(found->second.sent_ns);
    const auto status = a.status == crtp::AckStatus::kDelivered  ? msg::ACK_DELIVERED
                        : a.status == crtp::AckStatus::kRejected ? msg::ACK_REJECTED
                                                                 : msg::ACK_UNSUPPORTED;
    publish_ack(c, status, "extension",
                status == msg::ACK_DELIVERED ? "" : "the vehicle's supervisor refused it",
                a.supervisor_state);
    if (status != msg::ACK_DELIVERED && running_ && running_->wire_sequence == a.sequence) {
        running_.reset();  // it runs another plan, or none: nothing of ours to correct
    }
    spdlog::info("{}: override {} ({}) acked by the vehicle: {}", name_, c.seq(),
                 wire::name(c.action()), status == msg::ACK_DELIVERED ? "delivered" : "refused");
    unacked_.erase(found);
}

std::optional<std::uint16_t> VehicleBridge::send_to_extension(const msg::OverrideCommand& c) {
    const std::uint16_t seq = next_wire_sequence_++;
    if (auto e = session_->send_override(to_wire(c, seq))) {
        publish_ack(c, msg::ACK_FAILED, "extension", *e);
        return std::nullopt;
    }
    unacked_[seq] = Pending{c, seq, clock_.now(), 1, clock_.stamp_ns()};
    return seq;
}

void VehicleBridge::execute(const msg::OverrideCommand& c) {
    if (last_executed_seq_ && c.seq() <= *last_executed_seq_) {
        return;  // the durable topic's history, or a repeat
    }
    last_executed_seq_ = c.seq();
    const core::Action action = wire::to_core(c.action());
    const auto action_name = core::kActionNames[static_cast<std::size_t>(action)];
    if (c.shadow()) {
        spdlog::info("{}: [shadow] would execute {} ({}), phase {}", name_, action_name,
                     c.reason().c_str(), c.phase().c_str());
        publish_ack(c, msg::ACK_SHADOW, "none", "shadow mode: logged, not executed");
        return;
    }
    if (relay_) {
        if (action >= core::Action::kLevelout) {
            if (!relay_->relay().holding()) {
                hold_seen_flying_ = (supervisor_bits_ & info::kIsFlying) != 0;
                relay_->relay().hold(action_name, relay_out_);
            }
        } else {
            relay_->relay().release(relay_out_);
        }
    }
    if (action < core::Action::kLevelout) {
        running_.reset();
        if (stock_) {
            // The arbiter let go: the commander that flew the vehicle before takes over again.
            stock_.reset();
            last_sent_action_.reset();
            session_->send(crtp::notify_setpoint_stop());
            publish_ack(c, msg::ACK_DELIVERED, "stock",
                        "setpoint stream stopped, control released");
            return;
        }
        if (action == core::Action::kNone && last_sent_action_ && session_->info().extension > 0) {
            // The arbiter gives control back: the vehicle's supervisor ends a levelout it runs
            // and flies its own plan again (a descent it never gives back).
            last_sent_action_.reset();
            if (!send_to_extension(c)) {
                return;
            }
            spdlog::info("{}: override {} sent: none, control back to the vehicle", name_, c.seq());
            return;
        }
        publish_ack(c, msg::ACK_DELIVERED, "none", "nothing for the vehicle to do");
        return;
    }
    if (last_sent_action_ == action && stock_ && c.phase() == "descent") {
        // Stock firmware has no supervisor of its own to move on: the gateway is it.
        stock_->descend_now(clock_.now());
        publish_ack(c, msg::ACK_DELIVERED, "stock", "descending");
        return;
    }
    if (last_sent_action_ == action) {
        // A new phase of the same action: the vehicle's supervisor runs its phases itself.
        publish_ack(c, msg::ACK_DELIVERED, "none", "already executing this action");
        return;
    }
    last_sent_action_ = action;
    if (session_->info().extension > 0) {
        const auto sent = send_to_extension(c);
        if (!sent) {
            return;
        }
        const std::uint16_t seq = *sent;
        running_.reset();
        if (action != core::Action::kFreefall &&
            session_->info().extension >= crtp::kExtensionWithSetpoints) {
            const crtp::Override o = to_wire(c, seq);
            // Restores re-sent for half a second: these messages are not acked.
            running_ = Running{
                seq,
                core::PlanCorrector(core::EmergencyPlan{o.levelout_timeout_ms, o.descent_timeout_ms,
                                                        o.levelout, o.descent, std::nullopt},
                                    10)};
        }
        spdlog::info("{}: override {} sent: {} for {}", name_, c.seq(), action_name,
                     c.reason().c_str());
        return;
    }
    if (action == core::Action::kFreefall) {
        session_->send(session::stock_emergency_stop(session_->info().protocol_version));
        const auto now = clock_.now();
        estop_ =
            EmergencyStopRepeat{now + kEmergencyStopRepeatPeriod, now + kEmergencyStopRepeatFor};
        publish_ack(c, msg::ACK_DELIVERED, "stock", "emergency stop, repeated for 0.5 s");
        return;
    }
    stock_.emplace(to_wire(c, 0), altitude_m_, session_->info().protocol_version, clock_.now());
    stream_stock();
    publish_ack(c, msg::ACK_DELIVERED, "stock", "streaming setpoints at 50 Hz");
    spdlog::info("{}: override {} on stock firmware: {} for {}, streaming setpoints", name_,
                 c.seq(), action_name, c.reason().c_str());
}

void VehicleBridge::repeat_emergency_stop() {
    const auto now = clock_.now();
    if (!estop_ || now < estop_->next) {
        return;
    }
    session_->send(session::stock_emergency_stop(session_->info().protocol_version));
    estop_->next = now + kEmergencyStopRepeatPeriod;
    if (now >= estop_->until) {
        estop_.reset();
    }
}

void VehicleBridge::stream_stock() {
    if (!stock_) {
        return;
    }
    const auto now = clock_.now();
    const auto before = stock_->handover();
    const auto packet = stock_->due(now);
    if (packet) {
        session_->send(*packet);
    }
    if (before != session::StockOverride::Handover::kFailed &&
        stock_->handover() == session::StockOverride::Handover::kFailed) {
        spdlog::warn(
            "{}: no reply from the high-level commander within {} ms; streaming the "
            "descent instead",
            name_, session::StockOverride::kReplyWait.count());
    }
    if (!packet && stock_->phase(now) == session::StockOverride::Phase::kDone) {
        spdlog::info("{}: stock override done (motors stopped)", name_);
        stock_.reset();
    }
}

void VehicleBridge::resend_unacked() {
    const auto now = clock_.now();
    for (auto it = unacked_.begin(); it != unacked_.end();) {
        Pending& p = it->second;
        if (now - p.sent < kAckTimeout) {
            ++it;
            continue;
        }
        if (p.attempts >= kOverrideAttempts) {
            msg::OverrideCommand c = p.command;
            c.hops().override_sent_ns(p.sent_ns);
            publish_ack(c, msg::ACK_FAILED, "extension",
                        "no ack from the vehicle after " + std::to_string(p.attempts) + " sends");
            it = unacked_.erase(it);
            continue;
        }
        session_->send_override(to_wire(p.command, p.wire_sequence));
        p.sent = now;
        ++p.attempts;
        ++it;
    }
}

void VehicleBridge::send_velocity_correction() {
    constexpr auto kPeriod = 50ms;
    const auto now = clock_.now();
    if (running_ && (supervisor_bits_ & info::kIsFlying) == 0) {
        running_.reset();  // not flying (landed, or its motors stopped): nothing left to correct
    }
    if (!running_ || now < next_correction_) {
        return;
    }
    core::PlanCorrector& c = running_->correction;
    const bool was_correcting = c.correcting();
    const auto what = c.step(velocity_);
    if (what == core::PlanCorrector::Send::kNothing) {
        return;
    }
    next_correction_ = now + kPeriod;
    const auto packet = crtp::encode_override_setpoints(
        {running_->wire_sequence, c.setpoints().levelout, c.setpoints().descent});
    if (const auto* p = std::get_if<crtp::Packet>(&packet)) {
        session_->send(*p);
    }
    if (what == core::PlanCorrector::Send::kRestored && c.restores_left() == 0) {
        spdlog::info("{}: positions back: the override's own setpoints restored", name_);
    } else if (what == core::PlanCorrector::Send::kCorrected && !was_correcting) {
        const auto error = velocity_.estimate_error_xy().value_or(std::array<double, 2>{});
        const auto fit = velocity_.calibration();
        spdlog::info(
            "{}: positions lost during the override: correcting its x-y velocity setpoints by "
            "({:.2f}, {:.2f}) m/s from the accelerometer's drag (fit {:.3f} / {:.3f} 1/s), 20 Hz",
            name_, error[0], error[1], fit ? fit->axes[0].drag_per_s : 0.0,
            fit ? fit->axes[1].drag_per_s : 0.0);
    }
}

}  // namespace cfguard::gateway::app
