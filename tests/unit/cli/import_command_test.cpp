// SPDX-License-Identifier: Apache-2.0
#include "import_command.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "usd_log_writer.hpp"

namespace cfguard::svc {
namespace {

using nlohmann::json;
using test::LogWriter;

std::vector<json> lines_of(const std::string& text) {
    std::vector<json> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        out.push_back(json::parse(line));
    }
    return out;
}

/// The estimator's own events as log19 carries them: a gyro sample, then the accelerometer
/// sample of the same IMU read, then a sweep angle.
LogWriter estimator_events() {
    LogWriter w;
    w.type(3, "estGyroscope", {"gyro.x(f)", "gyro.y(f)", "gyro.z(f)"});
    w.type(2, "estAcceleration", {"acc.x(f)", "acc.y(f)", "acc.z(f)"});
    w.type(4, "estSweepAngle",
           {"sensorId(B)", "baseStationId(B)", "sweepId(B)", "t(f)", "sweepAngle(f)"});
    w.record(3, 100);
    w.raw(10.0F);
    w.raw(-20.0F);
    w.raw(0.5F);
    w.record(2, 116);
    w.raw(0.0F);
    w.raw(0.5F);
    w.raw(1.0F);
    w.record(4, 200);
    w.raw(std::uint8_t{2});
    w.raw(std::uint8_t{3});
    w.raw(std::uint8_t{1});
    w.raw(0.5235988F);
    w.raw(-0.25F);
    return w;
}

std::string import(const std::vector<std::uint8_t>& file, bool sensors_only,
                   ImportSummary* summary = nullptr) {
    core::UsdLogError e;
    auto log = core::UsdLog::open(file, e);
    EXPECT_TRUE(log) << e.what;
    std::ostringstream out;
    const ImportSummary s = write_usd_log(*log, "cf7", sensors_only, out);
    if (summary != nullptr) {
        *summary = s;
    }
    return out.str();
}

TEST(ImportUsdLog, EveryRecordBecomesALineNamedAfterItsEvent) {
    const auto lines = lines_of(import(estimator_events().finish(), false));
    ASSERT_EQ(lines.size(), 5u);  // 3 events, 1 imu, 1 sweep
    EXPECT_EQ(lines[0]["type"], "estGyroscope");
    EXPECT_EQ(lines[0]["t_us"], 100);
    EXPECT_EQ(lines[0]["vehicle"], "cf7");
    EXPECT_EQ(lines[0]["gyro.y"], -20.0);
    EXPECT_EQ(lines[1]["type"], "estAcceleration");
    EXPECT_EQ(lines[1]["acc.z"], 1.0);
    EXPECT_EQ(lines[3]["type"], "estSweepAngle");
    EXPECT_EQ(lines[3]["sensorId"], 2);  // integers stay integers
    EXPECT_TRUE(lines[3]["sensorId"].is_number_integer());
}

TEST(ImportUsdLog, TheAccelerometerInGBecomesMetresPerSecondSquaredWithTheLastGyro) {
    const auto lines = lines_of(import(estimator_events().finish(), true));
    ASSERT_EQ(lines.size(), 2u);
    const json& imu = lines[0];
    EXPECT_EQ(imu["type"], "imu");
    EXPECT_EQ(imu["t_us"], 116);  // the accelerometer's time
    // 9.81 m/s^2 per g, as the firmware's sub-sampler scales it.
    EXPECT_NEAR(imu["acc"][1].get<double>(), 0.5 * 9.81, 1e-5);
    EXPECT_NEAR(imu["acc"][2].get<double>(), 9.81, 1e-5);
    // The gyro stays in deg/s, the unit of every other imu line cfguard reads.
    EXPECT_EQ(imu["gyro"][0], 10.0);
    EXPECT_EQ(imu["gyro"][1], -20.0);
}

TEST(ImportUsdLog, SweepAnglesBecomeSweepLines) {
    const auto lines = lines_of(import(estimator_events().finish(), true));
    const json& sweep = lines[1];
    EXPECT_EQ(sweep["type"], "sweep");
    EXPECT_EQ(sweep["t_us"], 200);
    EXPECT_EQ(sweep["sensor"], 2);
    EXPECT_EQ(sweep["basestation"], 3);
    EXPECT_EQ(sweep["sweep"], 1);
    EXPECT_EQ(sweep["angle"], -0.25);
}

TEST(ImportUsdLog, TheLighthouseDecksEventAndTheFixedFrequencyBlockAreNormalisedToo) {
    // The older deck event (lhAngle: raw angle and corrected angle) and a 100 Hz block with
    // the gyro and accelerometer groups, as the positioning data set's logs carry them.
    LogWriter w;
    w.type(0xFFFF, "fixedFrequency",
           {"stateEstimate.x(f)", "gyro.x(f)", "gyro.y(f)", "gyro.z(f)", "acc.x(f)", "acc.y(f)",
            "acc.z(f)"});
    w.type(1, "lhAngle",
           {"sensor(B)", "basestation(B)", "sweep(B)", "angle(f)", "correctedAngle(f)"});
    w.record(0xFFFF, 1000);
    for (const float v : {0.1F, 1.0F, 2.0F, 3.0F, 0.0F, 0.0F, -1.0F}) {
        w.raw(v);
    }
    w.record(1, 1500);
    w.raw(std::uint8_t{1});
    w.raw(std::uint8_t{0});
    w.raw(std::uint8_t{0});
    w.raw(0.25F);
    w.raw(0.26F);
    const auto lines = lines_of(import(w.finish(), true));
    ASSERT_EQ(lines.size(), 2u);
    EXPECT_EQ(lines[0]["type"], "imu");
    EXPECT_NEAR(lines[0]["acc"][2].get<double>(), -9.81, 1e-5);
    EXPECT_EQ(lines[0]["gyro"][2], 3.0);
    EXPECT_EQ(lines[1]["type"], "sweep");
    EXPECT_EQ(lines[1]["angle"], 0.25);  // the raw angle, which the EKF's model takes
}

TEST(ImportUsdLog, NamesFromTheFileAreEscaped) {
    LogWriter w;
    w.type(1, "my\"event", {"a\\b(f)"});
    w.record(1, 5);
    w.raw(2.0F);
    const auto lines = lines_of(import(w.finish(), false));
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0]["type"], "my\"event");
    EXPECT_EQ(lines[0]["a\\b"], 2.0);
}

TEST(ImportUsdLog, AVehicleNameWithQuotesStaysValidJson) {
    core::UsdLogError e;
    const auto file = estimator_events().finish();
    auto log = core::UsdLog::open(file, e);
    ASSERT_TRUE(log);
    std::ostringstream out;
    write_usd_log(*log, "cf\"7\\", true, out);
    const auto lines = lines_of(out.str());
    ASSERT_EQ(lines.size(), 2u);
    EXPECT_EQ(lines[0]["vehicle"], "cf\"7\\");
}

TEST(ImportUsdLog, IndicesAndLargeIntegersOfAnyDeclaredTypeAreWrittenSafely) {
    // A header may give the sweep fields any type: a NaN sensor index is null (rejected by the
    // readers), not an undefined conversion; u64 beyond int64 stays unsigned.
    LogWriter w;
    w.type(1, "lhAngle", {"sensor(f)", "basestation(B)", "sweep(B)", "angle(f)"});
    w.type(2, "big", {"n(Q)", "m(q)"});
    w.record(1, 5);
    w.raw(std::numeric_limits<float>::quiet_NaN());
    w.raw(std::uint8_t{1});
    w.raw(std::uint8_t{0});
    w.raw(0.5F);
    w.record(2, 6);
    w.raw(std::numeric_limits<std::uint64_t>::max());
    w.raw(std::numeric_limits<std::int64_t>::min());
    const auto lines = lines_of(import(w.finish(), false));
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_TRUE(lines[1]["sensor"].is_null());
    EXPECT_EQ(lines[1]["basestation"], 1);
    EXPECT_EQ(lines[2]["n"].get<std::uint64_t>(), std::numeric_limits<std::uint64_t>::max());
    EXPECT_EQ(lines[2]["m"].get<std::int64_t>(), std::numeric_limits<std::int64_t>::min());
}

TEST(ImportUsdLog, NonFiniteValuesAreWrittenAsNull) {
    LogWriter w;
    w.type(1, "ev", {"x(f)"});
    w.record(1, 5);
    w.raw(std::numeric_limits<float>::quiet_NaN());
    const auto lines = lines_of(import(w.finish(), false));
    EXPECT_TRUE(lines[0]["x"].is_null());
}

TEST(ImportUsdLog, DamageIsReportedAndWhatCameBeforeItIsWritten) {
    auto file = estimator_events().finish();
    file.resize(file.size() - 6);  // into the sweep record (and its CRC)
    ImportSummary s;
    const auto lines = lines_of(import(file, false, &s));
    EXPECT_EQ(lines.size(), 3u);  // two events and their imu line
    EXPECT_EQ(s.records, 2u);
    ASSERT_TRUE(s.damage);
    EXPECT_FALSE(s.crc_ok);
}

TEST(ImportUsdLog, TheDefaultVehicleIsTheFilesNameMadeValid) {
    EXPECT_EQ(vehicle_from_path("/data/flights/log19"), "log19");
    EXPECT_EQ(vehicle_from_path("my log 3"), "my_log_3");
    EXPECT_EQ(vehicle_from_path(std::string(100, 'a')).size(), 64u);
}

}  // namespace
}  // namespace cfguard::svc
