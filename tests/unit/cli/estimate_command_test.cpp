// SPDX-License-Identifier: Apache-2.0
#include "estimate_command.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "geometry_yaml.hpp"

namespace cfguard::svc {
namespace {

/// Two stations as the official client saves them: station 1 ideal (no calibs entry).
const char* kGeometry = R"(calibs:
  0:
    sweeps:
    - {curve: 0.05, gibmag: -0.0039, gibphase: 2.09, ogeemag: -0.05, ogeephase: 0.43, phase: 0.0, tilt: -0.047}
    - {curve: 0.12, gibmag: -0.0038, gibphase: 2.10, ogeemag: -0.03, ogeephase: 0.63, phase: -0.0053, tilt: 0.048}
    uid: 3900185618
geos:
  0:
    origin: [-2.0, -2.0, 2.6]
    rotation:
    - [1.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 0.0, 1.0]
  1:
    origin: [2.0, -2.0, 2.6]
    rotation:
    - [0.0, -1.0, 0.0]
    - [1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0]
systemType: 2
type: lighthouse_system_configuration
version: '1'
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
    text.replace(text.find(from), from.size(), to);
    return text;
}

std::string error_of(const std::string& text) {
    const auto r = parse_geometry(text, "lab.yaml");
    return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "";
}

TEST(Geometry, ReadsOriginRotationRowsAndCalibrationPerStation) {
    const auto r = parse_geometry(kGeometry, "lab.yaml");
    ASSERT_TRUE(std::holds_alternative<core::HostEstimator::Stations>(r)) << error_of(kGeometry);
    const auto& s = std::get<core::HostEstimator::Stations>(r);
    ASSERT_TRUE(s[0] && s[1]);
    EXPECT_FALSE(s[2]);
    EXPECT_EQ(s[0]->pos_m, Eigen::Vector3d(-2.0, -2.0, 2.6));
    EXPECT_EQ(s[1]->rot(0, 1), -1.0);  // rows as written
    EXPECT_EQ(s[1]->rot(1, 0), 1.0);
    EXPECT_EQ(s[0]->calib[1].phase, -0.0053);
    EXPECT_EQ(s[0]->calib[0].tilt, -0.047);
    EXPECT_EQ(s[0]->calib[1].gibphase, 2.10);
    EXPECT_EQ(s[1]->calib[0].gibmag, 0.0);  // no calibs: ideal
}

TEST(Geometry, ErrorsNameTheFileTheKeyAndTheReason) {
    EXPECT_EQ(
        error_of(replaced(kGeometry, "    - [0.0, 0.0, 1.0]\n  1:", "    - [0.0, 0.0, 2.0]\n  1:")),
        "geometry error: lab.yaml: geos/0/rotation: not a rotation matrix (|R R' - I| = "
        "3.000000)");
    EXPECT_EQ(error_of(replaced(kGeometry, "origin: [-2.0, -2.0, 2.6]", "origin: [-2.0, 2.6]")),
              "geometry error: lab.yaml: geos/0/origin: expected 3 numbers [m]");
    EXPECT_EQ(error_of(replaced(kGeometry, "origin: [-2.0, -2.0, 2.6]", "origin: [-2.0, x, 2.6]")),
              "geometry error: lab.yaml: geos/0/origin/1: expected a finite number, not 'x'");
    EXPECT_EQ(
        error_of(replaced(kGeometry, "systemType: 2", "systemType: 1")),
        "geometry error: lab.yaml: systemType: only Lighthouse V2 (systemType 2) is modelled");
    EXPECT_EQ(error_of(replaced(kGeometry, "  1:\n    origin", "  16:\n    origin")),
              "geometry error: lab.yaml: geos/16: base station id must be 0 to 15");
    EXPECT_EQ(error_of(replaced(kGeometry, "calibs:\n  0:", "calibs:\n  7:")),
              "geometry error: lab.yaml: calibs/7: calibration of a station that has no geometry");
    EXPECT_EQ(error_of(replaced(kGeometry, "tilt: -0.047}", "tilt: -0.047, }\n    - {}")),
              "geometry error: lab.yaml: calibs/0/sweeps: expected 2 sweeps");
    EXPECT_EQ(error_of("geos: {}\n"),
              "geometry error: lab.yaml: geos: expected the base stations' geometry by id");
    EXPECT_NE(error_of("geos: [unclosed\n").find("geometry error: lab.yaml: "), std::string::npos);
}

TEST(EstimateOptions, MotionIsOneOfThreeWordsOrRefused) {
    using Motion = core::HostEstimatorConfig::Motion;
    std::string e;
    EXPECT_EQ(parse_motion("auto", e), Motion::kAuto);
    EXPECT_EQ(parse_motion("flying", e), Motion::kFlying);
    EXPECT_EQ(parse_motion("carried", e), Motion::kCarried);
    EXPECT_FALSE(parse_motion("Flying", e));
    EXPECT_EQ(e, "--motion 'Flying': expected auto, flying or carried");
}

TEST(EstimateOptions, WindowsAndNoiseAreParsedOrRefusedWithTheOption) {
    std::string e;
    const auto w = parse_window("41.2:43.5", e);
    ASSERT_TRUE(w);
    EXPECT_EQ(w->start_us, 41200000);
    EXPECT_EQ(w->end_us, 43500000);
    EXPECT_FALSE(parse_window("43:41", e));
    EXPECT_NE(e.find("--drop '43:41'"), std::string::npos);
    EXPECT_FALSE(parse_window("41", e));
    EXPECT_FALSE(parse_window("a:b", e));
    const auto n = parse_noise("8:50.5", 7, e);
    ASSERT_TRUE(n);
    EXPECT_EQ(n->k, 8.0);
    EXPECT_EQ(n->from_us, 50500000);
    EXPECT_EQ(n->seed, 7u);
    EXPECT_FALSE(parse_noise("-1:3", 7, e));
    EXPECT_NE(e.find("--sweep-noise"), std::string::npos);
}

/// Sensor lines of a vehicle resting under the geometry's stations: IMU at 1 kHz, and every
/// 10 ms the 8 angles of one station, the two in turn, as the model gives them.
std::string resting_sensors(const core::HostEstimator::Stations& s, double seconds) {
    std::ostringstream out;
    const Eigen::Vector3d pos(0.5, 0.5, 0.0);
    for (std::int64_t t = 0; t < static_cast<std::int64_t>(seconds * 1e6); t += 1000) {
        out << R"({"type":"imu","t_us":)" << t
            << R"(,"vehicle":"cf1","acc":[0,0,9.81],"gyro":[0,0,0]})"
            << "\n";
        if (t % 10000 == 0) {
            const int bs = static_cast<int>(t / 10000) % 2;
            for (int sensor = 0; sensor < 4; ++sensor) {
                const auto& xy = core::kDeckSensorsXY[static_cast<std::size_t>(sensor)];
                for (int sweep = 0; sweep < 2; ++sweep) {
                    const double a =
                        core::sweep_angle(*s[static_cast<std::size_t>(bs)],
                                          pos + Eigen::Vector3d(xy[0], xy[1], 0), sweep)
                            ->angle;
                    out << R"({"type":"sweep","t_us":)" << t << R"(,"vehicle":"cf1","basestation":)"
                        << bs << ","
                        << R"("sensor":)" << sensor << R"(,"sweep":)" << sweep << R"(,"angle":)"
                        << nlohmann::json(a).dump() << "}\n";
                }
            }
        }
    }
    return out.str();
}

/// `cfguard estimate` in memory: the counts and the lines written.
struct Estimated {
    EstimateCounts counts;
    std::string out;
};
Estimated estimate(const EstimateSetup& setup, const std::string& sensors) {
    std::istringstream in(sensors);
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    Estimated e{estimate_stream(setup, in, out, err, summary), {}};
    e.out = out.str();
    return e;
}

TEST(EstimateStream, DropWindowsRemoveTheSweepsInsideAndNoiseStartsWhereAsked) {
    const auto s = std::get<core::HostEstimator::Stations>(parse_geometry(kGeometry, "lab.yaml"));
    EstimateSetup setup;
    setup.stations = s;
    setup.drop = {{1000000, 1500000}};
    setup.noise = SweepNoise{8.0, 2000000, 3};
    const auto [c, text] = estimate(setup, resting_sensors(s, 3.0));
    EXPECT_EQ(c.sweeps, 300u * 8u);
    EXPECT_EQ(c.dropped, 50u * 8u);  // 1.0 <= t < 1.5 s
    EXPECT_EQ(c.noised, 100u * 8u);  // t >= 2 s
    EXPECT_EQ(c.vehicles, 1u);
    // No sweep update inside the window; the first after it at 1.5 s.
    std::istringstream lines(text);
    std::string line;
    std::int64_t last_before = 0;
    std::int64_t first_after = 0;
    double nis_before = 0.0;
    double nis_noisy = 0.0;
    int n_before = 0;
    int n_noisy = 0;
    while (std::getline(lines, line)) {
        const auto j = nlohmann::json::parse(line);
        if (j["type"] != "update" || j["channel"] != "sweep") {
            continue;
        }
        const std::int64_t t = j["t_us"];
        EXPECT_FALSE(t >= 1000000 && t < 1500000) << line;
        const double nis = j["innovation"].get<double>() * j["innovation"].get<double>() /
                           j["variance"].get<double>();
        if (t < 1000000) {
            last_before = t;
        } else if (first_after == 0) {
            first_after = t;
        }
        if (t > 500000 && t < 1000000) {
            nis_before += nis;
            ++n_before;
        } else if (t >= 2000000) {
            nis_noisy += nis;
            ++n_noisy;
        }
    }
    EXPECT_EQ(last_before, 990000);
    EXPECT_EQ(first_after, 1500000);
    // Exact angles give a NIS near 0; 8 sigma_R of noise one near 1 + 64 (thesis 5.1) once the
    // filter has settled on it (it trusts 1 mrad, so it chases part of the noise).
    EXPECT_LT(nis_before / n_before, 0.1);
    EXPECT_GT(nis_noisy / n_noisy, 20.0);
}

TEST(EstimateStream, EveryLineIsJsonWhateverTheVehiclesName) {
    const auto s = std::get<core::HostEstimator::Stations>(parse_geometry(kGeometry, "lab.yaml"));
    std::string sensors = resting_sensors(s, 0.5);
    for (std::size_t at = sensors.find(R"("cf1")"); at != std::string::npos;
         at = sensors.find(R"("cf1")", at)) {
        sensors.replace(at, 5, R"("c\"f")");
    }
    EstimateSetup setup;
    setup.stations = s;
    const auto [c, text] = estimate(setup, sensors);
    ASSERT_GT(c.states + c.updates, 40u);
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
        EXPECT_EQ(nlohmann::json::parse(line)["vehicle"], "c\"f");
    }
}

TEST(EstimateStream, ADragObserverWithoutMotionTrustsNoFitAndCorrectsNothing) {
    // The observer needs motion on both body axes to fit the drag (docs/arbiter.md): a vehicle
    // at rest gives it none, so no state line carries vel_corrected and no fit is reported.
    const auto s = std::get<core::HostEstimator::Stations>(parse_geometry(kGeometry, "lab.yaml"));
    EstimateSetup setup;
    setup.stations = s;
    setup.drag = core::DragObserverConfig{};
    const auto [c, text] = estimate(setup, resting_sensors(s, 5.0));
    EXPECT_GT(c.states, 400u);
    EXPECT_TRUE(c.drag_fits.empty());
    EXPECT_EQ(text.find("vel_corrected"), std::string::npos);
}

}  // namespace
}  // namespace cfguard::svc
