// SPDX-License-Identifier: Apache-2.0
// The simulated firmware's log TOC and params: each variable a value of the simulator's state
// in the firmware's units; the battery as a sag with the motor command.
#include <numeric>
#include <string_view>

#include "crtp_vehicle_internal.hpp"

namespace cfguard::gateway::sim::detail {

namespace {

// Euler angles of the estimate in the firmware's output convention (reference §10.4): degrees,
// pitch positive nose-down.
struct Euler {
    double roll, pitch, yaw;
};

Euler euler_deg(const Eigen::Quaterniond& q) {
    const Eigen::Vector3d e = logged_euler_deg(q);
    return {e.x(), e.y(), e.z()};
}

double mean_pwm(const Simulator& s) {
    const auto& m = s.quadrotor().pwm();
    return std::accumulate(m.begin(), m.end(), 0.0) / 4.0;
}

// A 1S LiPo at rest near 4.1 V that sags linearly with the mean motor command: enough for the
// battery topic and its low-voltage rules, not a battery model.
double vbat(const Simulator& s) { return 4.1 - 0.5 * mean_pwm(s) / 65535.0 - s.battery_sag_v(); }

// The TOC fingerprint: the firmware's chained scheme (reference §3.2) over our own table.
template <class Entries, class TypeOf>
std::uint32_t toc_crc(const Entries& entries, TypeOf type_of) {
    std::uint32_t crc = 0;
    for (const auto& e : entries) {
        std::vector<std::uint8_t> bytes{
            static_cast<std::uint8_t>(crc), static_cast<std::uint8_t>(crc >> 8),
            static_cast<std::uint8_t>(crc >> 16), static_cast<std::uint8_t>(crc >> 24), type_of(e)};
        for (const std::string_view part :
             {std::string_view(e.group), std::string_view("."), std::string_view(e.name)}) {
            bytes.insert(bytes.end(), part.begin(), part.end());
        }
        crc = crc32(bytes);
    }
    return crc;
}

using S = const Simulator&;
using V = const CrtpVehicle&;

}  // namespace

std::vector<CrtpVehicle::LogVariable> make_log_toc(const CrtpVehicleOptions& o,
                                                   const Simulator& sim) {
    using T = LogType;
    std::vector<CrtpVehicle::LogVariable> toc = {
        {"stateEstimate", "x", T::kFloat, [](S s, V) { return s.ekf().position().x(); }},
        {"stateEstimate", "y", T::kFloat, [](S s, V) { return s.ekf().position().y(); }},
        {"stateEstimate", "z", T::kFloat, [](S s, V) { return s.ekf().position().z(); }},
        {"stateEstimate", "vx", T::kFloat, [](S s, V) { return s.ekf().velocity_world().x(); }},
        {"stateEstimate", "vy", T::kFloat, [](S s, V) { return s.ekf().velocity_world().y(); }},
        {"stateEstimate", "vz", T::kFloat, [](S s, V) { return s.ekf().velocity_world().z(); }},
        {"stateEstimate", "roll", T::kFloat,
         [](S s, V) { return euler_deg(s.ekf().attitude()).roll; }},
        {"stateEstimate", "pitch", T::kFloat,
         [](S s, V) { return euler_deg(s.ekf().attitude()).pitch; }},
        {"stateEstimate", "yaw", T::kFloat,
         [](S s, V) { return euler_deg(s.ekf().attitude()).yaw; }},
        {"stateEstimate", "qx", T::kFloat, [](S s, V) { return s.ekf().attitude().x(); }},
        {"stateEstimate", "qy", T::kFloat, [](S s, V) { return s.ekf().attitude().y(); }},
        {"stateEstimate", "qz", T::kFloat, [](S s, V) { return s.ekf().attitude().z(); }},
        {"stateEstimate", "qw", T::kFloat, [](S s, V) { return s.ekf().attitude().w(); }},
        {"stabilizer", "roll", T::kFloat,
         [](S s, V) { return euler_deg(s.ekf().attitude()).roll; }},
        {"stabilizer", "pitch", T::kFloat,
         [](S s, V) { return euler_deg(s.ekf().attitude()).pitch; }},
        {"stabilizer", "yaw", T::kFloat, [](S s, V) { return euler_deg(s.ekf().attitude()).yaw; }},
        {"stabilizer", "thrust", T::kFloat, [](S s, V) { return s.thrust_command(); }},
        {"acc", "x", T::kFloat, [](S s, V) { return s.imu().acc_mps2().x() / core::kGravityMps2; }},
        {"acc", "y", T::kFloat, [](S s, V) { return s.imu().acc_mps2().y() / core::kGravityMps2; }},
        {"acc", "z", T::kFloat, [](S s, V) { return s.imu().acc_mps2().z() / core::kGravityMps2; }},
        {"gyro", "x", T::kFloat, [](S s, V) { return s.imu().gyro_dps().x(); }},
        {"gyro", "y", T::kFloat, [](S s, V) { return s.imu().gyro_dps().y(); }},
        {"gyro", "z", T::kFloat, [](S s, V) { return s.imu().gyro_dps().z(); }},
        {"motor", "m1", T::kUint16, [](S s, V) { return s.quadrotor().pwm()[0]; }},
        {"motor", "m2", T::kUint16, [](S s, V) { return s.quadrotor().pwm()[1]; }},
        {"motor", "m3", T::kUint16, [](S s, V) { return s.quadrotor().pwm()[2]; }},
        {"motor", "m4", T::kUint16, [](S s, V) { return s.quadrotor().pwm()[3]; }},
        {"pm", "vbat", T::kFloat, [](S s, V) { return vbat(s); }},
        {"pm", "vbatMV", T::kUint16, [](S s, V) { return std::round(vbat(s) * 1000.0); }},
        {"pm", "state", T::kInt8, [](S, V) { return 0.0; }},  // 0 = on battery
        {"supervisor", "info", T::kUint16,
         [](S s, V) { return static_cast<double>(s.supervisor_bits()); }},
        {"sys", "canfly", T::kUint8,
         [](S s, V) {
             return (s.supervisor_bits() & crtp::supervisor_info::kCanFly) != 0 ? 1.0 : 0.0;
         }},
        {"kalman", "varPX", T::kFloat, [](S s, V) { return s.ekf().covariance()(0, 0); }},
        {"kalman", "varPY", T::kFloat, [](S s, V) { return s.ekf().covariance()(1, 1); }},
        {"kalman", "varPZ", T::kFloat, [](S s, V) { return s.ekf().covariance()(2, 2); }},
        // The firmware's range group is in every build (range.c); zrange stays 0 without a
        // ranger deck.
        {"range", "zrange", T::kUint16, [](S s, V) { return s.range_mm(); }},
        {"radio", "isConnected", T::kUint8, [](S, V v) { return v.connected() ? 1.0 : 0.0; }},
        {"radio", "rssi", T::kUint8, [](S, V) { return 40.0; }},
        {"lighthouse", "bsReceive", T::kUint16,
         [](S s, V) { return static_cast<double>(s.basestations_active()); }},
        {"lighthouse", "bsActive", T::kUint16,
         [](S s, V) { return static_cast<double>(s.basestations_active()); }},
        {"lighthouse", "status", T::kUint8,
         [](S s, V) { return s.basestations_active() != 0 ? 2.0 : 0.0; }},
        // Photodiode 0's raw LH2 sweep angles of stations 0 and 1 (lighthouse_core.c: "x" is
        // the first sweep, "y" the second).
        {"lighthouse", "rawAngle0xlh2", T::kFloat, [](S s, V) { return s.raw_angle(0, 0); }},
        {"lighthouse", "rawAngle0ylh2", T::kFloat, [](S s, V) { return s.raw_angle(0, 1); }},
        {"lighthouse", "rawAngle1xlh2", T::kFloat, [](S s, V) { return s.raw_angle(1, 0); }},
        {"lighthouse", "rawAngle1ylh2", T::kFloat, [](S s, V) { return s.raw_angle(1, 1); }},
        // cfguard's extension: the accelerometer before the 30 Hz low-pass (what the unbalance
        // estimator needs, docs/unbalance.md) and the one-wire deck count.
        {"cfguard", "accRawX", T::kFloat,
         [](S s, V) { return s.imu().acc_raw_mps2().x() / core::kGravityMps2; }},
        {"cfguard", "accRawY", T::kFloat,
         [](S s, V) { return s.imu().acc_raw_mps2().y() / core::kGravityMps2; }},
        {"cfguard", "accRawZ", T::kFloat,
         [](S s, V) { return s.imu().acc_raw_mps2().z() / core::kGravityMps2; }},
        {"cfguard", "decks", T::kUint8, [](S s, V) { return double(s.decks()); }},
    };
    if (const auto& [group, name] = sim.user_counter_toc_name(); !group.empty()) {
        toc.push_back({group.c_str(), name.c_str(), T::kUint32,
                       [](S s, V) { return s.user_counter_value(); }});
    }
    if (!o.extension) {
        // Stock firmware has none of the extension's variables.
        std::erase_if(toc, [](const CrtpVehicle::LogVariable& v) {
            return std::string_view(v.group) == "cfguard";
        });
    }
    return toc;
}

std::vector<CrtpVehicle::Param> make_params(const CrtpVehicleOptions& o) {
    std::vector<CrtpVehicle::Param> p = {
        {"stabilizer", "estimator", kU8, 2.0},   // 2 = Kalman
        {"stabilizer", "controller", kU8, 1.0},  // 1 = PID
        {"stabilizer", "stop", kU8, 0.0},        // non-zero: emergency stop
        {"kalman", "resetEstimation", kU8, 0.0},
        {"commander", "enHighLevel", kU8, 0.0},
        {"hlCommander", "vtoff", kFloat, 0.5},  // takeoff/land with velocity: not run here
        {"hlCommander", "vland", kFloat, 0.5},
        {"hlCommander", "groupmask", kU8, 0.0},  // the groups whose commands this craft runs
        {"crtpsrv", "echoDelay", kU16, 0.0},
        {"pm", "lowVoltage", kFloat, 3.2},
        {"cpu", "flash", kU16 | kReadOnly, 1024.0},
        {"firmware", "revision0", kU32 | kReadOnly, 0.0},
        // One-wire decks in the order the scenario loses them: Lighthouse first attached.
        // Set by the deck drivers at boot (their isInit): a deck lost later still reads 1.
        {"deck", "bcLighthouse4", kU8 | kReadOnly, 0.0,
         [](S s) { return s.scenario().decks >= 1 ? 1.0 : 0.0; }},
        {"deck", "bcFlow2", kU8 | kReadOnly, 0.0,
         [](S s) { return s.scenario().decks >= 2 ? 1.0 : 0.0; }},
    };
    if (o.extension) {
        p.push_back({"cfguard", "ext", kU8 | kReadOnly, double{crtp::kExtensionWithSetpoints}});
        p.push_back({"cfguard", "innovations", kU8, 0.0});  // 1: stream the EKF's innovations
    }
    return p;
}

std::uint32_t log_toc_crc(const std::vector<CrtpVehicle::LogVariable>& toc) {
    return toc_crc(
        toc, [](const CrtpVehicle::LogVariable& v) { return static_cast<std::uint8_t>(v.type); });
}

std::uint32_t param_toc_crc(const std::vector<CrtpVehicle::Param>& params) {
    return toc_crc(params, [](const CrtpVehicle::Param& p) { return p.type; });
}

}  // namespace cfguard::gateway::sim::detail
