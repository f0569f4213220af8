// SPDX-License-Identifier: Apache-2.0
#include "ticker.hpp"

#include <algorithm>

namespace cfguard::gateway::app {

namespace {
using Clock = std::chrono::steady_clock;

/// The first multiple of `tick` on the steady clock after `now`.
Clock::time_point next_multiple(Clock::time_point now, std::chrono::milliseconds tick) {
    const auto period = std::chrono::duration_cast<Clock::duration>(tick);
    return Clock::time_point((now.time_since_epoch() / period + 1) * period);
}
}  // namespace

Ticker::Ticker(std::chrono::milliseconds tick)
    : tick_(std::max(tick, std::chrono::milliseconds(1))) {}

bool Ticker::add(Steppable* s) {
    {
        const std::lock_guard lock(mutex_);
        if (stopped_) {
            return false;
        }
        added_.push_back(s);
    }
    cv_.notify_one();
    return true;
}

void Ticker::wake() {
    {
        const std::lock_guard lock(mutex_);
        woken_ = true;
    }
    cv_.notify_one();
}

void Ticker::hurry(std::chrono::milliseconds window) {
    const std::lock_guard lock(mutex_);
    hurry_until_ = std::max(hurry_until_, Clock::now() + window);
}

void Ticker::run(const std::atomic<bool>& stop) {
    std::vector<Steppable*> active;
    auto next = next_multiple(Clock::now(), tick_);
    while (!stop.load()) {
        {
            std::unique_lock lock(mutex_);
            // Bounded so that a stop request (a signal handler's flag) is seen within a tick.
            const auto now = Clock::now();
            const auto until =
                now < hurry_until_ ? std::min<Clock::time_point>(next, now + kHurryStep) : next;
            cv_.wait_until(lock, until, [&] { return woken_ || stop.load(); });
            woken_ = false;
            active.insert(active.end(), added_.begin(), added_.end());
            added_.clear();
        }
        if (stop.load()) {
            break;  // woken to stop: release, do not step once more
        }
        if (const auto now = Clock::now(); now >= next) {
            next = next_multiple(now, tick_);  // late: no burst of catch-up ticks
        }
        for (auto it = active.begin(); it != active.end();) {
            if ((*it)->step()) {
                ++it;
                continue;
            }
            (*it)->released();
            it = active.erase(it);
        }
    }
    {
        const std::lock_guard lock(mutex_);
        stopped_ = true;
        active.insert(active.end(), added_.begin(), added_.end());
        added_.clear();
    }
    for (auto* s : active) {
        s->released();
    }
}

}  // namespace cfguard::gateway::app
