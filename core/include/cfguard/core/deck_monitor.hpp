// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "cfguard/core/run_test.hpp"

namespace cfguard::core {

struct DeckConfig {
    bool enabled = true;

    bool operator==(const DeckConfig&) const = default;
};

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
