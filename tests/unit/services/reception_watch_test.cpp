// SPDX-License-Identifier: Apache-2.0
// A detector that heartbeats but hears nothing of a vehicle whose telemetry flows.
#include "reception_watch.hpp"

#include <gtest/gtest.h>

namespace cfguard::svc {
namespace {

using namespace std::chrono_literals;
using Clock = ReceptionWatch::Clock;
const Clock::time_point t0{std::chrono::seconds(500)};

// 1 s of a lab: states at 100 Hz to the arbiter, the residual's heartbeats every 100 ms with
// what it received (10 per beat while it hears, 0 after `deaf_from`).
std::vector<ReceptionWatch::Change> run(ReceptionWatch& w, Clock::time_point from,
                                        Clock::time_point to,
                                        std::optional<Clock::time_point> deaf_from) {
    std::vector<ReceptionWatch::Change> changes;
    for (auto t = from; t < to; t += 10ms) {
        w.telemetry("cf1", t);
        if ((t - t0) % 100ms == 0ms) {
            const std::uint32_t n = deaf_from && t >= *deaf_from ? 0 : 10;
            for (auto& c : w.heartbeat("residual", {{"cf1", n}}, t)) {
                changes.push_back(c);
            }
        }
        for (auto& c : w.check(t)) {
            changes.push_back(c);
        }
    }
    return changes;
}

TEST(ReceptionWatch, ADetectorThatHearsIsNeverDeaf) {
    ReceptionWatch w;
    EXPECT_TRUE(run(w, t0, t0 + 60s, std::nullopt).empty());
}

TEST(ReceptionWatch, ADeafDetectorIsReportedWithinASecondAndItsReturnToo) {
    ReceptionWatch w;
    auto c = run(w, t0, t0 + 2s, t0 + 1s);  // its last sample counted in the beat at 0.9 s
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0].service, "residual");
    EXPECT_EQ(c[0].vehicle, "cf1");
    EXPECT_TRUE(c[0].deaf);
    c = run(w, t0 + 2s, t0 + 3s, std::nullopt);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_FALSE(c[0].deaf);
}

TEST(ReceptionWatch, DeafnessIsFoundAtTheWindowNotBefore) {
    ReceptionWatch w;
    // Heard up to the beat at 1.0 s: deaf once 0.7 s have passed without one, at 1.71 s.
    for (auto t = t0; t <= t0 + 1s; t += 100ms) {
        w.telemetry("cf1", t);
        w.heartbeat("residual", {{"cf1", 10}}, t);
    }
    w.telemetry("cf1", t0 + 1700ms);
    EXPECT_TRUE(w.check(t0 + 1700ms).empty());
    w.telemetry("cf1", t0 + 1710ms);
    EXPECT_EQ(w.check(t0 + 1710ms).size(), 1u);
}

TEST(ReceptionWatch, AVehicleWhoseTelemetryStoppedIsNotTheDetectorsFault) {
    ReceptionWatch w;
    for (auto t = t0; t <= t0 + 1s; t += 100ms) {
        w.telemetry("cf1", t);
        w.heartbeat("residual", {{"cf1", 10}}, t);
    }
    // The gateway went silent: nobody hears cf1, the arbiter neither.
    for (auto t = t0 + 1100ms; t <= t0 + 5s; t += 100ms) {
        w.heartbeat("residual", {{"cf1", 0}}, t);
        EXPECT_TRUE(w.check(t).empty());
    }
}

TEST(ReceptionWatch, AForgottenServiceIsJudgedAfresh) {
    ReceptionWatch w;
    ASSERT_EQ(run(w, t0, t0 + 2s, t0 + 1s).size(), 1u);
    w.forget("residual");
    EXPECT_TRUE(w.check(t0 + 2s).empty());
}

}  // namespace
}  // namespace cfguard::svc
