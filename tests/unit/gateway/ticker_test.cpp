// SPDX-License-Identifier: Apache-2.0
// The gateway's ticker: what it steps, when it lets go, and that an override wakes it.
#include "ticker.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

namespace cfguard::gateway::app {
namespace {

using namespace std::chrono_literals;

/// Counts its steps; fails the step numbered `fail_at` (1-based; 0: never).
class Fake : public Steppable {
public:
    explicit Fake(int fail_at = 0) : fail_at_(fail_at) {}
    bool step() override {
        const std::lock_guard lock(mutex_);
        ++steps_;
        cv_.notify_all();
        return fail_at_ == 0 || steps_ < fail_at_;
    }
    void released() override {
        const std::lock_guard lock(mutex_);
        ++releases_;
        cv_.notify_all();
    }
    /// Waits (at most 10 s, far beyond any tick here) for `n` steps; true when they came.
    bool wait_steps(int n) {
        std::unique_lock lock(mutex_);
        return cv_.wait_for(lock, 10s, [&] { return steps_ >= n; });
    }
    bool wait_released() {
        std::unique_lock lock(mutex_);
        return cv_.wait_for(lock, 10s, [&] { return releases_ > 0; });
    }
    int steps() {
        const std::lock_guard lock(mutex_);
        return steps_;
    }
    int releases() {
        const std::lock_guard lock(mutex_);
        return releases_;
    }

private:
    int fail_at_;
    std::mutex mutex_;
    std::condition_variable cv_;
    int steps_ = 0;
    int releases_ = 0;
};

/// A ticker running on its own thread, stopped and joined at the end of the scope.
struct Running {
    explicit Running(std::chrono::milliseconds tick)
        : ticker(tick), thread([this] { ticker.run(stop); }) {}
    ~Running() { finish(); }
    void finish() {
        stop.store(true);
        ticker.wake();
        if (thread.joinable()) {
            thread.join();
        }
    }
    Ticker ticker;
    std::atomic<bool> stop{false};
    std::thread thread;
};

TEST(Ticker, StepsEveryAddedVehicleTickAfterTick) {
    Fake a;  // before the ticker: it releases them when it stops
    Fake b;
    Running r(2ms);
    ASSERT_TRUE(r.ticker.add(&a));
    ASSERT_TRUE(r.ticker.add(&b));
    EXPECT_TRUE(a.wait_steps(5));
    EXPECT_TRUE(b.wait_steps(5));
    EXPECT_EQ(a.releases(), 0);
    r.finish();
    EXPECT_EQ(a.releases(), 1);  // let go once when the ticker stops
    EXPECT_EQ(b.releases(), 1);
}

TEST(Ticker, ReleasesAVehicleWhoseStepFailsAndStepsItNoMore) {
    Fake lost(3);  // its link is lost at the third step
    Fake other;
    Running r(1ms);
    ASSERT_TRUE(r.ticker.add(&lost));
    ASSERT_TRUE(r.ticker.add(&other));
    ASSERT_TRUE(lost.wait_released());
    const int other_then = other.steps();
    EXPECT_TRUE(other.wait_steps(other_then + 5));  // the others go on
    EXPECT_EQ(lost.steps(), 3);
    EXPECT_EQ(lost.releases(), 1);
    EXPECT_EQ(other.releases(), 0);
}

TEST(Ticker, WakeStepsAtOnceWithoutWaitingForTheTick) {
    Fake a;
    Running r(std::chrono::hours(1));  // no tick falls within the test in practice
    ASSERT_TRUE(r.ticker.add(&a));
    r.ticker.wake();  // an override arrived
    EXPECT_TRUE(a.wait_steps(1));
}

TEST(Ticker, ReleasesOnStopWhatWasAddedButNeverStepped) {
    Fake a;
    Running r(std::chrono::hours(1));
    ASSERT_TRUE(r.ticker.add(&a));
    r.finish();
    EXPECT_EQ(a.steps(), 0);
    EXPECT_EQ(a.releases(), 1);
}

TEST(Ticker, RefusesAVehicleOnceStopped) {
    Fake late;
    Running r(1ms);
    r.finish();
    EXPECT_FALSE(r.ticker.add(&late));  // its thread must not wait for a release
    EXPECT_EQ(late.releases(), 0);
}

// TickSchedule, on instants given in ms since the steady clock's epoch.
TickSchedule::time_point at_ms(std::int64_t ms) {
    return TickSchedule::time_point(std::chrono::milliseconds(ms));
}
constexpr auto kNotHurried = TickSchedule::time_point{};

TEST(TickSchedule, TicksFallOnMultiplesOfTheTickWhenEverItStarted) {
    const TickSchedule started_mid_tick(20ms, at_ms(1007));
    EXPECT_EQ(started_mid_tick.next(), at_ms(1020));
    const TickSchedule started_on_a_tick(20ms, at_ms(1020));
    EXPECT_EQ(started_on_a_tick.next(), at_ms(1040)) << "the first tick is after the start";
}

TEST(TickSchedule, WaitsForTheNextTickAndMovesOnOnceItCame) {
    TickSchedule s(20ms, at_ms(1007));
    EXPECT_EQ(s.wait_until(at_ms(1008), kNotHurried, 100us), at_ms(1020));
    s.woke(at_ms(1012));  // woken early (an override): the tick still comes at 1020
    EXPECT_EQ(s.next(), at_ms(1020));
    s.woke(at_ms(1020));
    EXPECT_EQ(s.next(), at_ms(1040));
}

TEST(TickSchedule, ALateTickerSkipsTheTicksItMissed) {
    TickSchedule s(20ms, at_ms(1007));
    s.woke(at_ms(1093));  // held up for four ticks: 1020, 1040, 1060 and 1080 are gone
    EXPECT_EQ(s.next(), at_ms(1100));
    EXPECT_EQ(s.wait_until(at_ms(1093), kNotHurried, 100us), at_ms(1100));
}

TEST(TickSchedule, HurriedItStepsEveryHurryStepButNeverPastTheTick) {
    const TickSchedule s(20ms, at_ms(1007));
    const auto hurry_until = at_ms(1015);
    EXPECT_EQ(s.wait_until(at_ms(1010), hurry_until, 100us), at_ms(1010) + 100us);
    EXPECT_EQ(s.wait_until(at_ms(1014) + 950us, hurry_until, 100us), at_ms(1015) + 50us);
    EXPECT_EQ(s.wait_until(at_ms(1016), hurry_until, 100us), at_ms(1020)) << "hurry is over";
    const auto hurried_across_the_tick = at_ms(1030);
    EXPECT_EQ(s.wait_until(at_ms(1019) + 950us, hurried_across_the_tick, 100us), at_ms(1020));
}

}  // namespace
}  // namespace cfguard::gateway::app
