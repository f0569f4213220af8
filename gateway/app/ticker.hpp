// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <vector>

namespace cfguard::gateway::app {

/// Something a Ticker steps: a connected vehicle.
class Steppable {
public:
    virtual ~Steppable() = default;
    /// One tick's work. False when it is finished (its link is lost): the ticker drops it.
    virtual bool step() = 0;
    /// Called by the ticker once it will not step this again (dropped or stopping).
    virtual void released() = 0;
};

/// When the ticker steps, decided from time passed in, so that its rules are tested without
/// waiting: ticks fall on multiples of the tick on the steady clock (every gateway's vehicles
/// step on the same instants); a late ticker skips the ticks it missed rather than bursting
/// through them; while hurried it steps every `hurry_step`, never past the next tick.
class TickSchedule {
public:
    using time_point = std::chrono::steady_clock::time_point;
    using duration = std::chrono::steady_clock::duration;

    TickSchedule(duration tick, time_point start);
    /// The instant to wait until, at `now`, while hurried until `hurry_until`.
    [[nodiscard]] time_point wait_until(time_point now, time_point hurry_until,
                                        duration hurry_step) const;
    /// Woken at `now` (a tick, a wake, a hurry step): moves the next tick past `now` once it
    /// has come.
    void woke(time_point now);
    [[nodiscard]] time_point next() const { return next_; }

private:
    duration tick_;
    time_point next_;
};

/// One thread that steps every connected vehicle once per tick, on the same instants (multiples
/// of the tick on the steady clock), or at once when woken (an override arrived). With one
/// thread per vehicle waking per packet, 50 vehicles cost some 25 000 context switches a second
/// in the gateway and as many again in its subscribers; stepped together, their samples leave
/// as one burst per tick, which each subscriber takes in a few wake-ups.
///
/// Each vehicle's own thread connects it (blocking, seconds with a lost vehicle, never holding
/// up the others), then hands it over with add() until the ticker releases it. The thread waits
/// on the steady clock (a condition variable's); what it decides is TickSchedule's.
class Ticker {
public:
    explicit Ticker(std::chrono::milliseconds tick);

    /// Steps until `stop`; then releases everything it still holds.
    void run(const std::atomic<bool>& stop);
    /// Hands `s` over; it is stepped from the next tick on until released. False (and `s` is
    /// not taken) once run() has returned.
    bool add(Steppable* s);
    /// Steps everything now (an override for one of them is waiting).
    void wake();
    /// Steps everything every kHurryStep for `window`: a relay's client waits for the reply to
    /// what was just forwarded, which a tick would hold back for up to a tick.
    void hurry(std::chrono::milliseconds window);
    static constexpr std::chrono::microseconds kHurryStep{100};

    [[nodiscard]] std::chrono::milliseconds tick() const { return tick_; }

private:
    std::chrono::milliseconds tick_;
    std::mutex mutex_;
    std::condition_variable cv_;
    std::vector<Steppable*> added_;                        // under mutex_
    bool woken_ = false;                                   // under mutex_
    std::chrono::steady_clock::time_point hurry_until_{};  // under mutex_
    bool stopped_ = false;                                 // under mutex_
};

}  // namespace cfguard::gateway::app
