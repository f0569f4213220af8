// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/session/session.hpp"

namespace cfguard::gateway::session {

/// A value the gateway reads from a vehicle's log, by the role it plays in the DDS samples.
/// Position and velocity are the estimator's (stateEstimate.*, world frame); attitude in
/// degrees, pitch nose-down positive; the sys.* flags are read only where supervisor.info is
/// missing; the accelerometer in g (before the low-pass with the extension), the gyro in deg/s.
enum class Field : std::uint8_t {
    // clang-format off
    kX, kY, kZ, kVx, kVy, kVz,
    kRoll, kPitch, kYaw,
    kSupervisor, kIsFlying, kIsTumbled,
    kVbat, kThrust,
    kAccX, kAccY, kAccZ, kGyroX, kGyroY, kGyroZ,
    kM1, kM2, kM3, kM4,
    kDecks,  // the extension's live deck count
    kBsActive, kBsReceive,  // lighthouse.* bit fields: the stock outage path
    // The stock residual path (without the innovation stream): photodiode 0's raw LH2 angles
    // of stations 0 and 1 (sweep 0, sweep 1) and the estimate's position variance.
    kAngle0Sweep0, kAngle0Sweep1, kAngle1Sweep0, kAngle1Sweep1,
    kVarPX, kVarPY, kVarPZ,
    kCount
    // clang-format on
};
inline constexpr std::size_t kFieldCount = static_cast<std::size_t>(Field::kCount);

/// Who reads a field, as bits: the detectors and actions a missing variable blinds.
enum Consumer : std::uint8_t {
    kResidual = 1u << 0,
    kOutage = 1u << 1,
    kDeck = 1u << 2,
    kUnbalance = 1u << 3,
    kArbiter = 1u << 4,
    kVelocityObserver = 1u << 5,
    kTelemetry = 1u << 6,  // published and recorded for people and tools, no detector
    kUserRules = 1u << 7,  // a lab's user rules (cfguard-deck)
};

/// The log block a field travels in, and how often.
struct BlockDef {
    std::string_view name;
    std::uint32_t period_ms;
};
inline constexpr std::array<BlockDef, 5> kBlocks{{
    {"state", 10},
    {"attitude", 10},
    {"imu", 2},  // 500 Hz: the unbalance EKF's rate (thesis 4.5)
    {"decks", 500},
    {"lighthouse", 10},  // the stock residual's angles, at the state's rate
}};

/// One candidate source of a field. Candidates of a field are tried in table order, the first
/// the vehicle's TOC has wins; `unless` skips a candidate whose role another field already
/// fills (the sys.* flags stand in for supervisor.info only where it is missing).
struct Candidate {
    Field field;
    std::uint8_t block;         // index into kBlocks
    std::string_view variable;  // group.name in the TOC
    crtp::LogType fetch_as{};   // LogType{} (0): the TOC's own type
    std::uint8_t consumers;     // Consumer bits
    Field unless = Field::kCount;
    /// Only for a vehicle without the innovation stream, which says the same and more.
    bool stock_only = false;
};

/// A variable the profile wanted and could not have, with who goes without it.
struct MissingVariable {
    std::string variable;
    std::uint8_t consumers = 0;
    std::string why;  // "not in the log TOC", "does not fit block imu"
};

struct ProfileBlock {
    LogBlockSpec spec;
    /// The role of each variable, in spec.variables' order; Field::kCount for a watched
    /// variable, published by name (add_watched).
    std::vector<Field> fields;
    std::vector<std::uint8_t> consumers;  // who reads each (Consumer bits), in the same order
    [[nodiscard]] bool watched() const { return !fields.empty() && fields[0] == Field::kCount; }
};

/// The telemetry profile for one vehicle, built from its own log TOC.
struct TelemetryProfile {
    std::vector<ProfileBlock> blocks;
    std::vector<MissingVariable> missing;
    std::array<bool, kFieldCount> present{};
    /// The accelerometer is the extension's, before the firmware's 30 Hz low-pass.
    bool raw_acc = false;
    [[nodiscard]] bool has(Field f) const { return present[static_cast<std::size_t>(f)]; }
    [[nodiscard]] double packets_per_s() const;
};

/// Every variable a detector wants that this TOC has, in the blocks of kBlocks (a block with
/// nothing is left out; a variable whose type would push its block past a log packet's 26
/// bytes is missing, not a reason to refuse the block); what is not there, by name and by
/// who goes without it. With the extension's `cfguard.*` variables in the TOC they are taken
/// over the stock ones; with its innovation stream the stock residual's variables are not
/// asked for.
TelemetryProfile telemetry_profile(const Toc& log_toc, bool innovation_stream);

/// Takes the stock residual's variables out of the profile (they are then missing, for `why`):
/// for a vehicle whose logged angles cannot be predicted, e.g. without base stations 0 and 1 in
/// its Lighthouse memory.
void drop_stock_residual(TelemetryProfile& profile, const std::string& why);

/// A log variable carried by name on the values topic, and who watches it.
struct WatchedVariable {
    std::string variable;    // group.name in the TOC
    std::uint8_t consumers;  // kUserRules, kDeck
};

/// The period of the watched variables' blocks: a user rule decides on each value, a
/// watchdog's timeout is a second or more.
inline constexpr std::uint32_t kWatchedPeriodMs = 100;

/// Adds `values` blocks (kWatchedPeriodMs) with each watched variable the TOC has, as its TOC
/// type, as many blocks as 26 bytes each need; a variable already in a block of the profile is
/// carried again here, by name. Not in the TOC, of a type a log block cannot carry, or beyond
/// the link's budget (the profile's packets/s plus `reserved_pps` plus this block's over
/// `budget_pps`), a variable is missing with the reason: the detection profile is never what
/// makes room. At most `max_variables` (the values topic's bound).
void add_watched(TelemetryProfile& profile, const Toc& log_toc,
                 const std::vector<WatchedVariable>& watched, double budget_pps,
                 double reserved_pps, std::size_t max_variables = 16);

/// How much of a detector or action a vehicle's firmware lets run.
enum class Coverage : std::uint8_t { kLive, kPartial, kNone };

struct ConsumerCoverage {
    std::string_view name;  // residual, outage, deck, unbalance, arbiter, velocity_observer
    Coverage coverage;
    std::string detail;  // what it lacks; empty when live
};

/// What runs for a vehicle with this profile: innovations and the deck count come only with
/// the extension (`extension` > 0); the rest, and the stock residual and outage paths, from the
/// fields present.
std::vector<ConsumerCoverage> coverage(const TelemetryProfile& profile, int extension);

/// "residual, outage" for the Consumer bits set.
[[nodiscard]] std::string consumer_names(std::uint8_t consumers);

}  // namespace cfguard::gateway::session
