// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cfguard/core/arbiter_phases.hpp"
#include "cfguard/core/plan.hpp"
#include "cfguard/core/vehicle_table.hpp"

namespace cfguard::core {

/// What a vehicle's own arbiter has it doing, as far as its neighbours care.
enum class Falling : std::uint8_t {
    kNo,        // flying its own plan, or an alert, or a levelout that holds
    kDescent,   // a levelout that descends after it, or the descent itself
    kFreefall,  // motors cut (freefall, tumble): it falls where its velocity carries it
};

/// What a decision's action and phase mean to the neighbours: a levelout that will descend is
/// a descent already (its path is where it is); a levelout alone holds, as a neighbour making
/// room does; landed stays a descent until it has settled.
constexpr Falling falling_of(Action action, Phase phase) {
    switch (phase) {
        case Phase::kFreefall:
            return Falling::kFreefall;
        case Phase::kLevelout:
            return action == Action::kLevelout ? Falling::kNo : Falling::kDescent;
        case Phase::kDescent:
        case Phase::kLanded:
            return Falling::kDescent;
        case Phase::kFlying:
        case Phase::kReleased:
        case Phase::kLocked:
            break;
    }
    return Falling::kNo;
}
static_assert(falling_of(Action::kLevelout, Phase::kLevelout) == Falling::kNo,
              "a neighbour that holds is no danger to its neighbours");
static_assert(falling_of(Action::kLeveloutThenDescent, Phase::kLevelout) == Falling::kDescent);
static_assert(falling_of(Action::kDescent, Phase::kLanded) == Falling::kDescent);
static_assert(falling_of(Action::kFreefall, Phase::kFreefall) == Falling::kFreefall);
static_assert(falling_of(Action::kAlert, Phase::kFlying) == Falling::kNo);

struct RoomConfig {
    bool enabled = false;  // off by default: holding vehicles changes what a lab flies
    /// [m] 0.1..10: a flying vehicle whose horizontal distance to a falling vehicle's path is at
    /// most this, and that is not higher than this above it, holds.
    double radius_m = 1.0;
    /// [us] 0..60 s: after the falling vehicle's state first says it no longer flies, its
    /// neighbours hold this much longer (its own time): a cut motor says "not flying" at once,
    /// while the vehicle still falls (from 2 m, 0.64 s).
    std::int64_t settle_us = 1000000;

    bool operator==(const RoomConfig&) const = default;
};

/// A neighbour told to hold for a falling vehicle, or released.
struct RoomChange {
    std::string neighbour;
    std::string falling;
    bool hold;
    double distance_m;  // the neighbour's horizontal distance to the path when it was told

    bool operator==(const RoomChange&) const = default;
};

/// The horizontal path of a falling vehicle, from its position and velocity: it goes down from
/// pos_m, drifting in x and y from pos_m's (x, y) to the segment's end. A descent's levelout
/// brings its velocity to rest linearly within at most 2 s (thesis 4.11), so it drifts at most
/// v * 1 s; a freefall keeps its velocity for the time it takes to fall, sqrt(2 z / g).
struct FallPath {
    std::array<double, 2> from_m;
    std::array<double, 2> to_m;
    double top_m;  // its altitude: it never rises
};
FallPath fall_path(Falling falling, const std::array<double, 3>& pos_m,
                   const std::array<double, 3>& vel_mps);
/// The horizontal distance [m] from (x, y) to the path's segment.
double distance_to_path(const FallPath& path, const std::array<double, 2>& xy_m);

/// Neighbours that make room (docs/fleet.md): while a vehicle falls (a descent or a freefall
/// its own arbiter decided), every other flying vehicle within radius_m of its path holds, and
/// is released when the falling vehicle has settled on the ground (settle_us after its state
/// first says it does not fly) or its arbiter gave it its plan back.
///
///   free --(within radius of a falling vehicle's path, itself not falling)--> held
///   held --(that vehicle settled, or back to its own plan)------------------> free
///
/// A held vehicle stays held even when its distance grows (it holds, so it should not); one
/// held for two falling vehicles gets a change for each. A vehicle that begins to fall itself
/// is released by the others (its own action outranks a hold). Times are each vehicle's own
/// and only ever compared with that vehicle's. Not thread safe.
class RoomMaker {
public:
    explicit RoomMaker(const RoomConfig& config) : config_(config) {}

    /// A vehicle's latest state at its time t_us, and what its arbiter has it doing now.
    void update(std::string_view vehicle, std::int64_t t_us, const std::array<double, 3>& pos_m,
                const std::array<double, 3>& vel_mps, bool flying, Falling falling,
                std::vector<RoomChange>& out);

    /// Whether `neighbour` holds for any falling vehicle now.
    [[nodiscard]] bool holding(std::string_view neighbour) const;
    [[nodiscard]] const RoomConfig& config() const { return config_; }

private:
    struct Track {
        explicit Track(std::string id) : vehicle(std::move(id)) {}
        std::string vehicle;
        std::array<double, 3> pos_m{};
        std::array<double, 3> vel_mps{};
        bool flying = false;
        Falling falling = Falling::kNo;
        std::int64_t grounded_us = -1;  // when a falling vehicle's state first said not flying
        std::vector<std::string> held;  // the neighbours holding for it
    };
    void hold_near(Track& f, std::vector<RoomChange>& out);
    /// Holds `n` if it is within the radius of falling `f`'s path.
    void hold_if_near(Track& f, const FallPath& path, const Track& n, std::vector<RoomChange>& out);
    void release_all(Track& f, std::vector<RoomChange>& out);
    void release(Track& f, std::string_view neighbour, std::vector<RoomChange>& out);

    RoomConfig config_;
    VehicleTable<Track> tracks_;  // in the order first seen: so are the neighbours told
};

}  // namespace cfguard::core
