// SPDX-License-Identifier: Apache-2.0
#include "cfguard/session/profile.hpp"

#include <algorithm>
#include <cstdio>

namespace cfguard::gateway::session {

namespace {

using T = crtp::LogType;
using F = Field;

constexpr std::uint8_t kState = 0, kAttitude = 1, kImu = 2, kDeckBlock = 3, kLighthouse = 4;
constexpr std::uint8_t kMotion = kArbiter | kVelocityObserver | kTelemetry;

// Everything the gateway asks a vehicle for, in block order. The attitude block is exactly 26
// bytes with every candidate of stock firmware (3 floats, supervisor.info u16, pm.vbat and
// stabilizer.thrust floats, the two lighthouse u16 bit fields); the IMU block exactly 26 (3
// floats, 3 FP16, 4 u16); the lighthouse block 22 (4 floats, 3 FP16: a variance of 1e-5 m^2
// keeps 3 digits as a half float, and the innovation variance is dominated by sigma_R^2).
constexpr Candidate kCandidates[] = {
    {F::kX, kState, "stateEstimate.x", {}, kTelemetry},
    {F::kY, kState, "stateEstimate.y", {}, kTelemetry},
    {F::kZ, kState, "stateEstimate.z", {}, kArbiter | kTelemetry},
    {F::kVx, kState, "stateEstimate.vx", {}, kMotion},
    {F::kVy, kState, "stateEstimate.vy", {}, kMotion},
    {F::kVz, kState, "stateEstimate.vz", {}, kMotion},
    {F::kRoll, kAttitude, "stateEstimate.roll", {}, kMotion},
    {F::kPitch, kAttitude, "stateEstimate.pitch", {}, kMotion},
    {F::kYaw, kAttitude, "stateEstimate.yaw", {}, kVelocityObserver | kTelemetry},
    {F::kSupervisor, kAttitude, "supervisor.info", {}, kOutage | kArbiter | kTelemetry},
    {F::kIsFlying, kAttitude, "sys.isFlying", {}, kOutage | kArbiter | kTelemetry, F::kSupervisor},
    {F::kIsTumbled, kAttitude, "sys.isTumbled", {}, kArbiter | kTelemetry, F::kSupervisor},
    {F::kVbat, kAttitude, "pm.vbat", {}, kTelemetry},
    {F::kThrust, kAttitude, "stabilizer.thrust", {}, kArbiter | kTelemetry},
    // The stock outage path: an outage consumer only without the extension (coverage()).
    {F::kBsActive, kAttitude, "lighthouse.bsActive", {}, kTelemetry},
    {F::kBsReceive, kAttitude, "lighthouse.bsReceive", {}, kTelemetry},
    {F::kAccX, kImu, "cfguard.accRawX", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kAccX, kImu, "acc.x", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kAccY, kImu, "cfguard.accRawY", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kAccY, kImu, "acc.y", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kAccZ, kImu, "cfguard.accRawZ", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kAccZ, kImu, "acc.z", T::kFloat, kUnbalance | kVelocityObserver},
    {F::kGyroX, kImu, "gyro.x", T::kFp16, kTelemetry},
    {F::kGyroY, kImu, "gyro.y", T::kFp16, kTelemetry},
    {F::kGyroZ, kImu, "gyro.z", T::kFp16, kTelemetry},
    {F::kM1, kImu, "motor.m1", T::kUint16, kUnbalance},
    {F::kM2, kImu, "motor.m2", T::kUint16, kUnbalance},
    {F::kM3, kImu, "motor.m3", T::kUint16, kUnbalance},
    {F::kM4, kImu, "motor.m4", T::kUint16, kUnbalance},
    {F::kDecks, kDeckBlock, "cfguard.decks", {}, kDeck},
    {F::kAngle0Sweep0, kLighthouse, "lighthouse.rawAngle0xlh2", {}, kResidual, F::kCount, true},
    {F::kAngle0Sweep1, kLighthouse, "lighthouse.rawAngle0ylh2", {}, kResidual, F::kCount, true},
    {F::kAngle1Sweep0, kLighthouse, "lighthouse.rawAngle1xlh2", {}, kResidual, F::kCount, true},
    {F::kAngle1Sweep1, kLighthouse, "lighthouse.rawAngle1ylh2", {}, kResidual, F::kCount, true},
    {F::kVarPX, kLighthouse, "kalman.varPX", T::kFp16, kResidual, F::kCount, true},
    {F::kVarPY, kLighthouse, "kalman.varPY", T::kFp16, kResidual, F::kCount, true},
    {F::kVarPZ, kLighthouse, "kalman.varPZ", T::kFp16, kResidual, F::kCount, true},
};

// Candidates are grouped by field and each field's block is fixed: the table's own order is
// the order of the values in each block.
constexpr bool grouped_by_field() {
    for (std::size_t i = 1; i < std::size(kCandidates); ++i) {
        for (std::size_t j = 0; j + 1 < i; ++j) {
            if (kCandidates[j].field == kCandidates[i].field &&
                kCandidates[i - 1].field != kCandidates[i].field) {
                return false;
            }
        }
        if (kCandidates[i].field == kCandidates[i - 1].field &&
            kCandidates[i].block != kCandidates[i - 1].block) {
            return false;
        }
    }
    return true;
}
static_assert(grouped_by_field(), "a field's candidates sit together, in one block");

constexpr bool every_field_has_a_candidate() {
    for (std::size_t f = 0; f < kFieldCount; ++f) {
        bool found = false;
        for (const auto& c : kCandidates) {
            found = found || static_cast<std::size_t>(c.field) == f;
        }
        if (!found) {
            return false;
        }
    }
    return true;
}
static_assert(every_field_has_a_candidate());

// The extension's decks and stock's sys.* flags are alternatives, not wants: their absence
// blinds nothing where the vehicle has what they stand for.
bool optional_candidate(const Candidate& c) {
    return c.unless != Field::kCount || c.field == Field::kDecks;
}

constexpr std::size_t kLogPacketValueBytes = 26;

}  // namespace

double TelemetryProfile::packets_per_s() const {
    double pps = 0.0;
    for (const auto& b : blocks) {
        pps += 1000.0 / b.spec.period_ms;
    }
    return pps;
}

TelemetryProfile telemetry_profile(const Toc& log_toc, bool innovation_stream) {
    TelemetryProfile p;
    std::array<ProfileBlock, kBlocks.size()> blocks;
    std::array<std::size_t, kBlocks.size()> bytes{};
    for (std::size_t b = 0; b < kBlocks.size(); ++b) {
        blocks[b].spec.name = std::string(kBlocks[b].name);
        blocks[b].spec.period_ms = kBlocks[b].period_ms;
    }
    for (std::size_t i = 0; i < std::size(kCandidates);) {
        // One field: its candidates from i to end.
        std::size_t end = i;
        while (end < std::size(kCandidates) && kCandidates[end].field == kCandidates[i].field) {
            ++end;
        }
        const Candidate* chosen = nullptr;
        const TocEntry* entry = nullptr;
        for (std::size_t k = i; k < end && chosen == nullptr; ++k) {
            const Candidate& c = kCandidates[k];
            if (c.unless != Field::kCount && p.has(c.unless)) {
                continue;
            }
            if (const TocEntry* e = log_toc.find(c.variable)) {
                chosen = &c, entry = e;
            }
        }
        const Candidate& wanted = kCandidates[end - 1];  // the stock name, when several
        if (wanted.stock_only && innovation_stream) {
            i = end;
            continue;
        }
        const bool skipped = wanted.unless != Field::kCount && p.has(wanted.unless);
        if (chosen == nullptr) {
            if (!skipped && !optional_candidate(wanted)) {
                p.missing.push_back(
                    {std::string(wanted.variable), wanted.consumers, "not in the log TOC"});
            }
            i = end;
            continue;
        }
        const auto type = chosen->fetch_as != T{} ? chosen->fetch_as : T{entry->type};
        const std::size_t size = crtp::log_type_size(static_cast<std::uint8_t>(type));
        if (size == 0 || bytes[chosen->block] + size > kLogPacketValueBytes) {
            p.missing.push_back(
                {std::string(chosen->variable), chosen->consumers,
                 size == 0 ? "of an unknown log type"
                           : "does not fit block " + std::string(kBlocks[chosen->block].name)});
            i = end;
            continue;
        }
        bytes[chosen->block] += size;
        ProfileBlock& block = blocks[chosen->block];
        block.spec.variables.emplace_back(chosen->variable);
        block.spec.fetch_as.push_back(type);
        block.fields.push_back(chosen->field);
        block.consumers.push_back(chosen->consumers);
        p.present[static_cast<std::size_t>(chosen->field)] = true;
        if (chosen->field == Field::kAccX) {
            p.raw_acc = chosen->variable.starts_with("cfguard.");
        }
        i = end;
    }
    // The flags give the flying and tumbled state: without supervisor.info only its other
    // bits are lost, which no detector reads.
    if (p.has(Field::kIsFlying) && p.has(Field::kIsTumbled)) {
        for (auto& m : p.missing) {
            if (m.variable == "supervisor.info") {
                m.consumers = kTelemetry;
                m.why = "not in the log TOC; sys.isFlying and sys.isTumbled stand in";
            }
        }
    }
    for (auto& b : blocks) {
        if (!b.fields.empty()) {
            p.blocks.push_back(std::move(b));
        }
    }
    return p;
}

void add_watched(TelemetryProfile& profile, const Toc& log_toc,
                 const std::vector<WatchedVariable>& watched, double budget_pps,
                 double reserved_pps, std::size_t max_variables) {
    std::vector<ProfileBlock> added;
    std::size_t bytes = kLogPacketValueBytes;  // a new block first
    std::size_t carried = 0;
    const double block_pps = 1000.0 / kWatchedPeriodMs;
    for (const auto& w : watched) {
        const TocEntry* e = log_toc.find(w.variable);
        const std::size_t size =
            e == nullptr ? 0 : crtp::log_type_size(static_cast<std::uint8_t>(e->type));
        std::string why;
        if (e == nullptr) {
            why = "not in the log TOC";
        } else if (size == 0) {
            why = "of an unknown log type";
        } else if (carried == max_variables) {
            why = "more than the " + std::to_string(max_variables) +
                  " watched variables a values sample carries";
        } else if (bytes + size > kLogPacketValueBytes &&
                   profile.packets_per_s() + block_pps * static_cast<double>(added.size() + 1) +
                           reserved_pps >
                       budget_pps) {
            char buf[120];
            std::snprintf(buf, sizeof buf,
                          "over the link's budget: another block of %.0f packets/s on %.0f "
                          "would pass %.0f",
                          block_pps,
                          profile.packets_per_s() + block_pps * static_cast<double>(added.size()) +
                              reserved_pps,
                          budget_pps);
            why = buf;
        }
        if (!why.empty()) {
            profile.missing.push_back({w.variable, w.consumers, why});
            continue;
        }
        if (bytes + size > kLogPacketValueBytes) {
            added.emplace_back();
            added.back().spec.name =
                "values" + (added.size() == 1 ? std::string() : std::to_string(added.size()));
            added.back().spec.period_ms = kWatchedPeriodMs;
            bytes = 0;
        }
        ProfileBlock& b = added.back();
        b.spec.variables.push_back(w.variable);
        b.spec.fetch_as.push_back(T{e->type});
        b.fields.push_back(Field::kCount);
        b.consumers.push_back(w.consumers);
        bytes += size;
        ++carried;
    }
    for (auto& b : added) {
        profile.blocks.push_back(std::move(b));
    }
}

void drop_stock_residual(TelemetryProfile& profile, const std::string& why) {
    for (auto& b : profile.blocks) {
        for (std::size_t i = 0; i < b.fields.size();) {
            const auto f = static_cast<std::size_t>(b.fields[i]);
            const bool stock_only = std::any_of(
                std::begin(kCandidates), std::end(kCandidates), [&](const Candidate& c) {
                    return static_cast<std::size_t>(c.field) == f && c.stock_only;
                });
            if (!stock_only) {
                ++i;
                continue;
            }
            profile.present[f] = false;
            profile.missing.push_back({b.spec.variables[i], b.consumers[i], why});
            b.spec.variables.erase(b.spec.variables.begin() + static_cast<std::ptrdiff_t>(i));
            b.spec.fetch_as.erase(b.spec.fetch_as.begin() + static_cast<std::ptrdiff_t>(i));
            b.fields.erase(b.fields.begin() + static_cast<std::ptrdiff_t>(i));
            b.consumers.erase(b.consumers.begin() + static_cast<std::ptrdiff_t>(i));
        }
    }
    std::erase_if(profile.blocks, [](const ProfileBlock& b) { return b.fields.empty(); });
}

namespace {

struct ConsumerDef {
    Consumer bit;
    std::string_view name;
    /// Without the extension: what remains, and why.
    Coverage stock;
    std::string_view stock_detail;
    /// Without one of its fields the consumer does not run at all (else it runs without it).
    bool needs_every_field;
};

constexpr ConsumerDef kConsumers[] = {
    {kResidual, "residual", Coverage::kNone, "stock firmware: no innovation stream", true},
    {kOutage, "outage", Coverage::kNone,
     "stock firmware: no innovation stream; only a silent link is seen", true},
    {kDeck, "deck", Coverage::kPartial,
     "stock firmware: the boot decks only (deck.bc* params or one-wire memories); a deck lost "
     "in flight is not seen",
     true},
    {kUnbalance, "unbalance", Coverage::kPartial,
     "stock firmware: the accelerometer after its 30 Hz low-pass", true},
    {kArbiter, "arbiter", Coverage::kLive, "", false},
    {kVelocityObserver, "velocity_observer", Coverage::kNone,
     "stock firmware: no position-update times, which come with the innovation stream", true},
};

}  // namespace

std::string consumer_names(std::uint8_t consumers) {
    std::string s;
    for (const auto& c : kConsumers) {
        if ((consumers & c.bit) != 0) {
            s += (s.empty() ? "" : ", ") + std::string(c.name);
        }
    }
    if ((consumers & kUserRules) != 0) {
        s += (s.empty() ? "" : ", ") + std::string("the user rules");
    }
    if ((consumers & kTelemetry) != 0) {
        s += s.empty() ? "the telemetry samples" : " and the telemetry samples";
    }
    return s;
}

std::vector<ConsumerCoverage> coverage(const TelemetryProfile& profile, int extension) {
    std::vector<ConsumerCoverage> out;
    for (const auto& c : kConsumers) {
        ConsumerCoverage r{c.name, Coverage::kLive, ""};
        // The deck count's only source is the extension's variable: it counts as missing
        // only where the extension should have it.
        if (extension == 0 && c.bit == kOutage && profile.has(Field::kBsActive)) {
            r = {c.name, Coverage::kPartial,
                 "stock firmware: total Lighthouse outages from lighthouse.bsActive (100 Hz); "
                 "the other channels need the innovation stream"};
        } else if (extension == 0 && c.bit == kResidual && profile.has(Field::kAngle0Sweep0)) {
            r = {c.name, Coverage::kPartial,
                 "stock firmware: the sweep channel, predicted by the gateway from the logged "
                 "angles of stations 0 and 1; no heading channel"};
        } else if (extension == 0 && c.bit == kDeck) {
            // The boot count, and the decks whose own variable is watched (add_watched).
            std::string watched;
            for (const auto& b : profile.blocks) {
                for (std::size_t i = 0; b.watched() && i < b.fields.size(); ++i) {
                    if ((b.consumers[i] & kDeck) != 0) {
                        watched += (watched.empty() ? "" : ", ") + b.spec.variables[i];
                    }
                }
            }
            r = {c.name, Coverage::kPartial,
                 watched.empty()
                     ? std::string(c.stock_detail)
                     : "stock firmware: boot decks; lost in flight: a still " + watched + " only"};
            out.push_back(std::move(r));
            continue;
        } else if (extension == 0) {
            r.coverage = c.stock;
            r.detail = std::string(c.stock_detail);
        } else if (c.bit == kDeck && !profile.has(Field::kDecks)) {
            r = {c.name, Coverage::kPartial, "no cfguard.decks: the boot deck count only"};
        }
        std::string lacking;
        for (const auto& m : profile.missing) {
            if ((m.consumers & c.bit) != 0) {
                lacking += (lacking.empty() ? "" : ", ") + m.variable;
            }
        }
        if (!lacking.empty() && r.coverage != Coverage::kNone) {
            r.coverage = c.needs_every_field ? Coverage::kNone : Coverage::kPartial;
            r.detail += (r.detail.empty() ? "without " : "; without ") + lacking;
        }
        out.push_back(std::move(r));
    }
    return out;
}

}  // namespace cfguard::gateway::session
