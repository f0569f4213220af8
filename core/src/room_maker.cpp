// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/room_maker.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "cfguard/core/crazyflie_model.hpp"

namespace cfguard::core {

namespace {

/// [s] How long a descent drifts at its velocity at most: the levelout's velocity falls
/// linearly to rest within its timeout, at most 2 s (thesis 4.11), so half of that.
constexpr double kDescentDriftS = 1.0;

}  // namespace

FallPath fall_path(Falling falling, const std::array<double, 3>& pos_m,
                   const std::array<double, 3>& vel_mps) {
    const double z = std::max(pos_m[2], 0.0);
    const double drift_s =
        falling == Falling::kFreefall ? std::sqrt(2.0 * z / kGravityMps2) : kDescentDriftS;
    return {{pos_m[0], pos_m[1]},
            {pos_m[0] + vel_mps[0] * drift_s, pos_m[1] + vel_mps[1] * drift_s},
            pos_m[2]};
}

double distance_to_path(const FallPath& path, const std::array<double, 2>& xy_m) {
    const double dx = path.to_m[0] - path.from_m[0];
    const double dy = path.to_m[1] - path.from_m[1];
    const double px = xy_m[0] - path.from_m[0];
    const double py = xy_m[1] - path.from_m[1];
    const double len2 = dx * dx + dy * dy;
    const double k = len2 > 0.0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
    return std::hypot(px - k * dx, py - k * dy);
}

bool RoomMaker::holding(std::string_view neighbour) const {
    bool held = false;
    tracks_.for_each([&](const Track& t) {
        held = held || std::find(t.held.begin(), t.held.end(), neighbour) != t.held.end();
    });
    return held;
}

void RoomMaker::release(Track& f, std::string_view neighbour, std::vector<RoomChange>& out) {
    const auto it = std::find(f.held.begin(), f.held.end(), neighbour);
    if (it != f.held.end()) {
        out.push_back({*it, f.vehicle, false, 0.0});
        f.held.erase(it);
    }
}

void RoomMaker::release_all(Track& f, std::vector<RoomChange>& out) {
    while (!f.held.empty()) {
        release(f, std::string(f.held.front()), out);
    }
}

void RoomMaker::hold_if_near(Track& f, const FallPath& path, const Track& n,
                             std::vector<RoomChange>& out) {
    if (&n == &f || !n.flying || n.falling != Falling::kNo ||
        std::find(f.held.begin(), f.held.end(), n.vehicle) != f.held.end() ||
        n.pos_m[2] > path.top_m + config_.radius_m) {
        return;
    }
    const double d = distance_to_path(path, {n.pos_m[0], n.pos_m[1]});
    if (d <= config_.radius_m) {
        f.held.push_back(n.vehicle);
        out.push_back({n.vehicle, f.vehicle, true, d});
    }
}

void RoomMaker::hold_near(Track& f, std::vector<RoomChange>& out) {
    const FallPath path = fall_path(f.falling, f.pos_m, f.vel_mps);
    tracks_.for_each([&](const Track& n) { hold_if_near(f, path, n, out); });
}

void RoomMaker::update(std::string_view vehicle, std::int64_t t_us,
                       const std::array<double, 3>& pos_m, const std::array<double, 3>& vel_mps,
                       bool flying, Falling falling, std::vector<RoomChange>& out) {
    if (!config_.enabled) {
        return;
    }
    Track& v = tracks_.get(vehicle);
    const bool was_falling = v.falling != Falling::kNo;
    v.pos_m = pos_m;
    v.vel_mps = vel_mps;
    v.flying = flying;
    v.falling = falling;
    if (falling != Falling::kNo) {
        // It falls: it holds for nobody.
        tracks_.for_each([&](Track& f) {
            if (&f != &v) {
                release(f, v.vehicle, out);
            }
        });
        if (!flying && v.grounded_us < 0) {
            v.grounded_us = t_us;
        }
        if (v.grounded_us >= 0 && t_us - v.grounded_us >= config_.settle_us) {
            release_all(v, out);  // on the ground and settled; its phase stays "landed"
        } else if (v.grounded_us < 0) {
            hold_near(v, out);
        }
        return;
    }
    if (was_falling) {
        release_all(v, out);  // given its own plan back
    }
    v.grounded_us = -1;
    // It may have flown into a falling vehicle's path: only it moved.
    tracks_.for_each([&](Track& f) {
        if (f.falling != Falling::kNo && f.grounded_us < 0) {
            hold_if_near(f, fall_path(f.falling, f.pos_m, f.vel_mps), v, out);
        }
    });
}

}  // namespace cfguard::core
