// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/arbiter_phases.hpp"

#include <span>

namespace cfguard::core {

namespace {

using P = Phase;
using E = PhaseEffect;
namespace c = phase_condition;

/// Fires when every bit of `required` is set and every bit of `excluded` clear.
struct Transition {
    P to;
    E effect;
    std::uint32_t required = 0;
    std::uint32_t excluded = 0;
};

// Thesis 4.4 and Fig. 4.14, in order. A tumble or a freefall fault ends every phase but the two
// that have already ended the flight.
constexpr Transition kTumbleFreefall{P::kFreefall, E::kFreefall, c::kTumbled};
constexpr Transition kFaultFreefall{P::kFreefall, E::kFreefall, c::kFreefallWanted};

// Flying and released alike: a deck fault on the ground locks; a controlling fault in the air
// starts its action (on the ground nothing takes control; alerts are reported anywhere).
constexpr std::array kFlying{kTumbleFreefall, kFaultFreefall,
                             Transition{P::kLocked, E::kLock, c::kOwActive, c::kAirborne},
                             Transition{P::kLevelout, E::kStart, c::kAirborne | c::kControlWanted}};
constexpr std::array kLocked{kTumbleFreefall, kFaultFreefall,
                             Transition{P::kFlying, E::kUnlock, 0, c::kOwActive},
                             Transition{P::kFlying, E::kUnlock, c::kAirborne}};
// After the levelout's timeout: a levelout gives control back once its faults have been clear
// for the release hold (to released); a levelout_then_descent does the same (to flying) or,
// with its fault still active after the transition timeout, descends; a descent descends.
constexpr std::array kLevelout{
    kTumbleFreefall,
    kFaultFreefall,
    Transition{P::kReleased, E::kRelease, c::kLeveloutOver | c::kReleaseDue | c::kRunsLevelout},
    Transition{P::kFlying, E::kRelease,
               c::kLeveloutOver | c::kReleaseDue | c::kRunsLeveloutThenDescent},
    Transition{
        P::kDescent, E::kDescend,
        c::kLeveloutOver | c::kRunsLeveloutThenDescent | c::kControlWanted | c::kTransitionOver},
    Transition{P::kDescent, E::kDescend, c::kLeveloutOver,
               c::kRunsLevelout | c::kRunsLeveloutThenDescent}};
constexpr std::array kDescent{kTumbleFreefall, kFaultFreefall,
                              Transition{P::kLanded, E::kLand, c::kDescentOver},
                              Transition{P::kLanded, E::kLand, 0, c::kAirborne}};
constexpr std::array<Transition, 0> kEnded{};

constexpr std::array<std::span<const Transition>, kPhaseNames.size()> kTable{
    kFlying, kLevelout, kDescent, kEnded, kFlying, kEnded, kLocked};  // in Phase's order

static_assert(kPhaseNames.size() == static_cast<std::size_t>(P::kLocked) + 1, "one name per phase");

constexpr std::optional<PhaseStep> next_in_table(P from, std::uint32_t conditions) {
    for (const Transition& t : kTable[static_cast<std::size_t>(from)]) {
        if ((conditions & t.required) == t.required && (conditions & t.excluded) == 0) {
            return PhaseStep{t.to, t.effect};
        }
    }
    return std::nullopt;
}

constexpr bool goes(P from, std::uint32_t conditions, P to) {
    const auto s = next_in_table(from, conditions);
    return s && s->to == to;
}

// Fig. 4.14 read off the table.
static_assert(goes(P::kFlying, c::kTumbled, P::kFreefall));
static_assert(goes(P::kDescent, c::kFreefallWanted | c::kAirborne, P::kFreefall));
static_assert(!next_in_table(P::kLanded, c::kTumbled) && !next_in_table(P::kFreefall, ~0u),
              "landed and freefall end the flight");
static_assert(!next_in_table(P::kFlying, c::kControlWanted), "nothing takes control on the ground");
static_assert(goes(P::kReleased, c::kAirborne | c::kControlWanted, P::kLevelout));
static_assert(goes(P::kFlying, c::kOwActive, P::kLocked));
static_assert(!next_in_table(P::kLevelout, c::kReleaseDue | c::kRunsLevelout),
              "a levelout runs for its whole timeout");
static_assert(goes(P::kLevelout, c::kLeveloutOver | c::kReleaseDue | c::kRunsLevelout,
                   P::kReleased));
static_assert(!next_in_table(P::kLevelout, c::kLeveloutOver | c::kRunsLevelout | c::kControlWanted |
                                               c::kTransitionOver),
              "a levelout alone never descends");
static_assert(!next_in_table(P::kLevelout,
                             c::kLeveloutOver | c::kRunsLeveloutThenDescent | c::kControlWanted),
              "levelout_then_descent waits for the transition timeout");
static_assert(goes(P::kLevelout, c::kLeveloutOver, P::kDescent), "a descent's levelout ends");
static_assert(goes(P::kDescent, c::kAirborne | c::kDescentOver, P::kLanded));

}  // namespace

std::optional<PhaseStep> next(Phase from, std::uint32_t conditions) {
    return next_in_table(from, conditions);
}

}  // namespace cfguard::core
