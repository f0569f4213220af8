// SPDX-License-Identifier: Apache-2.0
// Real Crazyflie flights through cfguard: import, the host-side EKF, the detectors. The data
// (public, not shipped: see docs/real-flights.md) is read from $CFGUARD_REAL_FLIGHTS or
// ../shared/data/real-flights beside the source tree; without it these tests skip and say so,
// unless CFGUARD_REQUIRE_REAL_FLIGHTS=1 (CI) makes that a failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <sstream>
#include <tuple>

#include "cfguard/core/detector_engine.hpp"
#include "cfguard/core/fleet_correlator.hpp"
#include "cfguard/core/host_residual.hpp"
#include "detect_command.hpp"
#include "estimate_command.hpp"
#include "geometry_yaml.hpp"
#include "import_command.hpp"
#include "truth_command.hpp"

namespace cfguard::svc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path data_dir() {
    if (const char* env = std::getenv("CFGUARD_REAL_FLIGHTS"); env != nullptr && *env != 0) {
        return env;
    }
    return fs::path(CFGUARD_SOURCE_DIR) / ".." / "shared" / "data" / "real-flights";
}

#define REQUIRE_DATA(relative)                                                                   \
    do {                                                                                         \
        if (!fs::exists(data_dir() / (relative))) {                                              \
            const char* req = std::getenv("CFGUARD_REQUIRE_REAL_FLIGHTS");                       \
            if (req != nullptr && std::string(req) == "1") {                                     \
                FAIL() << "real flight data missing: " << (data_dir() / (relative));             \
            }                                                                                    \
            GTEST_SKIP() << "needs the real flight logs (" << (data_dir() / (relative))          \
                         << "; set CFGUARD_REAL_FLIGHTS to their folder, docs/real-flights.md)"; \
        }                                                                                        \
    } while (false)

struct Flight {
    std::string log;       // relative to data_dir()
    std::string geometry;  // relative to data_dir()
};
const Flight kLog19{"fw-kalman-core/log19", "fw-kalman-core/geometry.yaml"};
const Flight kLog30{"fw-kalman-core/log30", "fw-kalman-core/geometry.yaml"};
const Flight kFlight01{"positioning-dataset/lh2_kalman_flight/log01",
                       "positioning-dataset/lh2_kalman_flight/system-config.yaml"};
const Flight kJitter00{"positioning-dataset/lh2_kalman_jitter/log00",
                       "positioning-dataset/lh2_kalman_jitter/system-config.yaml"};

std::vector<std::uint8_t> bytes_of(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// `cfguard import usdlog FILE [--sensors-only]`.
std::string imported(const Flight& f, bool sensors_only, ImportSummary* summary = nullptr) {
    const auto data = bytes_of(data_dir() / f.log);
    core::UsdLogError e;
    auto log = core::UsdLog::open(data, e);
    EXPECT_TRUE(log) << e.what;
    std::ostringstream out;
    const auto s = write_usd_log(*log, "cf", sensors_only, out);
    if (summary != nullptr) {
        *summary = s;
    }
    return out.str();
}

/// `cfguard estimate --geometry ... [--drop ...] [--sweep-noise ...] [--drag-observer]` on the
/// imported sensors.
std::string estimated(const Flight& f, const std::vector<TimeWindow>& drop = {},
                      const std::optional<SweepNoise>& noise = std::nullopt, bool drag = false,
                      core::HostEstimatorConfig::Motion motion = {},
                      EstimateCounts* counts = nullptr) {
    const auto g = load_geometry((data_dir() / f.geometry).string());
    EXPECT_TRUE(std::holds_alternative<core::HostEstimator::Stations>(g));
    EstimateSetup setup;
    setup.config.motion = motion;
    setup.stations = std::get<core::HostEstimator::Stations>(g);
    setup.drop = drop;
    setup.noise = noise;
    if (drag) {
        setup.drag = core::DragObserverConfig{};
    }
    std::istringstream in(imported(f, true));
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    const auto c = estimate_stream(setup, in, out, err, summary);
    if (counts != nullptr) {
        *counts = c;
    }
    return out.str();
}

/// `cfguard detect` with the built-in defaults: every event.
std::vector<json> detected(const std::string& telemetry) {
    core::DetectorEngine engine(core::default_config().detect);
    std::istringstream in(telemetry);
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    detect_stream(engine, in, out, OutputFormat::kJsonl, err, summary);
    std::vector<json> events;
    std::istringstream lines(out.str());
    std::string line;
    while (std::getline(lines, line)) {
        events.push_back(json::parse(line));
    }
    return events;
}

/// The fault starts of `cfguard detect` with the built-in defaults.
std::vector<json> fault_starts(const std::string& telemetry) {
    std::vector<json> starts;
    for (const auto& j : detected(telemetry)) {
        if (j.value("event", "") == "fault" && j.value("active", false)) {
            starts.push_back(j);
        }
    }
    return starts;
}

std::vector<json> of_kind(const std::vector<json>& events, const std::string& kind) {
    std::vector<json> out;
    std::copy_if(events.begin(), events.end(), std::back_inserter(out),
                 [&](const json& j) { return j.value("kind", "") == kind; });
    return out;
}

/// The drag observer's corrected velocity against the uncorrected one, over a test's drops:
/// the mean of each's error and how often the corrected was closer.
struct VelocityScore {
    double uncorrected = 0.0;  // [m/s] summed
    double corrected = 0.0;
    int closer = 0;
    int n = 0;
    void add(double u, double c) {
        uncorrected += u;
        corrected += c;
        closer += c < u ? 1 : 0;
        ++n;
    }
    [[nodiscard]] double uncorrected_mean() const { return uncorrected / n; }
    [[nodiscard]] double corrected_mean() const { return corrected / n; }
};

TEST(RealFlights, ImportCountsEveryEventOfEveryLogAndTheCrcHolds) {
    REQUIRE_DATA(kJitter00.log);
    // Counts from an independent decoding of the files (a Python struct reading of the
    // format, reference §12).
    const std::map<std::string, std::map<std::string, int>> want{
        {kLog19.log,
         {{"estGyroscope", 60565},
          {"estAcceleration", 60565},
          {"estSweepAngle", 18808},
          {"estYawError", 2350}}},
        {kLog30.log,
         {{"estGyroscope", 68256},
          {"estAcceleration", 68256},
          {"estSweepAngle", 16175},
          {"estYawError", 2022}}},
        {kFlight01.log,
         {{"lhUartFrame", 49917},
          {"lhAngle", 30675},
          {"fixedFrequency", 6504},
          {"activeMarkerModeChanged", 2}}},
        {kJitter00.log,
         {{"lhUartFrame", 11909},
          {"lhAngle", 10588},
          {"fixedFrequency", 1488},
          {"activeMarkerModeChanged", 2}}},
    };
    for (const auto& [log, counts] : want) {
        ImportSummary s;
        std::map<std::string, int> got;
        std::istringstream lines(imported({log, ""}, false, &s));
        std::string line;
        while (std::getline(lines, line)) {
            ++got[json::parse(line)["type"].get<std::string>()];
        }
        EXPECT_TRUE(s.crc_ok) << log;
        EXPECT_FALSE(s.damage) << log;
        for (const auto& [event, n] : counts) {
            EXPECT_EQ(got[event], n) << log << " " << event;
        }
        // One imu line per accelerometer sample; one sweep line per angle.
        const int acc = counts.count("estAcceleration") ? counts.at("estAcceleration")
                                                        : counts.at("fixedFrequency");
        const int angles =
            counts.count("estSweepAngle") ? counts.at("estSweepAngle") : counts.at("lhAngle");
        EXPECT_EQ(got["imu"], acc) << log;
        EXPECT_EQ(got["sweep"], angles) << log;
    }
}

TEST(RealFlights, EstimateReproducesItselfByteForByte) {
    REQUIRE_DATA(kLog30.log);
    const std::string a = estimated(kLog30);
    EXPECT_GT(a.size(), 1000000u);
    EXPECT_EQ(a, estimated(kLog30));
}

TEST(RealFlights, TheHostEkfFollowsTheVehiclesOwnEstimate) {
    // log01 logs the on-board estimate (stateEstimate.x/y/z at 100 Hz) beside the sensors the
    // on-board EKF took: the same filter on the ground must land on the same positions.
    REQUIRE_DATA(kFlight01.log);
    std::map<std::int64_t, std::array<double, 3>> ours;
    std::istringstream e(estimated(kFlight01));
    std::string line;
    while (std::getline(e, line)) {
        const auto j = json::parse(line);
        if (j["type"] == "state") {
            ours[j["t_us"].get<std::int64_t>()] = j["pos"].get<std::array<double, 3>>();
        }
    }
    std::vector<double> diff;
    std::istringstream full(imported(kFlight01, false));
    std::int64_t first = -1;
    while (std::getline(full, line)) {
        const auto j = json::parse(line);
        if (j["type"] != "fixedFrequency") {
            continue;
        }
        const std::int64_t t = j["t_us"];
        first = first < 0 ? t : first;
        const auto it = ours.lower_bound(t);
        if (t - first < 5000000 || it == ours.end()) {
            continue;  // both filters converge in the first seconds, from different starts
        }
        const double dx = it->second[0] - j["stateEstimate.x"].get<double>();
        const double dy = it->second[1] - j["stateEstimate.y"].get<double>();
        const double dz = it->second[2] - j["stateEstimate.z"].get<double>();
        diff.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    ASSERT_GT(diff.size(), 5000u);
    std::sort(diff.begin(), diff.end());
    // Measured: 6.8 mm median, 31 mm at the 99th percentile (docs/real-flights.md).
    EXPECT_LT(diff[diff.size() / 2], 0.010);
    EXPECT_LT(diff[diff.size() * 99 / 100], 0.050);
}

TEST(RealFlights, TheRealTotalOutagesOfLog30AreReportedAfterOnePointOneSeconds) {
    // The data's own total outages (no sweep from any station while the IMU goes on), log
    // time: 1.48 s from 41.17, 1.01 s from 59.44, 1.11 s from 60.55, 1.10 s from 69.79 and
    // 2.65 s from 79.61 (docs/real-flights.md). Those over 1.1 s are outage faults 1.1 s
    // after the last sweep, give or take one 50 ms evaluation period; 1.01 s is not.
    REQUIRE_DATA(kLog30.log);
    std::vector<double> sweep_starts;
    for (const auto& j : of_kind(fault_starts(estimated(kLog30)), "scalar_freq")) {
        if (j["channel"] == "sweep") {
            sweep_starts.push_back(j["t_us"].get<double>() / 1e6);
        }
    }
    ASSERT_EQ(sweep_starts.size(), 3u);
    EXPECT_NEAR(sweep_starts[0], 41.17 + 1.1, 0.06);
    EXPECT_NEAR(sweep_starts[1], 60.55 + 1.1, 0.06);
    EXPECT_NEAR(sweep_starts[2], 79.61 + 1.1, 0.06);
}

/// A flight's evidence of common causes (station_lost, station_noise) as (vehicle time [us],
/// kind, station, active), and the span it flew.
struct StationEvidence {
    std::vector<std::tuple<std::int64_t, core::FaultKind, std::string, bool>> changes;
    std::int64_t first_flying_us = 0;
    std::int64_t last_flying_us = 0;
    [[nodiscard]] std::size_t count(core::FaultKind kind) const {
        return static_cast<std::size_t>(std::count_if(
            changes.begin(), changes.end(), [&](const auto& c) { return std::get<1>(c) == kind; }));
    }
};

StationEvidence station_evidence(const Flight& f,
                                 const std::optional<SweepNoise>& noise = std::nullopt) {
    const std::string telemetry = estimated(f, {}, noise);
    StationEvidence l;
    std::istringstream states(telemetry);
    std::string line;
    while (std::getline(states, line)) {
        if (line.find(R"("type":"state")") != std::string::npos &&
            line.find(R"("flying":true)") != std::string::npos) {
            const std::int64_t t = json::parse(line)["t_us"];
            l.first_flying_us = l.first_flying_us == 0 ? t : l.first_flying_us;
            l.last_flying_us = t;
        }
    }
    for (const auto& j : detected(telemetry)) {
        const auto kind = core::fault_kind(j.value("kind", ""));
        if (kind == core::FaultKind::kStationLost || kind == core::FaultKind::kStationNoise) {
            l.changes.emplace_back(j["t_us"].get<std::int64_t>(), *kind, j["channel"], j["active"]);
        }
    }
    return l;
}

/// The vehicle time [us] of flight b at which flight a, taking off `shift_us` before it, is at
/// its own vehicle time `t_a_us`.
std::int64_t offset_of(const StationEvidence& a, const StationEvidence& b, std::int64_t shift_us) {
    return a.first_flying_us + shift_us - b.first_flying_us;
}

/// Two real flights of one lab flown together: the second's times moved so that it takes off
/// `shift_us` after the first, both fed to one correlator as they come; the causes raised while
/// both flew (at least 20 s of it, else none: nullopt).
std::optional<std::vector<core::FleetChange>> common_causes(const StationEvidence& a,
                                                            const StationEvidence& b,
                                                            std::int64_t shift_us,
                                                            const core::FleetConfig& config) {
    const std::int64_t offset = offset_of(a, b, shift_us);
    const std::int64_t from = std::max(a.first_flying_us, b.first_flying_us + offset);
    const std::int64_t to = std::min(a.last_flying_us, b.last_flying_us + offset);
    if (to - from < 20000000) {
        return std::nullopt;
    }
    std::vector<std::tuple<std::int64_t, std::string, core::FaultKind, std::string, bool>> merged;
    for (const auto& [t, kind, station, active] : a.changes) {
        merged.emplace_back(t, "a", kind, station, active);
    }
    for (const auto& [t, kind, station, active] : b.changes) {
        merged.emplace_back(t + offset, "b", kind, station, active);
    }
    std::sort(merged.begin(), merged.end());
    core::FleetCorrelator fleet(config);
    std::vector<core::FleetChange> changes;
    for (const auto& [t, vehicle, kind, station, active] : merged) {
        fleet.advance_to(t, changes);
        fleet.on_fault(t, vehicle, kind, station, active, changes);
    }
    fleet.advance_to(to, changes);
    std::vector<core::FleetChange> raised;
    std::copy_if(changes.begin(), changes.end(), std::back_inserter(raised),
                 [&](const auto& c) { return c.active && c.t_us >= from && c.t_us <= to; });
    return raised;
}

// A 4-station lab's real flights lose single stations often, for 0.2 to 16 s (a body, the
// room): log19 14 times in 51 s, log30 7 times in 61 s. Flown together, realigned every 0.5 s
// of take-off between -40 and +40 s, coincident losses of one station by both are common: an
// analysis of the same events outside this code found 572 causes in 710 alignments without a
// hold, and none with losses held 3 s. The shipped rule must raise none; without its hold it
// raises dozens, so the data does exercise it. Neither flight has a station's updates noisy.
TEST(RealFlights, TwoRealFlightsFlownTogetherRaiseNoCommonCauseWithTheDefaults) {
    REQUIRE_DATA(kLog30.log);
    const StationEvidence a = station_evidence(kLog19);
    const StationEvidence b = station_evidence(kLog30);
    ASSERT_GE(a.count(core::FaultKind::kStationLost), 20u);
    ASSERT_GE(b.count(core::FaultKind::kStationLost), 10u);
    EXPECT_EQ(a.count(core::FaultKind::kStationNoise), 0u);
    EXPECT_EQ(b.count(core::FaultKind::kStationNoise), 0u);
    core::FleetConfig no_hold = core::default_config().fleet;
    no_hold.hold_us = 0;
    int alignments = 0;
    int raised = 0;
    int raised_without_hold = 0;
    for (std::int64_t shift = -40000000; shift <= 40000000; shift += 500000) {
        const auto causes = common_causes(a, b, shift, core::default_config().fleet);
        if (!causes) {
            continue;
        }
        ++alignments;
        raised += static_cast<int>(causes->size());
        raised_without_hold += static_cast<int>(common_causes(a, b, shift, no_hold)->size());
    }
    EXPECT_GE(alignments, 100);
    EXPECT_EQ(raised, 0) << "false station_down with the shipped hold";
    EXPECT_GE(raised_without_hold, 50) << "the flights no longer exercise the hold";
    std::cout << alignments << " alignments: " << raised << " common causes with the defaults, "
              << raised_without_hold << " without the hold\n";
}

TEST(RealFlights, NoOutageFaultWhereTheFlightHadPositions) {
    REQUIRE_DATA(kJitter00.log);
    for (const auto& f : {kLog19, kFlight01, kJitter00}) {
        EXPECT_TRUE(of_kind(fault_starts(estimated(f)), "scalar_freq").empty()) << f.log;
    }
}

TEST(RealFlights, ATwoSecondDropIsAnOutageFaultOnePointOneSecondsIn) {
    REQUIRE_DATA(kLog19.log);
    // Instants in flight (log time, s); at 80 s log19 is already 0.5 s into a natural gap.
    const std::vector<std::pair<Flight, double>> drops{
        {kLog19, 45.0},    {kLog19, 60.0},    {kLog19, 80.0}, {kFlight01, 25.0},
        {kFlight01, 40.0}, {kFlight01, 55.0}, {kLog30, 50.0}, {kLog30, 66.0}};
    for (const auto& [f, at] : drops) {
        const auto start = static_cast<std::int64_t>(at * 1e6);
        // Silence starts at the last sweep before the window (a natural gap may precede it).
        std::int64_t last_sweep = 0;
        std::istringstream sensors(imported(f, true));
        std::string line;
        while (std::getline(sensors, line)) {
            const auto j = json::parse(line);
            if (j["type"] == "sweep" && j["t_us"].get<std::int64_t>() < start) {
                last_sweep = j["t_us"];
            }
        }
        const auto outages =
            of_kind(fault_starts(estimated(f, {{start, start + 2000000}})), "scalar_freq");
        const auto it = std::find_if(outages.begin(), outages.end(), [&](const json& j) {
            return j["channel"] == "sweep" && j["t_us"].get<std::int64_t>() >= start;
        });
        ASSERT_NE(it, outages.end()) << f.log << " at " << at;
        EXPECT_NEAR(static_cast<double>((*it)["t_us"].get<std::int64_t>() - last_sweep) / 1e6, 1.1,
                    0.05)
            << f.log << " at " << at;
    }
}

TEST(RealFlights, EightSigmaRSweepNoiseIsARunTestFaultWithinOneSecond) {
    REQUIRE_DATA(kLog30.log);
    for (const auto& [f, at] : {std::pair{kLog30, 50.0}, std::pair{kFlight01, 40.0}}) {
        const auto from = static_cast<std::int64_t>(at * 1e6);
        const auto faults =
            of_kind(fault_starts(estimated(f, {}, SweepNoise{8.0, from, 1})), "run_test");
        const auto it = std::find_if(faults.begin(), faults.end(), [&](const json& j) {
            return j["channel"] == "sweep" && j["t_us"].get<std::int64_t>() >= from;
        });
        ASSERT_NE(it, faults.end()) << f.log;
        EXPECT_LT((*it)["t_us"].get<double>() / 1e6 - at, 1.0) << f.log;
    }
}

/// Per state time: the world x-y velocity, and the observer's corrected one where it had one.
struct Velocities {
    std::map<std::int64_t, std::array<double, 2>> vel;
    std::map<std::int64_t, std::array<double, 2>> corrected;
};
Velocities velocities_of(const std::string& telemetry) {
    Velocities v;
    std::istringstream in(telemetry);
    std::string line;
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        if (j["type"] != "state") {
            continue;
        }
        const std::int64_t t = j["t_us"];
        v.vel[t] = {j["vel"][0].get<double>(), j["vel"][1].get<double>()};
        if (j.contains("vel_corrected")) {
            v.corrected[t] = j["vel_corrected"].get<std::array<double, 2>>();
        }
    }
    return v;
}

TEST(RealFlights, TheDragObserverKeepsTheVelocityCloserThanDeadReckoningInADrop) {
    // docs/arbiter.md's claim on real vehicles: fitted while positions flow, the accelerometer's
    // rotor drag tells the velocity when they stop. The reference is the same flight's estimate
    // with every position (a few cm/s off at most while 250-480 angles/s flow); 3 s drops at
    // instants in flight, compared 2 s in. log19 is left out: its fit is not trusted before
    // ~75 s (docs/real-flights.md).
    REQUIRE_DATA(kLog30.log);
    const std::vector<std::pair<Flight, std::vector<double>>> drops{
        {kLog30, {35.0, 45.0, 50.0, 55.0, 66.0, 75.0}},
        {kFlight01, {25.0, 32.0, 40.0, 48.0, 55.0}}};
    VelocityScore score;
    for (const auto& [f, instants] : drops) {
        const Velocities ref = velocities_of(estimated(f, {}, std::nullopt, true));
        for (const double at : instants) {
            const auto start = static_cast<std::int64_t>(at * 1e6);
            const Velocities d =
                velocities_of(estimated(f, {{start, start + 3000000}}, std::nullopt, true));
            const auto it = d.vel.lower_bound(start + 2000000);
            ASSERT_NE(it, d.vel.end());
            const auto c = d.corrected.find(it->first);
            ASSERT_NE(c, d.corrected.end()) << f.log << " at " << at << ": no trusted fit";
            const auto& r = ref.vel.at(it->first);
            const double uncorrected = std::hypot(it->second[0] - r[0], it->second[1] - r[1]);
            const double corrected = std::hypot(c->second[0] - r[0], c->second[1] - r[1]);
            score.add(uncorrected, corrected);
        }
    }
    // Measured: 0.49 m/s uncorrected, 0.18 m/s corrected on average; closer in 9 of 11.
    EXPECT_LT(score.corrected_mean(), 0.6 * score.uncorrected_mean());
    EXPECT_GE(score.closer, 8);
}

TEST(RealFlights, NoRunTestFalseAlarmOnAnyNominalFlightWithTheDefaults) {
    // log19 as the carried vehicle it was; flight01's fast stretch is why the sweep drift is 4
    // (docs/real-flights.md): with 2 it had one. The sweep channel run one station at a time
    // (station_noise) has none either.
    REQUIRE_DATA(kJitter00.log);
    for (const auto& f : {kLog30, kJitter00, kLog19, kFlight01}) {
        const auto starts = fault_starts(estimated(f));
        EXPECT_EQ(of_kind(starts, "run_test").size(), 0u) << f.log;
        EXPECT_EQ(of_kind(starts, "station_noise").size(), 0u) << f.log;
    }
}

// One of log30's four stations made noisy (8 sigma_R on its sweeps alone from 50 s: a
// reflection, a station knocked out of alignment): the first station_noise after it names that
// station, within a second.
TEST(RealFlights, EightSigmaRNoiseOnOneStationIsStationNoiseOnThatStationWithinOneSecond) {
    REQUIRE_DATA(kLog30.log);
    const std::int64_t from = 50000000;
    for (int station = 0; station < 4; ++station) {
        SweepNoise noise{8.0, from, 1, station};
        const auto starts = of_kind(fault_starts(estimated(kLog30, {}, noise)), "station_noise");
        const auto it = std::find_if(starts.begin(), starts.end(), [&](const json& j) {
            return j["t_us"].get<std::int64_t>() >= from;
        });
        ASSERT_NE(it, starts.end()) << "station " << station;
        EXPECT_EQ((*it)["channel"], "bs" + std::to_string(station));
        const double delay = ((*it)["t_us"].get<double>() - static_cast<double>(from)) / 1e6;
        EXPECT_LT(delay, 1.0) << "station " << station;
        std::cout << "bs" << station << ": station_noise " << delay << " s after the noise\n";
    }
}

// log19 and log30 flown together, at five alignments of their take-offs, with the same station
// turning noisy for both at once 10 s into their common flight: the correlator with the shipped
// defaults raises station_degraded on that station within 2 s, covering both, and no other
// cause. With the 3 s hold of station_down it took up to 34 s: the run test's noise comes and
// goes as its CUSUM-RLS adapts, and the two vehicles' rarely overlap for 3 s.
TEST(RealFlights, OneStationNoisyForTwoRealFlightsAtOnceIsStationDegradedOnIt) {
    REQUIRE_DATA(kLog30.log);
    const StationEvidence a0 = station_evidence(kLog19);
    const StationEvidence b0 = station_evidence(kLog30);
    const int station = 1;
    int raised = 0;
    for (const std::int64_t shift : {-10000000, -5000000, 0, 5000000, 10000000}) {
        const std::int64_t offset = offset_of(a0, b0, shift);
        const std::int64_t at =
            std::max(a0.first_flying_us, b0.first_flying_us + offset) + 10000000;  // a's time
        const StationEvidence a = station_evidence(kLog19, SweepNoise{8.0, at, 1, station});
        const StationEvidence b =
            station_evidence(kLog30, SweepNoise{8.0, at - offset, 2, station});
        const auto causes = common_causes(a, b, shift, core::default_config().fleet);
        ASSERT_TRUE(causes) << shift;
        std::vector<std::string> seen;
        for (const auto& c : *causes) {
            seen.push_back(std::string(core::to_string(c.kind)) + " " + c.subject + " at +" +
                           std::to_string(static_cast<double>(c.t_us - at) / 1e6) + " s");
        }
        const auto degraded = std::find_if(causes->begin(), causes->end(), [](const auto& c) {
            return c.kind == core::FaultKind::kStationDegraded;
        });
        for (const auto& c : *causes) {
            EXPECT_TRUE(c.kind == core::FaultKind::kStationDegraded && c.subject == "bs1")
                << "shift " << shift << ": " << testing::PrintToString(seen);
        }
        if (degraded != causes->end()) {
            ++raised;
            EXPECT_EQ(degraded->covered.size(), 2u);
            EXPECT_GE(degraded->t_us, at) << "raised before the noise";
            // Each vehicle names the station within a second; then the 1 s noise hold.
            EXPECT_LT(degraded->t_us - at, 2000000) << "shift " << shift;
        }
        std::cout << "shift " << static_cast<double>(shift) / 1e6
                  << " s: " << testing::PrintToString(seen) << "\n";
    }
    EXPECT_EQ(raised, 5);
}

/// A mocap track and its clock fitted to the flight's own sweeps (`cfguard truth`).
struct Aligned {
    core::MocapTrack track{{}};
    core::ClockFit fit;
};
std::vector<core::SweepObservation> sweeps_of(const Flight& f) {
    std::vector<core::SweepObservation> sweeps;
    std::istringstream in(imported(f, true));
    std::string line;
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        if (j["type"] == "sweep") {
            sweeps.push_back({j["t_us"], j["basestation"], j["sensor"], j["sweep"], j["angle"]});
        }
    }
    return sweeps;
}
core::HostEstimator::Stations stations_of(const Flight& f) {
    auto g = load_geometry((data_dir() / f.geometry).string());
    EXPECT_TRUE(std::holds_alternative<core::HostEstimator::Stations>(g));
    return std::get<core::HostEstimator::Stations>(g);
}
std::string text_of(const fs::path& p) {
    std::ifstream file(p, std::ios::binary);
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
}
Aligned aligned(const Flight& f, const std::string& mocap) {
    std::string unit;
    auto poses = parse_mocap_csv(text_of(data_dir() / mocap), mocap, unit);
    EXPECT_TRUE(std::holds_alternative<std::vector<core::MocapPose>>(poses));
    Aligned a{core::MocapTrack(std::move(std::get<std::vector<core::MocapPose>>(poses))), {}};
    const auto fit =
        core::fit_mocap_clock(sweeps_of(f), stations_of(f), a.track, core::ClockFitConfig{});
    EXPECT_TRUE(fit);
    if (fit) {
        a.fit = *fit;
    }
    return a;
}

/// A positions-only mocap in its own frame (.npy): clock and frame fitted from the sweeps
/// (`cfguard truth`), the track then taken into the Lighthouse frame.
std::variant<Aligned, std::string> aligned_own_frame(const Flight& f, const std::string& mocap,
                                                     core::FrameFit* frame_fit = nullptr) {
    std::string unit;
    auto poses = parse_mocap_npy(text_of(data_dir() / mocap), mocap, unit);
    if (const auto* e = std::get_if<std::string>(&poses)) {
        return *e;
    }
    const core::MocapTrack own(std::move(std::get<std::vector<core::MocapPose>>(poses)));
    const auto result = core::fit_mocap_frame(sweeps_of(f), stations_of(f), own, {});
    if (const auto* e = std::get_if<std::string>(&result)) {
        return *e;
    }
    const auto& fit = std::get<core::FrameFit>(result);
    if (frame_fit != nullptr) {
        *frame_fit = fit;
    }
    std::vector<core::MocapPose> lighthouse;
    for (const auto& p : own.poses()) {
        lighthouse.push_back({p.t_s, fit.frame.apply(p.pos_m), Eigen::Quaterniond::Identity()});
    }
    Aligned a{core::MocapTrack(std::move(lighthouse)), {}};
    a.fit.map = fit.map;
    a.fit.residuals = fit.residuals;
    a.fit.median_abs_residual_rad = fit.median_abs_residual_rad;
    a.fit.p90_abs_residual_rad = fit.p90_abs_residual_rad;
    return a;
}

/// |estimated position - mocap position| [m] at every state the track covers, sorted.
std::vector<double> errors_against(const Aligned& truth, const std::string& telemetry) {
    std::vector<double> err;
    std::istringstream in(telemetry);
    std::string line;
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        if (j["type"] != "state") {
            continue;
        }
        const double t = j["t_us"].get<double>() * 1e-6;
        if (const auto p = truth.track.at(truth.fit.map.to_mocap(t))) {
            const auto pos = j["pos"].get<std::array<double, 3>>();
            err.push_back((Eigen::Vector3d(pos[0], pos[1], pos[2]) - p->pos_m).norm());
        }
    }
    std::sort(err.begin(), err.end());
    return err;
}
double quantile_of(const std::vector<double>& sorted, double q) {
    return sorted.empty()
               ? 0.0
               : sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
}

TEST(RealFlights, TheMocapClockIsFittedFromTheSweepsAndExplainsThemToAMilliradian) {
    // Both fw-kalman-core flights were taken by the same mocap clock: the same rate error on
    // both (+1.15 % and +1.17 % measured), and their angles predicted from the mocap poses to
    // about the LH2 noise and calibration remainder (0.9 and 1.2 mrad median measured).
    REQUIRE_DATA(kLog30.log);
    const Aligned a19 = aligned(kLog19, "fw-kalman-core/pose_data11.csv");
    const Aligned a30 = aligned(kLog30, "fw-kalman-core/pose_data30.csv");
    for (const auto* a : {&a19, &a30}) {
        EXPECT_NEAR(a->fit.map.rate, 1.0116, 0.001);
        EXPECT_LT(a->fit.median_abs_residual_rad, 0.0015);
        EXPECT_LT(a->fit.p90_abs_residual_rad, 0.005);
    }
    EXPECT_NEAR(a19.fit.map.rate, a30.fit.map.rate, 0.0005);
    EXPECT_GT(a19.fit.residuals, 17000u);  // of 18808 sweeps
    EXPECT_GT(a30.fit.residuals, 15000u);  // of 16175
}

TEST(RealFlights,
     ThePositioningDataSetsMocapFrameIsFittedFromTheAnglesAndTheVehiclesOwnEstimateFollowsIt) {
    // flight01's mocap is in a frame of its own, positions only. Clock and frame are fitted from
    // the angles alone (1.12 mrad median measured, rate +1.08 % as the other mocap's); the
    // vehicle's own estimate, which the fit never saw, then follows the track to 14 mm at the
    // median (31 mm p90), and the host EKF to 16 mm (31 mm).
    REQUIRE_DATA(kFlight01.log);
    core::FrameFit frame;
    const auto result =
        aligned_own_frame(kFlight01, "positioning-dataset/lh2_kalman_flight/mocap01.npy", &frame);
    ASSERT_TRUE(std::holds_alternative<Aligned>(result)) << std::get<std::string>(result);
    const auto& a = std::get<Aligned>(result);
    EXPECT_LT(a.fit.median_abs_residual_rad, 0.0015);
    EXPECT_LT(a.fit.p90_abs_residual_rad, 0.005);
    EXPECT_NEAR(a.fit.map.rate, 1.0116, 0.002);
    EXPECT_GT(frame.fixes, 1000u);
    EXPECT_GT(a.fit.residuals, 6000u);  // of 7668 centre sweeps

    // The vehicle's own estimate, after both filters' first 5 s.
    std::vector<double> onboard;
    std::istringstream in(imported(kFlight01, false));
    std::string line;
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        const double t = j["t_us"].get<double>() * 1e-6;
        if (j["type"] != "fixedFrequency" || t < 16.0) {
            continue;
        }
        if (const auto p = a.track.at(a.fit.map.to_mocap(t))) {
            const Eigen::Vector3d est(j["stateEstimate.x"], j["stateEstimate.y"],
                                      j["stateEstimate.z"]);
            onboard.push_back((est - p->pos_m).norm());
        }
    }
    std::sort(onboard.begin(), onboard.end());
    ASSERT_GT(onboard.size(), 4000u);
    EXPECT_LT(quantile_of(onboard, 0.5), 0.025);
    EXPECT_LT(quantile_of(onboard, 0.9), 0.050);
    const auto host = errors_against(a, estimated(kFlight01));
    EXPECT_LT(quantile_of(host, 0.5), 0.025);
    EXPECT_LT(quantile_of(host, 0.9), 0.050);

    // jitter00 stood still: no frame can be told from it.
    const auto still =
        aligned_own_frame(kJitter00, "positioning-dataset/lh2_kalman_jitter/mocap00.npy");
    ASSERT_TRUE(std::holds_alternative<std::string>(still));
    EXPECT_NE(std::get<std::string>(still).find("stays free"), std::string::npos);
}

TEST(RealFlights, TheHostEkfFollowsTheMotionCaptureAndLog19IsModelledCarried) {
    // log19's vehicle was carried: 1-3 m/s^2 of lateral specific force at walking speeds, which
    // rotor drag cannot give. Told it flies (thrust only), the EKF dead-reckons that force
    // wrong through every sweep gap; told what the accelerometer says, it follows the mocap.
    REQUIRE_DATA(kLog19.log);
    using Motion = core::HostEstimatorConfig::Motion;
    const Aligned a19 = aligned(kLog19, "fw-kalman-core/pose_data11.csv");
    EstimateCounts counts;
    const auto auto19 =
        errors_against(a19, estimated(kLog19, {}, std::nullopt, false, Motion::kAuto, &counts));
    const auto flying19 =
        errors_against(a19, estimated(kLog19, {}, std::nullopt, false, Motion::kFlying));
    ASSERT_GT(auto19.size(), 4000u);
    ASSERT_EQ(counts.motion.size(), 1u);
    EXPECT_GT(counts.motion[0].carried, counts.motion[0].predictions / 2);
    // Measured: auto 12 mm median, 23 mm p90; flying 26 mm and 173 mm.
    EXPECT_LT(quantile_of(auto19, 0.5), 0.020);
    EXPECT_LT(quantile_of(auto19, 0.9), 0.040);
    EXPECT_GT(quantile_of(flying19, 0.9), 3.0 * quantile_of(auto19, 0.9));

    // The flights that fly are modelled flying throughout.
    for (const auto& f : {kLog30, kFlight01, kJitter00}) {
        EstimateCounts c;
        estimated(f, {}, std::nullopt, false, Motion::kAuto, &c);
        ASSERT_EQ(c.motion.size(), 1u);
        EXPECT_EQ(c.motion[0].carried, 0u) << f.log;
    }
    // log30 follows its mocap to 18 mm median; its p90 (156 mm measured) lies in its 7 s of real
    // outages, dead-reckoned on thrust alone. The whole accelerometer holds the rotor drag that
    // thrust alone leaves out and dead-reckons closer (56 mm measured; docs/real-flights.md).
    const Aligned a30 = aligned(kLog30, "fw-kalman-core/pose_data30.csv");
    const auto flying30 = errors_against(a30, estimated(kLog30));
    const auto carried30 =
        errors_against(a30, estimated(kLog30, {}, std::nullopt, false, Motion::kCarried));
    ASSERT_GT(flying30.size(), 4000u);
    EXPECT_LT(quantile_of(flying30, 0.5), 0.025);
    EXPECT_LT(quantile_of(flying30, 0.9), 0.200);
    EXPECT_LT(quantile_of(carried30, 0.9), 0.6 * quantile_of(flying30, 0.9));
}

TEST(RealFlights, TheDragObserverIsCloserToTheMocapVelocityThanDeadReckoningInADrop) {
    // The issue's own measure of docs/arbiter.md's claim: against the mocap's velocity (in
    // vehicle time: the track's rate times the clock's), 2 s into 3 s drops of log30.
    REQUIRE_DATA(kLog30.log);
    const Aligned truth = aligned(kLog30, "fw-kalman-core/pose_data30.csv");
    VelocityScore score;
    for (const double at : {35.0, 45.0, 50.0, 55.0, 66.0, 75.0}) {
        const auto start = static_cast<std::int64_t>(at * 1e6);
        const Velocities d =
            velocities_of(estimated(kLog30, {{start, start + 3000000}}, std::nullopt, true));
        const auto it = d.vel.lower_bound(start + 2000000);
        ASSERT_NE(it, d.vel.end());
        const auto c = d.corrected.find(it->first);
        ASSERT_NE(c, d.corrected.end()) << "at " << at << ": no trusted fit";
        const auto m =
            truth.track.velocity(truth.fit.map.to_mocap(static_cast<double>(it->first) * 1e-6));
        ASSERT_TRUE(m) << "at " << at << ": no mocap";
        const Eigen::Vector2d v = m->head<2>() * truth.fit.map.rate;
        const double uncorrected = std::hypot(it->second[0] - v.x(), it->second[1] - v.y());
        const double corrected = std::hypot(c->second[0] - v.x(), c->second[1] - v.y());
        score.add(uncorrected, corrected);
    }
    // Measured: 0.69 m/s uncorrected, 0.25 m/s corrected on average; closer in 6 of 6.
    EXPECT_LT(score.corrected_mean(), 0.6 * score.uncorrected_mean());
    EXPECT_GE(score.closer, 5);
}

// What a stock vehicle's host residual sees: flight01 logs the on-board estimate (100 Hz) and
// the raw angles; each photodiode-0 angle predicted from the estimate before it, moved on by
// the time between them at the estimate's own velocity (the positions' difference), level
// and facing +x (the log has no attitude; the photodiode is 1.7 cm from the centre).
TEST(RealFlights, AStockVehiclesLoggedAnglesArePredictedFromItsLoggedEstimateToAFewMrad) {
    REQUIRE_DATA(kFlight01.log);
    const auto g = load_geometry((data_dir() / kFlight01.geometry).string());
    ASSERT_TRUE(std::holds_alternative<core::HostEstimator::Stations>(g));
    const auto& stations = std::get<core::HostEstimator::Stations>(g);
    std::istringstream in(imported(kFlight01, false));
    std::string line;
    std::optional<std::pair<std::int64_t, Eigen::Vector3d>> state;
    std::optional<std::pair<std::int64_t, Eigen::Vector3d>> previous;
    std::vector<double> error_mrad;
    const Eigen::Vector3d sensor0(core::kDeckSensorsXY[0][0], core::kDeckSensorsXY[0][1], 0.0);
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        const std::string type = j["type"];
        const std::int64_t t = j["t_us"];
        if (type == "fixedFrequency") {
            previous = state;
            state = {t, Eigen::Vector3d(j["stateEstimate.x"].get<double>(),
                                        j["stateEstimate.y"].get<double>(),
                                        j["stateEstimate.z"].get<double>())};
            continue;
        }
        if (type != "lhAngle" || j["sensor"] != 0 || !state || !previous ||
            state->second.z() < 0.3) {
            continue;
        }
        const int bs = j["basestation"];
        ASSERT_LT(static_cast<std::size_t>(bs), stations.size());
        core::LoggedEstimate e;
        e.pos_m = state->second;
        e.vel_mps =
            (state->second - previous->second) / (1e-6 * double(state->first - previous->first));
        const core::AngleAge age{-1e-6 * double(t - state->first), 0.0};
        const auto i =
            core::host_sweep_innovation(*stations[static_cast<std::size_t>(bs)], e, sensor0,
                                        j["sweep"].get<int>(), j["angle"].get<double>(), age);
        if (i) {
            error_mrad.push_back(std::abs(i->innovation) * 1e3);
        }
    }
    ASSERT_GT(error_mrad.size(), 3000u);
    std::sort(error_mrad.begin(), error_mrad.end());
    const auto at = [&](double q) {
        return error_mrad[static_cast<std::size_t>(q * static_cast<double>(error_mrad.size() - 1))];
    };
    std::cout << error_mrad.size() << " angles in flight: |residual| median " << at(0.5) << ", p90 "
              << at(0.9) << ", p99 " << at(0.99) << " mrad\n";
    // Measured: median 0.41, p90 1.18, p99 4.4 mrad (4520 angles).
    EXPECT_LT(at(0.5), 1.0);
    EXPECT_LT(at(0.9), 3.0);
}

// The stock path on a real flight: flight01 as the gateway would see it from a stock vehicle,
// the latest photodiode-0 angles and the estimate at the log's 100 Hz (no position variance in
// this log: sigma_R and the age's share only), through the host residual into detect's lines.
// With `noise` (k, from [s of vehicle time]), k sigma_R of white noise is added to every angle
// the deck measured from then on, before it is logged.
struct StockPath {
    std::string telemetry;
    std::vector<double> nis;
};
StockPath stock_host_path(std::optional<std::pair<double, double>> noise = std::nullopt) {
    StockPath out;
    const auto g = load_geometry((data_dir() / kFlight01.geometry).string());
    EXPECT_TRUE(std::holds_alternative<core::HostEstimator::Stations>(g));
    const auto& stations = std::get<core::HostEstimator::Stations>(g);
    EXPECT_GE(stations.size(), 2u);
    core::HostResidualStream host({*stations[0], *stations[1]});
    std::istringstream in(imported(kFlight01, false));
    std::array<double, core::kLoggedAngles> latest{};
    std::optional<std::pair<std::int64_t, Eigen::Vector3d>> previous;
    std::vector<core::HostSweepUpdate> updates;
    std::ostringstream telemetry;
    std::mt19937_64 rng(7);
    std::normal_distribution<double> unit(0.0, 1.0);
    std::string line;
    while (std::getline(in, line)) {
        const auto j = json::parse(line);
        const std::string type = j["type"];
        const std::int64_t t = j["t_us"];
        if (type == "lhAngle" && j["sensor"] == 0 && j["basestation"].get<int>() < 2) {
            double angle = j["angle"].get<double>();
            if (noise && static_cast<double>(t) * 1e-6 >= noise->second) {
                angle += noise->first * core::kLh2SweepStdRad * unit(rng);
            }
            latest[static_cast<std::size_t>(2 * j["basestation"].get<int>() +
                                            j["sweep"].get<int>())] = angle;
        }
        if (type != "fixedFrequency") {
            continue;
        }
        core::LoggedEstimate e;
        e.pos_m = {j["stateEstimate.x"].get<double>(), j["stateEstimate.y"].get<double>(),
                   j["stateEstimate.z"].get<double>()};
        if (previous) {
            e.vel_mps = (e.pos_m - previous->second) / (1e-6 * double(t - previous->first));
        }
        previous = {t, e.pos_m};
        telemetry << json{{"t_us", t},
                          {"vehicle", "cf"},
                          {"type", "state"},
                          {"vel", {e.vel_mps.x(), e.vel_mps.y(), e.vel_mps.z()}},
                          {"pos", {e.pos_m.x(), e.pos_m.y(), e.pos_m.z()}},
                          {"flying", e.pos_m.z() > 0.1}}
                         .dump()
                  << "\n";
        updates.clear();
        host.on_sample(t, latest, e, updates);
        for (const auto& u : updates) {
            out.nis.push_back(u.residual.innovation * u.residual.innovation / u.residual.variance);
            telemetry << json{{"t_us", t},
                              {"vehicle", "cf"},
                              {"type", "update"},
                              {"channel", "sweep"},
                              {"innovation", u.residual.innovation},
                              {"variance", u.residual.variance},
                              {"predicted", true}}
                             .dump()
                      << "\n";
        }
    }
    out.telemetry = telemetry.str();
    return out;
}

TEST(RealFlights, TheStockHostResidualOnFlight01HasNoRunTestFault) {
    REQUIRE_DATA(kFlight01.log);
    auto path = stock_host_path();
    auto& nis = path.nis;
    // Two stations' two sweeps, each fresh about every other 10 ms sample over ~60 s.
    ASSERT_GT(nis.size(), 5000u);
    std::sort(nis.begin(), nis.end());
    const double mean = std::accumulate(nis.begin(), nis.end(), 0.0) / double(nis.size());
    const double above =
        double(nis.end() - std::upper_bound(nis.begin(), nis.end(), 6.63)) / double(nis.size());
    std::cout << nis.size() << " host updates: NIS mean " << mean << ", p99 "
              << nis[static_cast<std::size_t>(0.99 * double(nis.size() - 1))] << ", "
              << 100.0 * above << " % above 6.63\n";
    EXPECT_EQ(of_kind(fault_starts(path.telemetry), "run_test").size(), 0u);
}

TEST(RealFlights, EightSigmaRNoiseOnAStockVehiclesLoggedAnglesIsARunTestFaultWithinOneSecond) {
    REQUIRE_DATA(kFlight01.log);
    for (const double k : {4.0, 6.0, 8.0}) {
        for (const double from : {25.0, 40.0, 55.0}) {
            const auto runs =
                of_kind(fault_starts(stock_host_path({{k, from}}).telemetry), "run_test");
            const double delay = runs.empty() ? -1.0 : runs[0]["t_us"].get<double>() * 1e-6 - from;
            std::cout << k << " sigma_R from " << from << " s: "
                      << (runs.empty() ? std::string("not detected") : std::to_string(delay) + " s")
                      << "\n";
            if (k == 8.0) {
                ASSERT_FALSE(runs.empty()) << "8 sigma_R from " << from << " s";
                EXPECT_GE(delay, 0.0);
                EXPECT_LT(delay, 1.0) << "8 sigma_R from " << from << " s";
            }
        }
    }
}

}  // namespace
}  // namespace cfguard::svc
