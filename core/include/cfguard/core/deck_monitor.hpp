// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "cfguard/core/run_test.hpp"
#include "cfguard/core/user_rules.hpp"

namespace cfguard::core {

struct DeckConfig {
    bool enabled = true;
    /// [s] 0.1..60: a deck's own log variable unchanged this long means the deck is gone
    /// (kDeckLiveness). A ranger reads every 25 ms to 1 mm with mm of noise: still for a
    /// second is no reading at all.
    double stuck_timeout_s = 1.0;

    bool operator==(const DeckConfig&) const = default;
};

/// Stock firmware reads the one-wire memories at boot only (the nRF51's BLE build answers a
/// memory read from its boot-time copy, docs/protocol.md), so a deck lost in flight is seen by
/// what it stops doing: a deck driver's log variable that stops changing. By the deck's name
/// as the deck.bc* params and the one-wire memories name it.
struct DeckLiveness {
    std::string_view deck;
    std::string_view variable;  // group.name in the log TOC
};
inline constexpr std::array<DeckLiveness, 4> kDeckLiveness{{
    // The down ranger's task blocks waiting for a reading once its I2C device is gone
    // (zranger2.c): range.zrange keeps its last value.
    {"bcFlow", "range.zrange"},
    {"bcFlow2", "range.zrange"},
    {"bcZRanger", "range.zrange"},
    {"bcZRanger2", "range.zrange"},
}};

/// The watchdog rules of kDeckLiveness, one per variable, named by the variable.
std::vector<UserRule> deck_liveness_rules(const DeckConfig& c);

/// One-wire deck monitor of thesis 4.4: the first count reported after boot is the reference;
/// the fault is active while a later count differs from it. Not thread safe.
class DeckMonitor {
public:
    /// count >= 0, the number of one-wire decks seen now.
    FaultChange on_count(int count) {
        if (boot_count_ < 0) {
            boot_count_ = count;
            return FaultChange::kNone;
        }
        const bool mismatch = count != boot_count_;
        if (mismatch == active_) {
            return FaultChange::kNone;
        }
        active_ = mismatch;
        return mismatch ? FaultChange::kActivated : FaultChange::kCleared;
    }
    void reset() {
        boot_count_ = -1;
        active_ = false;
    }
    [[nodiscard]] bool active() const { return active_; }
    /// The reference count, -1 before the first report.
    [[nodiscard]] int boot_count() const { return boot_count_; }

private:
    int boot_count_ = -1;
    bool active_ = false;
};

}  // namespace cfguard::core
