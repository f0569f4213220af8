// SPDX-License-Identifier: Apache-2.0
#include "detector_adapter.hpp"

#include <cstdio>

#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {

Rejections rejected_between(const core::SampleCounters& before, const core::SampleCounters& now) {
    Rejections r;
    for (std::size_t i = 0; i < now.rejected.size(); ++i) {
        const std::uint64_t n = now.rejected[i] - before.rejected[i];
        if (n > 0) {
            r.count += n;
            r.reasons += (r.reasons.empty() ? "" : ", ") + std::to_string(n) + " " +
                         std::string(core::kRejectReasonNames[i]);
        }
    }
    return r;
}

std::optional<std::string> rejection_report(const core::SampleCounters& before,
                                            const core::SampleCounters& now, double seconds) {
    const auto [rejected, reasons] = rejected_between(before, now);
    if (rejected == 0) {
        return std::nullopt;
    }
    const std::uint64_t total = rejected + (now.accepted - before.accepted);
    char period[32];
    std::snprintf(period, sizeof period, "%.0f", seconds);
    std::string text = std::to_string(rejected) + " of " + std::to_string(total) +
                       " samples of the last " + period + " s rejected (" + reasons + ")";
    const auto backwards = static_cast<std::size_t>(core::RejectReason::kTimeBackwards);
    if (now.rejected[backwards] > before.rejected[backwards]) {
        text +=
            "; time_backwards: older than samples already processed: a vehicle whose clock "
            "went back, or a detector that fell behind its telemetry (docs/dds.md)";
    }
    return text;
}

core::DetectorConfig config_for(DetectorService which, const core::DetectorConfig& all) {
    core::DetectorConfig c = all;
    switch (which) {
        case DetectorService::kResidual:
            c.outage.enabled = false;
            c.deck.enabled = false;
            c.user_rules.clear();
            break;
        case DetectorService::kOutage:
            c.residual.channels.clear();
            c.deck.enabled = false;
            c.user_rules.clear();
            break;
        case DetectorService::kDeck:
            c.residual.channels.clear();
            c.outage.enabled = false;
            break;
    }
    return c;
}

DetectorAdapter::DetectorAdapter(DetectorService which, const core::DetectorConfig& config,
                                 std::string source)
    : engine_(config_for(which, config)), source_(std::move(source)) {}

std::vector<std::string> DetectorAdapter::vehicles() const {
    std::vector<std::string> v;
    for (const auto& [name, seq] : seq_) {
        v.push_back(name);
    }
    return v;
}

std::vector<msg::ResidualHealth> DetectorAdapter::residual_health() const {
    std::vector<core::DetectorEngine::ResidualStatus> status;
    engine_.residual_status(status);
    std::map<std::string_view, msg::ResidualHealth> by_vehicle;
    for (const auto& s : status) {
        msg::ResidualHealth& h = by_vehicle[s.vehicle];
        wire::put(h.vehicle(), s.vehicle);
        h.t_us(s.t_us);
        if (h.channels().size() < 8) {  // the IDL's bound
            msg::ResidualChannelHealth c;
            wire::put(c.channel(), s.channel);
            c.g(static_cast<float>(s.g));
            c.h(static_cast<float>(s.h));
            c.active(s.active);
            h.channels().push_back(c);
        }
    }
    std::vector<msg::ResidualHealth> out;
    for (auto& [vehicle, h] : by_vehicle) {
        out.push_back(std::move(h));
    }
    return out;
}

void DetectorAdapter::publish(const std::vector<core::DetectionEvent>& events,
                              std::uint64_t received_ns, const dds::SampleMeta& meta,
                              std::vector<msg::FaultEvent>& out) {
    for (const auto& ev : events) {
        if (ev.type != core::EventType::kFault) {
            continue;  // violations stay inside the detector; reboots clear faults themselves
        }
        msg::FaultEvent f;
        f.vehicle(std::string(ev.vehicle));
        wire::put(f.kind(), core::to_string(ev.kind));
        f.detector(std::string(core::to_string(ev.detector)));
        wire::put(f.channel(), ev.channel);
        wire::put(f.source(), source_);
        f.active(ev.active);
        f.statistic(ev.statistic);
        f.threshold(ev.threshold);
        if (ev.detector == core::Detector::kResidual) {
            f.arl0_s(core::arl0_of(engine_.config().residual, ev.channel).value_or(0.0));
        }
        f.t_us(ev.t_us);
        f.seq(++seq_[std::string(ev.vehicle)]);
        f.hops().telemetry_received_ns(received_ns);
        f.hops().telemetry_published_ns(static_cast<std::uint64_t>(meta.source_ns));
        f.hops().detected_ns(dds::now_ns());
        out.push_back(std::move(f));
    }
}

void DetectorAdapter::on_state(const msg::State& s, const dds::SampleMeta& meta,
                               std::vector<msg::FaultEvent>& out) {
    scratch_.clear();
    const std::string vehicle = s.vehicle().c_str();
    seq_.try_emplace(vehicle, 0);
    core::StateSample c{s.t_us(),
                        vehicle,
                        {s.vel_mps()[0], s.vel_mps()[1], s.vel_mps()[2]},
                        {s.pos_m()[0], s.pos_m()[1], s.pos_m()[2]},
                        s.flying()};
    if (s.bs_active_valid()) {
        c.bs_active = s.bs_active();
        c.lighthouse_deck = s.lighthouse_deck();
        if (s.stations_fresh_valid()) {
            c.stations_fresh = s.stations_fresh();
        }
    }
    engine_.process(c, scratch_);
    publish(scratch_, s.received_ns(), meta, out);
}

void DetectorAdapter::on_update(const std::string& vehicle, const msg::Innovation& u,
                                std::uint64_t received_ns, const dds::SampleMeta& meta,
                                std::vector<msg::FaultEvent>& out) {
    seq_.try_emplace(vehicle, 0);
    scratch_.clear();
    core::UpdateSample c{u.t_us(), vehicle, wire::name(u.channel()), 0.0, 1.0, std::nullopt};
    if (u.has_residual()) {
        c.innovation = u.epsilon();
        c.variance = u.variance();
    } else {
        c.nis = u.nis();
    }
    c.predicted = u.predicted();
    if (wire::from_station(u.channel())) {
        c.basestation = u.basestation();
    }
    engine_.process(c, scratch_);
    publish(scratch_, received_ns, meta, out);
}

void DetectorAdapter::on_innovations(const msg::InnovationBatch& b, const dds::SampleMeta& meta,
                                     std::vector<msg::FaultEvent>& out) {
    const std::string vehicle = b.vehicle().c_str();
    for (const auto& u : b.updates()) {
        on_update(vehicle, u, b.received_ns(), meta, out);
    }
}

void DetectorAdapter::on_decks(const msg::Decks& d, const dds::SampleMeta& meta,
                               std::vector<msg::FaultEvent>& out) {
    scratch_.clear();
    const std::string vehicle = d.vehicle().c_str();
    seq_.try_emplace(vehicle, 0);
    engine_.process(core::DeckSample{d.t_us(), vehicle, d.count()}, scratch_);
    publish(scratch_, 0, meta, out);
}

void DetectorAdapter::on_values(const msg::NamedValues& v, const dds::SampleMeta& meta,
                                std::vector<msg::FaultEvent>& out) {
    scratch_.clear();
    const std::string vehicle = v.vehicle().c_str();
    seq_.try_emplace(vehicle, 0);
    for (const auto& x : v.values()) {
        engine_.process(core::VarSample{v.t_us(), vehicle, x.name().c_str(), x.value()}, scratch_);
    }
    publish(scratch_, v.received_ns(), meta, out);
}

}  // namespace cfguard::svc
