// SPDX-License-Identifier: Apache-2.0
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include "arbitrate_command.hpp"
#include "event_output.hpp"
#include "unbalance_command.hpp"

namespace cfguard::svc {
namespace {

using ::testing::HasSubstr;

TEST(JsonlInputNewTypes, FaultStateWithTumbleAndImu) {
    InputRecord r;
    std::string detail;
    ASSERT_EQ(parse_input_line(
                  R"({"t_us":5,"vehicle":"cf1","type":"fault","kind":"run_test","active":true})", r,
                  detail),
              InputError::kNone);
    EXPECT_EQ(r.type, InputRecord::Type::kFault);
    EXPECT_EQ(r.name, "run_test");
    EXPECT_TRUE(r.active);
    ASSERT_EQ(parse_input_line(R"({"t_us":5,"vehicle":"cf1","type":"state","vel":[0,0,0],)"
                               R"("pos":[0,0,1],"flying":true,"tumbled":true})",
                               r, detail),
              InputError::kNone);
    EXPECT_TRUE(r.tumbled);
    ASSERT_EQ(parse_input_line(R"({"t_us":5,"vehicle":"cf1","type":"imu","acc":[0.1,0.2,9.8],)"
                               R"("gyro":[0,0,0],"pwm":[40000,41000,39000,40500]})",
                               r, detail),
              InputError::kNone);
    EXPECT_EQ(r.type, InputRecord::Type::kImu);
    EXPECT_DOUBLE_EQ(r.pwm[1], 41000.0);
    EXPECT_EQ(
        parse_input_line(R"({"t_us":5,"vehicle":"cf1","type":"fault","kind":"x"})", r, detail),
        InputError::kMissingField);
    EXPECT_EQ(parse_input_line(R"({"t_us":5,"vehicle":"cf1","type":"imu","acc":[0,0,9.8],)"
                               R"("pwm":[1,2,3]})",
                               r, detail),
              InputError::kWrongType);
}

TEST(JsonlInputNewTypes, DetectFaultEventsAreFaultInputs) {
    InputRecord r;
    std::string detail;
    ASSERT_EQ(parse_input_line(R"({"t_us":4005000,"vehicle":"cf1","detector":"residual",)"
                               R"("channel":"sweep","event":"fault","kind":"run_test",)"
                               R"("active":true,"g":207.0,"h":34.2})",
                               r, detail),
              InputError::kNone);
    EXPECT_EQ(r.type, InputRecord::Type::kFault);
    EXPECT_EQ(r.name, "run_test");
    EXPECT_TRUE(r.active);
    // A violation event is not a fault: still a missing type.
    EXPECT_EQ(
        parse_input_line(R"({"t_us":1,"vehicle":"cf1","event":"violation","g":1})", r, detail),
        InputError::kMissingField);
}

TEST(DecisionJson, ContractShape) {
    core::Decision d;
    d.action = core::Action::kDescent;
    d.reason = "run_test";
    d.phase = core::Phase::kLevelout;
    d.plan.levelout_timeout_ms = 800;
    d.plan.descent_timeout_ms = 4000;
    d.plan.levelout.set(core::Axis::kRoll, core::AxisMode::kAbs, 0.0);
    d.plan.levelout.set(core::Axis::kPitch, core::AxisMode::kAbs, 0.0);
    d.plan.descent = d.plan.levelout;
    d.plan.descent.set(core::Axis::kZ, core::AxisMode::kRaw, 34000.0);
    EXPECT_EQ(
        decision_to_json(1000, "cf1", d),
        R"({"t_us":1000,"vehicle":"cf1","action":"descent","reason":"run_test",)"
        R"("phase":"levelout","levelout_timeout_ms":800,"descent_timeout_ms":4000,)"
        R"("levelout":{"roll":{"mode":"abs","value":0.0},"pitch":{"mode":"abs","value":0.0}},)"
        R"("descent":{"roll":{"mode":"abs","value":0.0},"pitch":{"mode":"abs","value":0.0},)"
        R"("z":{"mode":"raw","value":34000.0}}})");
    EXPECT_EQ(decision_to_json(5, "cf1", core::Decision{}),
              R"({"t_us":5,"vehicle":"cf1","action":"none","reason":null,"phase":"flying",)"
              R"("levelout_timeout_ms":0,"descent_timeout_ms":0,"levelout":{},"descent":{}})");
}

TEST(ArbitrateStream, OutageInFlightDescendsAndLands) {
    core::ArbiterBank bank(core::default_arbiter_config());
    std::istringstream in(
        R"({"t_us":0,"vehicle":"cf1","type":"state","vel":[1,0,0],"pos":[0,0,1.5],"flying":true})"
        "\n"
        R"({"t_us":100000,"vehicle":"cf1","type":"fault","kind":"scalar_freq","active":true})"
        "\n"
        R"({"t_us":200000,"vehicle":"cf1","type":"update","channel":"sweep","nis":1})"
        "\n"
        R"({"t_us":5000000,"vehicle":"cf1","type":"state","vel":[0,0,0],"pos":[0,0,0],"flying":true})"
        "\n");
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    arbitrate_stream(bank, in, out, err, summary);
    const std::string s = out.str();
    // ||v|| = 1 m/s at 1.5 m: levelout 0.8 s, descent 1.5 m / 0.7 m/s = 2.143 s plus the 50 %
    // margin = 3.214 s; landed at 0.1 + 0.8 + 3.214 = 4.114 s.
    EXPECT_THAT(s,
                HasSubstr(R"({"t_us":100000,"vehicle":"cf1","action":"descent",)"
                          R"("reason":"scalar_freq","phase":"levelout","levelout_timeout_ms":800,)"
                          R"("descent_timeout_ms":3214)"));
    EXPECT_THAT(s, HasSubstr(R"({"t_us":900000,"vehicle":"cf1","action":"descent",)"
                             R"("reason":"scalar_freq","phase":"descent")"));
    EXPECT_THAT(s, HasSubstr(R"({"t_us":4114000,"vehicle":"cf1","action":"descent",)"
                             R"("reason":"scalar_freq","phase":"landed")"));
    EXPECT_EQ(summary.written, 3u);
    EXPECT_EQ(summary.ignored, 1u);
}

TEST(ArbitrateStream, ARunTestDescendsOnTheThrustOfTheStateLines) {
    core::ArbiterBank bank(core::default_arbiter_config());
    std::string lines;
    // 1.5 s of hover at 1.2 m on 46 000, then a run test.
    for (int i = 0; i <= 150; ++i) {
        lines += R"({"t_us":)" + std::to_string(i * 10000) +
                 R"(,"vehicle":"cf1","type":"state","vel":[0,0,0],"pos":[0,0,1.2],)"
                 R"("flying":true,"thrust":46000})"
                 "\n";
    }
    lines += R"({"t_us":1500000,"vehicle":"cf1","type":"fault","kind":"run_test","active":true})"
             "\n";
    std::istringstream in(lines);
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    arbitrate_stream(bank, in, out, err, summary);
    // Default fraction 0.985: 45 310; modelled on half its sink, 9.81 * 0.015 / 2 = 0.073575
    // m/s^2, 1.2 m in sqrt(2.4 / 0.073575) = 5.711 s, plus 50 % = 8567 ms.
    EXPECT_THAT(out.str(), HasSubstr(R"("descent_timeout_ms":8567)"));
    EXPECT_THAT(out.str(),
                HasSubstr(R"("z":{"mode":"raw","value":45310.0}},"hover_thrust":46000.0)"));
}

TEST(ArbitrateCommand, BadConfigExitsTwo) {
    std::ostringstream err;
    CommandOptions o;
    o.config_path = "/nonexistent/config.json";
    EXPECT_EQ(run_arbitrate(o, err), 2);
    EXPECT_THAT(err.str(), HasSubstr("cannot read"));
}

TEST(UnbalanceStream, FinalEstimatePerVehicleAndPeriodicReports) {
    core::UnbalanceBank bank(core::UnbalanceConfig{}, 100000);  // every 100 ms
    std::ostringstream lines;
    for (int k = 0; k <= 500; ++k) {  // 0.5 s at 1 kHz, two vehicles
        for (const char* v : {"cf2", "cf1"}) {
            lines << R"({"t_us":)" << k * 1000 << R"(,"vehicle":")" << v
                  << R"(","type":"imu","acc":[0.01,-0.02,9.81],"pwm":[40000,40000,40000,40000]})"
                  << '\n';
        }
    }
    lines << R"({"t_us":500500,"vehicle":"cf1","type":"imu","acc":[null,0,9.8],"pwm":[1,1,1,1]})"
          << '\n'
          << R"({"t_us":500600,"vehicle":"cf1","type":"imu","acc":[0,0,9.8],"pwm":[1,1,1,70000]})"
          << '\n';
    std::istringstream in(lines.str());
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    unbalance_stream(bank, in, out, err, summary);
    // 5 reports per vehicle (100..500 ms), then one final line each, cf1 first.
    EXPECT_EQ(summary.written, 12u);
    const std::string s = out.str();
    const auto final_cf1 =
        s.find(R"({"t_us":500000,"vehicle":"cf1","unbalance_mg_mm":[)", s.size() - 600);
    EXPECT_NE(final_cf1, std::string::npos) << s.substr(s.size() - 600);
    EXPECT_THAT(s, HasSubstr(R"("damaged":0)"));
    EXPECT_EQ(bank.rejected(core::RejectReason::kNonFinite), 1u);
    EXPECT_EQ(bank.rejected(core::RejectReason::kOutOfRange), 1u);
}

}  // namespace
}  // namespace cfguard::svc
