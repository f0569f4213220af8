// SPDX-License-Identifier: Apache-2.0
#include "ticker.hpp"

#include <algorithm>

namespace cfguard::gateway::app {

namespace {
using Clock = std::chrono::steady_clock;

/// The first multiple of `tick` on the steady clock after `now`.
Clock::time_point next_multiple(Clock::time_point now, Clock::duration tick) {
    return Clock::time_point((now.time_since_epoch() / tick + 1) * tick);
}
}  // namespace

TickSchedule::TickSchedule(duration tick, time_point start)
    : tick_(tick), next_(next_multiple(start, tick)) {}

TickSchedule::time_point TickSchedule::wait_until(time_point now, time_point hurry_until,
                                                  duration hurry_step) const {
    return now < hurry_until ? std::min(next_, now + hurry_step) : next_;
}

void TickSchedule::woke(time_point now) {
    if (now >= next_) {
        next_ = next_multiple(now, tick_);  // late: no burst of catch-up ticks
    }
}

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
    TickSchedule schedule(tick_, Clock::now());
    while (!stop.load()) {
        {
            std::unique_lock lock(mutex_);
            // Bounded so that a stop request (a signal handler's flag) is seen within a tick.
            const auto until = schedule.wait_until(Clock::now(), hurry_until_, kHurryStep);
            cv_.wait_until(lock, until, [&] { return woken_ || stop.load(); });
            woken_ = false;
            active.insert(active.end(), added_.begin(), added_.end());
            added_.clear();
        }
        if (stop.load()) {
            break;  // woken to stop: release, do not step once more
        }
        schedule.woke(Clock::now());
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
