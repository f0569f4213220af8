// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/usd_log.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "usd_log_writer.hpp"

namespace cfguard::core {
namespace {

using test::LogWriter;

LogWriter two_events() {
    LogWriter w;
    w.type(4, "estSweepAngle",
           {"sensorId(B)", "baseStationId(B)", "sweepId(B)", "t(f)", "sweepAngle(f)"});
    w.type(0xFFFF, "fixedFrequency", {"a(b)", "b(h)", "c(H)", "d(i)", "e(I)", "f(e)"});
    w.record(4, 1000);
    w.raw(std::uint8_t{3});
    w.raw(std::uint8_t{1});
    w.raw(std::uint8_t{1});
    w.raw(0.5F);
    w.raw(-0.25F);
    w.record(0xFFFF, 2000);
    w.raw(std::int8_t{-5});
    w.raw(std::int16_t{-300});
    w.raw(std::uint16_t{65000});
    w.raw(std::int32_t{-70000});
    w.raw(std::uint32_t{4000000000U});
    w.raw(std::uint16_t{0x3E00});  // binary16 1.5
    return w;
}

TEST(Crc32, IsZlibsCrc) {
    // The check value of CRC-32/ISO-HDLC (zlib's crc32) over "123456789".
    const std::string s = "123456789";
    EXPECT_EQ(crc32({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}), 0xCBF43926U);
}

TEST(UsdLog, HeaderNamesEachEventAndItsTypedVariables) {
    const auto file = two_events().finish();
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log) << e.what;
    EXPECT_EQ(log->version(), 2);
    ASSERT_EQ(log->events().size(), 2u);
    const auto& sweep = log->events()[0];
    EXPECT_EQ(sweep.id, 4);
    EXPECT_EQ(sweep.name, "estSweepAngle");
    ASSERT_EQ(sweep.variables.size(), 5u);
    EXPECT_EQ(sweep.variables[3].name, "t");
    EXPECT_EQ(sweep.variables[3].type, 'f');
    EXPECT_EQ(sweep.payload_size, 3u + 4u + 4u);
    EXPECT_EQ(log->events()[1].payload_size, 1u + 2u + 2u + 4u + 4u + 2u);
    EXPECT_TRUE(log->crc_ok());
}

TEST(UsdLog, RecordsDecodeEveryTypeLittleEndian) {
    const auto file = two_events().finish();
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log);
    UsdRecord r;
    ASSERT_TRUE(log->next(r));
    EXPECT_EQ(r.event, 0u);
    EXPECT_EQ(r.t_us, 1000u);
    EXPECT_EQ(r.values[0], 3.0);
    EXPECT_EQ(r.values[2], 1.0);
    EXPECT_EQ(r.values[3], 0.5);
    EXPECT_EQ(r.values[4], -0.25);
    ASSERT_TRUE(log->next(r));
    EXPECT_EQ(r.event, 1u);
    EXPECT_EQ(r.t_us, 2000u);
    EXPECT_EQ(r.values[0], -5.0);
    EXPECT_EQ(r.values[1], -300.0);
    EXPECT_EQ(r.values[2], 65000.0);
    EXPECT_EQ(r.values[3], -70000.0);
    EXPECT_EQ(r.values[4], 4000000000.0);
    EXPECT_EQ(r.values[5], 1.5);
    EXPECT_FALSE(log->next(r));
    EXPECT_FALSE(log->damage());
}

TEST(UsdLog, VersionOneStampsMillisecondsInFourBytes) {
    LogWriter w(1);
    w.type(2, "estAcceleration", {"acc.x(f)"});
    w.record(2, 1234);  // ms
    w.raw(1.0F);
    const auto file = w.finish();
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log) << e.what;
    UsdRecord r;
    ASSERT_TRUE(log->next(r));
    EXPECT_EQ(r.t_us, 1234000u);
}

TEST(UsdLog, WrongMagicIsRefusedAtByteZero) {
    LogWriter w(2, 0xAB);
    const auto file = w.finish();
    UsdLogError e;
    EXPECT_FALSE(UsdLog::open(file, e));
    EXPECT_EQ(e.offset, 0u);
    EXPECT_NE(e.what.find("0xBC"), std::string::npos);
}

TEST(UsdLog, UnknownVersionIsRefused) {
    LogWriter w(3);
    const auto file = w.finish();
    UsdLogError e;
    EXPECT_FALSE(UsdLog::open(file, e));
    EXPECT_EQ(e.offset, 1u);
}

TEST(UsdLog, UnknownTypeCodeNamesTheLetterAndItsOffset) {
    LogWriter w;
    w.type(1, "ev", {"x(f)", "y(z)"});
    const auto file = w.finish();
    UsdLogError e;
    EXPECT_FALSE(UsdLog::open(file, e));
    // magic 1 + version 2 + count 2 + id 2 + "ev\0" 3 + vars 2 + "x(f)\0" 5 = 17: "y(z)" starts
    // there and its letter is 2 further.
    EXPECT_EQ(e.offset, 19u);
    EXPECT_NE(e.what.find("'z'"), std::string::npos) << e.what;
}

TEST(UsdLog, HeaderCutShortIsRefused) {
    LogWriter w;
    w.type(1, "estGyroscope", {"gyro.x(f)"});
    auto file = w.finish();
    file.resize(12);  // inside the name
    UsdLogError e;
    EXPECT_FALSE(UsdLog::open(file, e));
    EXPECT_NE(e.what.find("header"), std::string::npos);
}

TEST(UsdLog, ATruncatedLastRecordLosesOnlyThatRecord) {
    auto file = two_events().finish();
    // Cut the file 3 bytes into the second record's payload: the last 4 bytes are then read as
    // the CRC, so the CRC fails too.
    const std::size_t second = file.size() - 4 - (10 + 15);
    file.resize(second + 10 + 3 + 4);
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log);
    UsdRecord r;
    ASSERT_TRUE(log->next(r));
    EXPECT_EQ(r.t_us, 1000u);
    EXPECT_FALSE(log->next(r));
    ASSERT_TRUE(log->damage());
    EXPECT_EQ(log->damage()->offset, second);
    EXPECT_NE(log->damage()->what.find("cut short"), std::string::npos);
    EXPECT_FALSE(log->crc_ok());
}

TEST(UsdLog, ACrcMismatchIsReportedAndTheRecordsStillDecode) {
    auto file = two_events().finish();
    file[file.size() - 5] ^= 0x01;  // the last payload byte
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log);
    EXPECT_FALSE(log->crc_ok());
    EXPECT_EQ(log->crc_offset(), file.size() - 4);
    UsdRecord r;
    int n = 0;
    while (log->next(r)) {
        ++n;
    }
    EXPECT_EQ(n, 2);
}

TEST(UsdLog, ARecordOfAnUnnamedEventEndsTheRecordsThere) {
    LogWriter w = two_events();
    w.record(9, 3000);
    w.raw(1.0F);
    const auto file = w.finish();
    UsdLogError e;
    auto log = UsdLog::open(file, e);
    ASSERT_TRUE(log);
    UsdRecord r;
    int n = 0;
    while (log->next(r)) {
        ++n;
    }
    EXPECT_EQ(n, 2);
    ASSERT_TRUE(log->damage());
    EXPECT_EQ(log->damage()->offset, file.size() - 4 - 14);
    EXPECT_NE(log->damage()->what.find("event id 9"), std::string::npos);
}

TEST(UsdLog, EmptyFileIsNotALog) {
    UsdLogError e;
    EXPECT_FALSE(UsdLog::open({}, e));
    EXPECT_EQ(e.offset, 0u);
}

}  // namespace
}  // namespace cfguard::core
