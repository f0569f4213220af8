// SPDX-License-Identifier: Apache-2.0
#include "truth_command.hpp"

#include <gtest/gtest.h>

namespace cfguard::svc {
namespace {

using Poses = std::vector<core::MocapPose>;

TEST(MocapCsv, ColumnsAreFoundByNameAndTheQuaternionIsXyzw) {
    std::string unit;
    const auto r = parse_mocap_csv(
        "qw,qx,qy,qz,timestamp,x,y,z\n0.896,0,0,0.444,1.000,0.1,0.2,0.3\n"
        "0.896,0,0,0.444,1.005,0.1,0.2,0.3\n",
        "m.csv", unit);
    ASSERT_TRUE(std::holds_alternative<Poses>(r)) << std::get<std::string>(r);
    const auto& p = std::get<Poses>(r);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(unit, "s");
    EXPECT_DOUBLE_EQ(p[0].t_s, 1.0);
    EXPECT_DOUBLE_EQ(p[0].pos_m.z(), 0.3);
    EXPECT_DOUBLE_EQ(p[0].att.w(), 0.896);
    EXPECT_DOUBLE_EQ(p[0].att.z(), 0.444);
}

TEST(MocapCsv, TheTimestampsUnitIsTheOneThatMakesAMotionCaptureRate) {
    // 200 Hz written in s, ms, us and ns: 0.005, 5, 5000, 5e6 units apart.
    for (const auto& [step, name] : {std::pair{"0.005", "s"}, std::pair{"5", "ms"},
                                     std::pair{"5000", "us"}, std::pair{"5000000", "ns"}}) {
        std::string body = "timestamp,x,y,z,q0,q1,q2,q3\n";
        for (int i = 0; i < 5; ++i) {
            body += std::to_string(std::stod(step) * i) + ",0,0,0,0,0,0,1\n";
        }
        std::string unit;
        const auto r = parse_mocap_csv(body, "m.csv", unit);
        ASSERT_TRUE(std::holds_alternative<Poses>(r)) << std::get<std::string>(r);
        EXPECT_EQ(unit, name);
        EXPECT_NEAR(std::get<Poses>(r)[4].t_s, 0.02, 1e-12) << name;
    }
}

TEST(MocapCsv, ErrorsNameTheFileTheLineAndTheReason) {
    std::string unit;
    const auto error = [&](const std::string& text) {
        const auto r = parse_mocap_csv(text, "m.csv", unit);
        return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "(parsed)";
    };
    EXPECT_EQ(error(""), "m.csv: empty, expected a header line (timestamp,x,y,z,q0,q1,q2,q3)");
    EXPECT_EQ(error("timestamp,x,y,z\n1,2,3,4\n"),
              "m.csv: line 1: no column q0 (qx) in the header 'timestamp,x,y,z'");
    EXPECT_EQ(error("timestamp,x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,0,1\n0.005,0,zero,0,0,0,0,1\n"),
              "m.csv: line 3: column y is not a number");
    EXPECT_EQ(error("timestamp,x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,0,1\n"
                    "0.005,0,0,0,0,0,0\n"),
              "m.csv: line 3: column q3 (qw) is not a number");
    EXPECT_EQ(error("timestamp,x,y,z,q0,q1,q2,q3\n"), "m.csv: no poses after the header");
    // 5e9 units apart: 5 s between poses even in nanoseconds, no motion-capture rate.
    EXPECT_EQ(error("timestamp,x,y,z,q0,q1,q2,q3\n0,0,0,0,0,0,0,1\n5e9,0,0,0,0,0,0,1\n"),
              "m.csv: the median interval between poses is 5e+09 timestamp units: no unit (s, "
              "ms, us, ns) makes that a motion-capture rate");
}

}  // namespace
}  // namespace cfguard::svc
