// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/detector_engine.hpp"
#include "cfguard/core/time.hpp"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <limits>

#include "cfguard/core/nis.hpp"
#include "cfguard/core/station_monitor.hpp"

namespace cfguard::core {

namespace {
constexpr int kUnknownSlot = -2;
constexpr int kNotMonitored = -1;
// The one-wire bus identifies up to 100 slaves (thesis 2.3); a larger count is corrupt.
constexpr std::int64_t kMaxDeckCount = 100;

// The channel names of lost stations: the bits of lighthouse.bsActive.
constexpr std::array<std::string_view, 16> kStationChannels{
    "bs0", "bs1", "bs2",  "bs3",  "bs4",  "bs5",  "bs6",  "bs7",
    "bs8", "bs9", "bs10", "bs11", "bs12", "bs13", "bs14", "bs15"};

std::array<std::int64_t, 16> filled(std::int64_t v) {
    std::array<std::int64_t, 16> a{};
    a.fill(v);
    return a;
}

bool all_finite(const std::array<double, 3>& a) {
    return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}
}  // namespace

struct DetectorEngine::Vehicle {
    Vehicle(std::string vehicle_id, const DetectorConfig& c,
            const std::vector<UserRule>& deck_rules)
        : id(std::move(vehicle_id)),
          residual(c.residual),
          outage(c.outage),
          user(c.user_rules, c.outage.evaluate_hz),
          deck_live(deck_rules, c.outage.evaluate_hz),
          stations(c.outage.timeout_us) {}

    void reset() {
        residual.reset();
        outage.reset();
        deck.reset();
        user.reset();
        deck_live.reset();
        stations.reset();
        for (auto& r : station_residual) {
            r.reset();
        }
        station_noise.reset();
        station_heard_us.fill(kNeverHeard);
        stations_heard = false;
        flying = false;
    }

    std::string id;
    VehicleClock clock;
    ResidualDetector residual;
    OutageMonitor outage;
    DeckMonitor deck;
    UserRuleMonitor user;
    UserRuleMonitor deck_live;  // the stock deck liveness watchdogs (kDeckLiveness)
    StationMonitor stations;    // the base stations one by one
    /// The station channel's residual per base station, made at its first update, and the
    /// stations whose station_noise is raised.
    std::array<std::optional<ResidualChannel>, 16> station_residual;
    std::bitset<16> station_noise;
    // Without bs_active, the stations its updates came from: their latest vehicle time.
    static constexpr std::int64_t kNeverHeard = std::numeric_limits<std::int64_t>::min() / 2;
    std::array<std::int64_t, 16> station_heard_us = filled(kNeverHeard);
    bool stations_heard = false;
    bool flying = false;
    std::vector<int> residual_slot;  // by channel id
};

DetectorEngine::DetectorEngine(DetectorConfig config)
    : config_(std::move(config)),
      deck_rules_(config_.deck.enabled ? deck_liveness_rules(config_.deck)
                                       : std::vector<UserRule>{}) {
    const auto& channels = config_.residual.channels;
    for (std::size_t i = 0; i < channels.size(); ++i) {
        if (!config_.residual.station_channel.empty() &&
            channels[i].name == config_.residual.station_channel) {
            station_channel_ = i;
        }
    }
}
DetectorEngine::~DetectorEngine() = default;

std::size_t DetectorEngine::channel_id(std::string_view name) {
    auto it = channel_ids_.find(name);
    if (it == channel_ids_.end()) {
        it = channel_ids_.emplace(std::string(name), channel_names_.size()).first;
        channel_names_.emplace_back(it->first);
    }
    return it->second;
}

void DetectorEngine::emit_outage(const Vehicle& v, std::vector<DetectionEvent>& out) {
    for (const auto& c : outage_scratch_) {
        out.push_back({c.t_us, v.id, Detector::kOutage, channel_names_[c.channel],
                       EventType::kFault, FaultKind::kScalarFreq, c.active, c.silent_s, c.timeout_s,
                       false});
    }
    outage_scratch_.clear();
}

void DetectorEngine::emit_user(const Vehicle& v, std::vector<DetectionEvent>& out) {
    for (const auto& c : user_scratch_) {
        const UserRule& r = config_.user_rules[c.rule];
        double threshold = r.threshold;
        if (r.kind == UserRuleKind::kOutside) {
            threshold = c.value > r.hi ? r.hi : r.lo;
        } else if (r.kind == UserRuleKind::kWatchdog) {
            threshold = to_seconds(r.timeout_us);
        }
        out.push_back({c.t_us, v.id, Detector::kUser, r.name, EventType::kFault, FaultKind::kUser,
                       c.active, c.statistic, threshold, false});
    }
    user_scratch_.clear();
}

void DetectorEngine::emit_deck_live(const Vehicle& v, std::vector<DetectionEvent>& out) {
    for (const auto& c : deck_scratch_) {
        const UserRule& r = deck_rules_[c.rule];
        out.push_back({c.t_us, v.id, Detector::kDeck, r.name, EventType::kFault, FaultKind::kOw,
                       c.active, c.statistic, to_seconds(r.timeout_us), false});
    }
    deck_scratch_.clear();
}

bool DetectorEngine::admit(Vehicle& v, std::int64_t t_us, std::vector<DetectionEvent>& out) {
    const std::int64_t previous_us = v.clock.last_us();
    const auto check = admit_time(v.clock, t_us, counters_);
    if (check == VehicleClock::Check::kBackwards) {
        return false;
    }
    if (check == VehicleClock::Check::kReboot) {
        out.push_back({t_us, v.id, Detector::kVehicle, "", EventType::kReboot, FaultKind::kReboot,
                       false, to_seconds(previous_us), 0.0, false});
        for (std::size_t i = 0; i < v.residual.channel_count(); ++i) {
            if (v.residual.channel(i).active()) {
                out.push_back({t_us, v.id, Detector::kResidual, config_.residual.channels[i].name,
                               EventType::kFault, FaultKind::kRunTest, false, 0.0, 0.0, true});
            }
        }
        for (std::size_t c = 0; c < channel_names_.size(); ++c) {
            if (v.outage.active(c)) {
                out.push_back({t_us, v.id, Detector::kOutage, channel_names_[c], EventType::kFault,
                               FaultKind::kScalarFreq, false, 0.0, 0.0, true});
            }
        }
        if (v.deck.active()) {
            out.push_back({t_us, v.id, Detector::kDeck, "ow", EventType::kFault, FaultKind::kOw,
                           false, 0.0, static_cast<double>(v.deck.boot_count()), true});
        }
        for (std::size_t r = 0; r < v.user.size(); ++r) {
            if (v.user.active(r)) {
                out.push_back({t_us, v.id, Detector::kUser, config_.user_rules[r].name,
                               EventType::kFault, FaultKind::kUser, false, 0.0, 0.0, true});
            }
        }
        for (std::size_t b = 0; b < v.station_residual.size(); ++b) {
            if (v.station_noise.test(b)) {
                out.push_back({t_us, v.id, Detector::kResidual, kStationChannels[b],
                               EventType::kFault, FaultKind::kStationNoise, false, 0.0, 0.0, true});
            }
        }
        for (int b = 0; b < 16; ++b) {
            if (v.stations.active(b)) {
                out.push_back({t_us, v.id, Detector::kOutage,
                               kStationChannels[static_cast<std::size_t>(b)], EventType::kFault,
                               FaultKind::kStationLost, false, 0.0, 0.0, true});
            }
        }
        for (std::size_t r = 0; r < v.deck_live.size(); ++r) {
            if (v.deck_live.active(r)) {
                out.push_back({t_us, v.id, Detector::kDeck, deck_rules_[r].name, EventType::kFault,
                               FaultKind::kOw, false, 0.0, 0.0, true});
            }
        }
        v.reset();
    }
    if (check == VehicleClock::Check::kInOrder && v.clock.has_time() &&
        t_us - previous_us > kTelemetryGapUs) {
        v.outage.resume(t_us);  // a gap in the telemetry is not silence of its channels
    }
    // Periodic evaluations that fell between the previous sample and this one, in time order.
    v.outage.advance(t_us, outage_scratch_);
    v.user.advance(t_us, user_scratch_);
    v.deck_live.advance(t_us, deck_scratch_);
    // Each list is in time order; only events of more than one need merging.
    const bool merge = (outage_scratch_.empty() ? 0 : 1) + (user_scratch_.empty() ? 0 : 1) +
                           (deck_scratch_.empty() ? 0 : 1) >
                       1;
    const auto merged_from = out.size();
    emit_outage(v, out);
    emit_user(v, out);
    emit_deck_live(v, out);
    if (merge) {
        std::stable_sort(
            out.begin() + static_cast<std::ptrdiff_t>(merged_from), out.end(),
            [](const DetectionEvent& a, const DetectionEvent& b) { return a.t_us < b.t_us; });
    }
    return true;
}

void DetectorEngine::finish(Vehicle& v, std::int64_t t_us, std::vector<DetectionEvent>& out) {
    v.outage.evaluate(t_us, outage_scratch_);
    emit_outage(v, out);
    v.user.evaluate(t_us, user_scratch_);
    emit_user(v, out);
    v.deck_live.evaluate(t_us, deck_scratch_);
    emit_deck_live(v, out);
    v.clock.accept(t_us);
    ++counters_.accepted;
}

bool DetectorEngine::process(const StateSample& s, std::vector<DetectionEvent>& out) {
    if (!all_finite(s.vel_mps) || !all_finite(s.pos_m)) {
        return counters_.reject(RejectReason::kNonFinite);
    }
    const double speed = std::hypot(s.vel_mps[0], s.vel_mps[1], s.vel_mps[2]);
    if (!std::isfinite(speed)) {
        return counters_.reject(RejectReason::kNonFinite);
    }
    if (speed > kMaxSpeedMps) {
        return counters_.reject(RejectReason::kOutOfRange);
    }
    Vehicle& v = vehicles_.get(s.vehicle, config_, deck_rules_);
    if (!admit(v, s.t_us, out)) {
        return false;
    }
    v.residual.on_state(speed);
    if (s.flying) {
        v.flying = *s.flying;
        v.outage.on_flying(s.t_us, *s.flying, outage_scratch_);
        emit_outage(v, out);
    }
    if (s.bs_active) {
        const std::size_t cid = channel_id(kLighthouseChannel);
        if (s.lighthouse_deck) {
            v.outage.expect(cid, kLighthouseChannel);
        }
        // Positions reach the filter when a station is in use, and where its logged angles
        // can tell, they move: a frozen bsActive over frozen angles is a deck gone silent.
        std::uint16_t in_use = *s.bs_active;
        if (s.stations_fresh) {
            constexpr std::uint16_t kLogged = 0b11;
            in_use = static_cast<std::uint16_t>((in_use & ~kLogged) |
                                                (in_use & kLogged & *s.stations_fresh));
        }
        if (in_use != 0) {
            v.outage.on_update(s.t_us, cid, kLighthouseChannel, outage_scratch_);
            emit_outage(v, out);
        }
        watch_stations(v, s.t_us, *s.bs_active, out);
    } else if (v.stations_heard) {
        std::uint16_t heard = 0;
        for (std::size_t b = 0; b < v.station_heard_us.size(); ++b) {
            if (s.t_us - v.station_heard_us[b] <= kStationInUseUs) {
                heard = static_cast<std::uint16_t>(heard | (1u << b));
            }
        }
        watch_stations(v, s.t_us, heard, out);
    }
    finish(v, s.t_us, out);
    return true;
}

void DetectorEngine::watch_stations(Vehicle& v, std::int64_t t_us, std::uint16_t in_use,
                                    std::vector<DetectionEvent>& out) {
    if (!config_.outage.enabled) {
        return;
    }
    station_scratch_.clear();
    v.stations.on_sample(t_us, in_use, v.flying, station_scratch_);
    for (const auto& c : station_scratch_) {
        out.push_back({c.t_us, v.id, Detector::kOutage,
                       kStationChannels[static_cast<std::size_t>(c.station)], EventType::kFault,
                       FaultKind::kStationLost, c.active, c.silent_s,
                       to_seconds(v.stations.timeout_us()), false});
    }
}

bool DetectorEngine::process(const UpdateSample& s, std::vector<DetectionEvent>& out) {
    double eta = 0.0;
    if (s.nis) {
        if (!std::isfinite(*s.nis)) {
            return counters_.reject(RejectReason::kNonFinite);
        }
        if (*s.nis < 0.0) {
            return counters_.reject(RejectReason::kOutOfRange);
        }
        eta = *s.nis;
    } else {
        if (!std::isfinite(s.innovation) || !std::isfinite(s.variance)) {
            return counters_.reject(RejectReason::kNonFinite);
        }
        if (s.variance <= 0.0) {
            return counters_.reject(RejectReason::kBadVariance);
        }
        const auto n = nis(s.innovation, s.variance);
        if (!n) {
            return counters_.reject(
                RejectReason::kNonFinite);  // finite inputs whose ratio overflows
        }
        eta = *n;
    }
    Vehicle& v = vehicles_.get(s.vehicle, config_, deck_rules_);
    if (!admit(v, s.t_us, out)) {
        return false;
    }
    const std::size_t cid = channel_id(s.channel);
    if (!s.predicted) {
        v.outage.on_update(s.t_us, cid, s.channel, outage_scratch_);
        emit_outage(v, out);
        if (s.basestation && *s.basestation >= 0 &&
            static_cast<std::size_t>(*s.basestation) < v.station_heard_us.size()) {
            v.station_heard_us[static_cast<std::size_t>(*s.basestation)] = s.t_us;
            v.stations_heard = true;
        }
    }

    if (cid >= v.residual_slot.size()) {
        v.residual_slot.resize(cid + 1, kUnknownSlot);
    }
    int& slot = v.residual_slot[cid];
    if (slot == kUnknownSlot) {
        const auto idx = v.residual.channel_index(s.channel);
        slot = idx ? static_cast<int>(*idx) : kNotMonitored;
    }
    if (slot >= 0) {
        const auto idx = static_cast<std::size_t>(slot);
        const ResidualStep step = v.residual.on_update(s.t_us, idx, eta);
        const std::string_view name = config_.residual.channels[idx].name;
        if (step.violation) {
            out.push_back({s.t_us, v.id, Detector::kResidual, name, EventType::kViolation,
                           FaultKind::kRunTest, true, step.g, step.h, false});
        }
        if (step.change != FaultChange::kNone) {
            out.push_back({s.t_us, v.id, Detector::kResidual, name, EventType::kFault,
                           FaultKind::kRunTest, step.change == FaultChange::kActivated, step.g,
                           step.h, false});
        }
        if (idx == station_channel_ && s.basestation && *s.basestation >= 0 &&
            static_cast<std::size_t>(*s.basestation) < v.station_residual.size()) {
            // The same NIS and threshold, on this station's updates alone: one station's
            // light gone bad (a reflection, a station moved) shows there first.
            const auto b = static_cast<std::size_t>(*s.basestation);
            auto& station = v.station_residual[b];
            if (!station) {
                station.emplace(config_.residual.channels[idx], config_.residual.clear_after_us);
            }
            const ResidualStep st = station->update(s.t_us, eta, step.h);
            // Named at its onset only while no other station is: one bad station pulls the
            // estimate, and then the others' updates disagree with it too.
            const bool raise = st.change == FaultChange::kActivated && v.station_noise.none();
            const bool clear = st.change == FaultChange::kCleared && v.station_noise.test(b);
            if (raise || clear) {
                v.station_noise.set(b, raise);
                out.push_back({s.t_us, v.id, Detector::kResidual, kStationChannels[b],
                               EventType::kFault, FaultKind::kStationNoise, raise, st.g, st.h,
                               false});
            }
        }
    }
    finish(v, s.t_us, out);
    return true;
}

bool DetectorEngine::process(const DeckSample& s, std::vector<DetectionEvent>& out) {
    if (s.count < 0 || s.count > kMaxDeckCount) {
        return counters_.reject(RejectReason::kOutOfRange);
    }
    Vehicle& v = vehicles_.get(s.vehicle, config_, deck_rules_);
    if (!admit(v, s.t_us, out)) {
        return false;
    }
    if (config_.deck.enabled) {
        const FaultChange change = v.deck.on_count(static_cast<int>(s.count));
        if (change != FaultChange::kNone) {
            out.push_back({s.t_us, v.id, Detector::kDeck, "ow", EventType::kFault, FaultKind::kOw,
                           change == FaultChange::kActivated, static_cast<double>(s.count),
                           static_cast<double>(v.deck.boot_count()), false});
        }
    }
    finish(v, s.t_us, out);
    return true;
}

bool DetectorEngine::process(const VarSample& s, std::vector<DetectionEvent>& out) {
    if (!std::isfinite(s.value)) {
        return counters_.reject(RejectReason::kNonFinite);
    }
    Vehicle& v = vehicles_.get(s.vehicle, config_, deck_rules_);
    if (!admit(v, s.t_us, out)) {
        return false;
    }
    v.user.on_value(s.t_us, s.name, s.value, user_scratch_);
    emit_user(v, out);
    v.deck_live.on_value(s.t_us, s.name, s.value, deck_scratch_);
    emit_deck_live(v, out);
    finish(v, s.t_us, out);
    return true;
}

void DetectorEngine::residual_status(std::vector<ResidualStatus>& out) const {
    vehicles_.for_each([&](const Vehicle& v) {
        for (std::size_t i = 0; i < v.residual.channel_count(); ++i) {
            out.push_back({v.id, v.clock.last_us(), config_.residual.channels[i].name,
                           v.residual.channel(i).cusum().g(), v.residual.threshold(i),
                           v.residual.channel(i).active()});
        }
    });
}

}  // namespace cfguard::core
