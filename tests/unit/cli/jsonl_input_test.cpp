// SPDX-License-Identifier: Apache-2.0
#include "jsonl_input.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cfguard::svc {
namespace {

struct Parsed {
    InputError error;
    InputRecord record;
    std::string detail;
};

Parsed parse(std::string_view line) {
    Parsed p;
    p.error = parse_input_line(line, p.record, p.detail);
    return p;
}

TEST(JsonlInput, StateLine) {
    const auto p = parse(R"({"t_us":1000,"vehicle":"cf1","type":"state","vel":[0.1,-0.2,0.3],)"
                         R"("pos":[1,2,3],"flying":true})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_EQ(p.record.type, InputRecord::Type::kState);
    EXPECT_EQ(p.record.t_us, 1000);
    EXPECT_EQ(p.record.vehicle, "cf1");
    EXPECT_DOUBLE_EQ(p.record.vel[1], -0.2);
    EXPECT_DOUBLE_EQ(p.record.pos[2], 3.0);
    EXPECT_EQ(p.record.flying, true);
}

TEST(JsonlInput, StateWithoutFlyingLeavesItUnset) {
    const auto p = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0]})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_FALSE(p.record.flying.has_value());
}

TEST(JsonlInput, StateThrustIsOptional) {
    auto p = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],"thrust":45500})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    ASSERT_TRUE(p.record.thrust.has_value());
    EXPECT_DOUBLE_EQ(*p.record.thrust, 45500.0);
    p = parse(R"({"t_us":2,"vehicle":"cf1","type":"state","vel":[0,0,0]})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_FALSE(p.record.thrust.has_value());
    EXPECT_EQ(
        parse(R"({"t_us":3,"vehicle":"cf1","type":"state","vel":[0,0,0],"thrust":"high"})").error,
        InputError::kWrongType);
}

TEST(JsonlInput, AnUpdateMayBePredictedAndARecordReusedForgetsIt) {
    InputRecord r;
    std::string detail;
    ASSERT_EQ(parse_input_line(R"({"t_us":1,"vehicle":"cf1","type":"update","channel":"sweep",)"
                               R"("innovation":0.001,"variance":2e-6,"predicted":true})",
                               r, detail),
              InputError::kNone)
        << detail;
    EXPECT_TRUE(r.predicted);
    ASSERT_EQ(
        parse_input_line(R"({"t_us":2,"vehicle":"cf1","type":"update","channel":"sweep","nis":1})",
                         r, detail),
        InputError::kNone);
    EXPECT_FALSE(r.predicted);
    EXPECT_EQ(parse(R"({"t_us":3,"vehicle":"cf1","type":"update","channel":"sweep","nis":1,)"
                    R"("predicted":1})")
                  .error,
              InputError::kWrongType);
}

TEST(JsonlInput, StockLighthouseBitsAreOptionalAndSixteenBits) {
    const auto p = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],)"
                         R"("bs_active":5,"lighthouse_deck":true})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_EQ(p.record.bs_active, std::optional<std::uint16_t>(5));
    EXPECT_TRUE(p.record.lighthouse_deck);
    const auto none = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0]})");
    EXPECT_FALSE(none.record.bs_active.has_value());
    EXPECT_FALSE(none.record.lighthouse_deck);
    const auto big = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],)"
                           R"("bs_active":65536})");
    EXPECT_EQ(big.error, InputError::kWrongType);
    EXPECT_EQ(big.detail, "\"bs_active\" must be a 16-bit field (0..65535)");
}

TEST(JsonlInput, FreshStationsAreBitsOfStationsZeroAndOne) {
    const auto p = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],)"
                         R"("bs_active":3,"stations_fresh":2})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_EQ(p.record.stations_fresh, std::optional<std::uint16_t>(2));
    const auto none = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0]})");
    EXPECT_FALSE(none.record.stations_fresh.has_value());
    const auto bad = parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],)"
                           R"("stations_fresh":4})");
    EXPECT_EQ(bad.error, InputError::kWrongType);
    EXPECT_EQ(bad.detail, "\"stations_fresh\" must be bits of stations 0 and 1 (0..3)");
}

TEST(JsonlInput, UpdateLineWithInnovationOrNis) {
    auto p = parse(R"({"t_us":1250,"vehicle":"cf1","type":"update","channel":"sweep",)"
                   R"("innovation":0.002,"variance":1e-6})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_EQ(p.record.name, "sweep");
    EXPECT_DOUBLE_EQ(p.record.innovation, 0.002);
    EXPECT_DOUBLE_EQ(p.record.variance, 1e-6);
    EXPECT_FALSE(p.record.nis);
    p = parse(R"({"t_us":1250,"vehicle":"cf1","type":"update","channel":"heading","nis":3.5})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_EQ(p.record.nis, 3.5);
}

TEST(JsonlInput, DecksAndVarLines) {
    auto p = parse(R"({"t_us":5,"vehicle":"cf2","type":"decks","count":2})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_EQ(p.record.count, 2);
    p = parse(R"({"t_us":5,"vehicle":"cf2","type":"var","name":"myDeck.temp","value":41.5})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_EQ(p.record.name, "myDeck.temp");
    EXPECT_DOUBLE_EQ(p.record.value, 41.5);
}

TEST(JsonlInput, NullNumberReadsAsNaN) {
    const auto p = parse(R"({"t_us":5,"vehicle":"cf1","type":"update","channel":"sweep",)"
                         R"("innovation":null,"variance":1})");
    ASSERT_EQ(p.error, InputError::kNone);
    EXPECT_TRUE(std::isnan(p.record.innovation));
}

TEST(JsonlInput, MalformedAndNonObjectLines) {
    EXPECT_EQ(parse(R"({"t_us":5,)").error, InputError::kMalformedJson);
    EXPECT_EQ(parse("NaN").error, InputError::kMalformedJson);
    EXPECT_EQ(parse("\xff\xfe").error, InputError::kMalformedJson);
    EXPECT_EQ(parse("[1,2]").error, InputError::kNotObject);
}

TEST(JsonlInput, MissingFields) {
    auto p = parse(R"({"vehicle":"cf1","type":"state","vel":[0,0,0]})");
    EXPECT_EQ(p.error, InputError::kMissingField);
    EXPECT_EQ(p.detail, "missing \"t_us\"");
    EXPECT_EQ(
        parse(R"({"t_us":1,"vehicle":"cf1","type":"update","channel":"sweep","variance":1})").error,
        InputError::kMissingField);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1","type":"state"})").error,
              InputError::kMissingField);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1"})").error, InputError::kMissingField);
}

TEST(JsonlInput, WrongTypes) {
    EXPECT_EQ(parse(R"({"t_us":1.5,"vehicle":"cf1","type":"decks","count":1})").error,
              InputError::kWrongType);
    EXPECT_EQ(parse(R"({"t_us":"1","vehicle":"cf1","type":"decks","count":1})").error,
              InputError::kWrongType);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0]})").error,
              InputError::kWrongType);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1","type":"state","vel":[0,0,0],"flying":1})").error,
              InputError::kWrongType);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1","type":"update","channel":"s","nis":"3"})").error,
              InputError::kWrongType);
    EXPECT_EQ(
        parse(R"({"t_us":18446744073709551615,"vehicle":"cf1","type":"decks","count":1})").error,
        InputError::kWrongType);
}

TEST(JsonlInput, UnknownTypeAndBadNames) {
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"cf1","type":"gps"})").error, InputError::kUnknownType);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"","type":"decks","count":1})").error,
              InputError::kBadName);
    EXPECT_EQ(parse(R"({"t_us":1,"vehicle":"c f","type":"decks","count":1})").error,
              InputError::kBadName);
    EXPECT_EQ(parse("{\"t_us\":1,\"vehicle\":\"cf\xc3\xa9\",\"type\":\"decks\",\"count\":1}").error,
              InputError::kBadName);
}

TEST(JsonlInput, SweepLine) {
    const auto p = parse(R"({"type":"sweep","t_us":31534104,"vehicle":"log19","basestation":3,)"
                         R"("sensor":2,"sweep":1,"angle":-0.25011313})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_EQ(p.record.type, InputRecord::Type::kSweep);
    EXPECT_EQ(p.record.basestation, 3);
    EXPECT_EQ(p.record.sensor, 2);
    EXPECT_EQ(p.record.sweep, 1);
    EXPECT_DOUBLE_EQ(p.record.value, -0.25011313);
    EXPECT_EQ(parse(R"({"type":"sweep","t_us":1,"vehicle":"a","basestation":0,"sensor":0,)"
                    R"("sweep":0})")
                  .error,
              InputError::kMissingField);
    EXPECT_EQ(parse(R"({"type":"sweep","t_us":1,"vehicle":"a","basestation":0.5,"sensor":0,)"
                    R"("sweep":0,"angle":0})")
                  .error,
              InputError::kWrongType);
}

TEST(JsonlInput, ImuWithoutPwmReadsThePwmAsNaN) {
    // A real flight's log has no motor outputs.
    const auto p =
        parse(R"({"type":"imu","t_us":1,"vehicle":"a","acc":[0,0,9.81],"gyro":[1,2,3]})");
    ASSERT_EQ(p.error, InputError::kNone) << p.detail;
    EXPECT_DOUBLE_EQ(p.record.gyro[2], 3.0);
    EXPECT_TRUE(std::isnan(p.record.pwm[0]));
    const auto with = parse(R"({"type":"imu","t_us":1,"vehicle":"a","acc":[0,0,9.81],)"
                            R"("pwm":[1,2,3,4]})");
    ASSERT_EQ(with.error, InputError::kNone);
    EXPECT_DOUBLE_EQ(with.record.pwm[3], 4.0);
}

TEST(JsonlInput, UnknownKeysAreIgnored) {
    const auto p = parse(R"({"t_us":1,"vehicle":"cf1","type":"decks","count":1,"extra":[1]})");
    EXPECT_EQ(p.error, InputError::kNone);
}

}  // namespace
}  // namespace cfguard::svc
