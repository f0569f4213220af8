// SPDX-License-Identifier: Apache-2.0
#include "truth_command.hpp"

#include <gtest/gtest.h>

#include <cmath>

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

/// A .npy file as NumPy writes one (format 1.0): magic, version, header length, a dict padded
/// with spaces and a newline to a multiple of 64 bytes, then the values.
std::string npy(const std::string& dict, const std::vector<double>& values) {
    std::string header = dict;
    while ((10 + header.size() + 1) % 64 != 0) {
        header += ' ';
    }
    header += '\n';
    std::string out("\x93NUMPY\x01\x00", 8);
    out += static_cast<char>(header.size() & 0xFF);
    out += static_cast<char>(header.size() >> 8);
    out += header;
    for (const double v : values) {
        out.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
    return out;
}

TEST(MocapNpy, RowsOfTimeAndPositionInMillisecondsWithALostRowKept) {
    const double nan = std::nan("");
    const auto bytes = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }",
                           {1000.0, 0.1, 0.2, 0.3,    //
                            1003.333, nan, nan, nan,  //
                            1006.666, 0.4, 0.5, 0.6});
    std::string unit;
    const auto r = parse_mocap_npy(bytes, "m.npy", unit);
    ASSERT_TRUE(std::holds_alternative<Poses>(r)) << std::get<std::string>(r);
    const auto& p = std::get<Poses>(r);
    ASSERT_EQ(p.size(), 3u);
    EXPECT_EQ(unit, "ms");
    EXPECT_DOUBLE_EQ(p[0].t_s, 1.0);
    EXPECT_DOUBLE_EQ(p[2].pos_m.y(), 0.5);
    EXPECT_TRUE(std::isnan(p[1].pos_m.x()));  // MocapTrack leaves it out: a gap
    EXPECT_DOUBLE_EQ(p[0].att.w(), 1.0);
}

TEST(MocapNpy, AColumnMajorArrayIsReadByColumns) {
    const auto bytes = npy("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 4), }",
                           {0.0, 0.005, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0});
    std::string unit;
    const auto r = parse_mocap_npy(bytes, "m.npy", unit);
    ASSERT_TRUE(std::holds_alternative<Poses>(r)) << std::get<std::string>(r);
    const auto& p = std::get<Poses>(r);
    EXPECT_EQ(unit, "s");
    EXPECT_DOUBLE_EQ(p[1].t_s, 0.005);
    EXPECT_EQ(p[0].pos_m, Eigen::Vector3d(1.0, 3.0, 5.0));
    EXPECT_EQ(p[1].pos_m, Eigen::Vector3d(2.0, 4.0, 6.0));
}

TEST(MocapNpy, ErrorsNameTheFileTheByteAndTheReason) {
    std::string unit;
    const auto error = [&](const std::string& bytes) {
        const auto r = parse_mocap_npy(bytes, "m.npy", unit);
        return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "(parsed)";
    };
    const std::string good = "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 4), }";
    EXPECT_EQ(error("timestamp,x,y,z\n"),
              "m.npy: byte 0: not a NumPy .npy file (no \\x93NUMPY magic)");
    std::string v9 = npy(good, {0, 0, 0, 0});
    v9[6] = 9;
    EXPECT_EQ(error(v9), "m.npy: byte 6: .npy version 9.0 is not one this reads (1, 2, 3)");
    EXPECT_EQ(error(npy(good, {0, 0, 0, 0}).substr(0, 40)),
              "m.npy: byte 8: a header of 118 bytes runs past the end of the file (40 bytes)");
    EXPECT_EQ(
        error(npy("{'descr': '>f8', 'fortran_order': False, 'shape': (1, 4), }", {0, 0, 0, 0})),
        "m.npy: byte 10: dtype '>f8' is not little-endian float64 or float32");
    EXPECT_EQ(
        error(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 5), }", {0, 0, 0, 0, 0})),
        "m.npy: byte 10: shape (1, 5): expected (N, 4) of t, x, y, z");
    EXPECT_EQ(error(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (4,), }", {0, 0, 0, 0})),
              "m.npy: byte 10: shape (4,) is not two dimensions");
    // Two rows announced, one written: the data ends early.
    EXPECT_EQ(
        error(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 4), }", {0, 0, 0, 0})),
        "m.npy: byte 128: 2 rows of 4 need 64 bytes of data, the file has 32");
}

}  // namespace
}  // namespace cfguard::svc
