// SPDX-License-Identifier: Apache-2.0
// The simulator's text: telemetry and truth lines in the offline commands' input format, and
// the run's summary as JSON.
#include "cfguard/sim/simulator.hpp"

#include <cmath>
#include <optional>
#include <string>

#include "simulator_internal.hpp"

namespace cfguard::gateway::sim {

using detail::emit;

void Simulator::write_truth_header(std::ostream& truth) {
    truth << "t_us,x,y,z,vx,vy,vz,qw,qx,qy,qz,m1,m2,m3,m4,phase,fault\n";
}

void Simulator::write_lines(std::ostream* telemetry, std::ostream* truth) {
    const RigidState& s = quad_.state();
    const Eigen::Vector3d est_pos = ekf_.position();
    const Eigen::Vector3d est_vel = ekf_.velocity_world();
    const Eigen::Vector3d est_rpy = logged_euler_deg(ekf_.attitude());
    const auto t = static_cast<long long>(t_us_);
    const char* v = scenario_.vehicle.c_str();
    const bool flying = this->flying();
    if (telemetry != nullptr) {
        if (tick_ % 2 == 0) {
            const auto& a = imu_.acc_raw_mps2();
            const auto& g = imu_.gyro_dps();
            const auto& m = quad_.pwm();
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"imu","acc":[%.5f,%.5f,%.5f],)"
                 R"("gyro":[%.4f,%.4f,%.4f],"pwm":[%.0f,%.0f,%.0f,%.0f]})"
                 "\n",
                 t, v, a.x(), a.y(), a.z(), g.x(), g.y(), g.z(), m[0], m[1], m[2], m[3]);
        }
        if (tick_ % 10 == 0) {
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"state","vel":[%.5f,%.5f,%.5f],)"
                 R"("pos":[%.5f,%.5f,%.5f],"flying":%s,"tumbled":%s,"thrust":%.0f,)"
                 R"("rpy":[%.3f,%.3f,%.3f]})"
                 "\n",
                 t, v, est_vel.x(), est_vel.y(), est_vel.z(), est_pos.x(), est_pos.y(), est_pos.z(),
                 flying ? "true" : "false", tumble_.tumbled() ? "true" : "false",
                 controller_.thrust(), est_rpy.x(), est_rpy.y(), est_rpy.z());
        }
        if (tick_ % 500 == 0) {
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"decks","count":%d})"
                 "\n",
                 t, v, decks_);
        }
        if (!scenario_.user_counter.empty() && tick_ % 100 == 0) {
            // The user module counts at 10 Hz from boot, up to its stop.
            const auto count = static_cast<long long>(user_counter_value());
            emit(*telemetry,
                 R"({"t_us":%lld,"vehicle":"%s","type":"var","name":"%s","value":%lld})"
                 "\n",
                 t, v, scenario_.user_counter.c_str(), count);
        }
    }
    if (truth != nullptr && tick_ % 10 == 0) {
        const auto& m = quad_.pwm();
        const char* phase = kSupervisorStateNames[static_cast<std::size_t>(supervisor_)].data();
        emit(*truth,
             "%lld,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.6f,%.6f,%.6f,%.6f,%.0f,%.0f,%.0f,%.0f,%s,%s\n",
             t, s.pos_m.x(), s.pos_m.y(), s.pos_m.z(), s.vel_mps.x(), s.vel_mps.y(), s.vel_mps.z(),
             s.att.w(), s.att.x(), s.att.y(), s.att.z(), m[0], m[1], m[2], m[3], phase,
             active_faults_.c_str());
    }
}

namespace {
/// A figure with three decimals, or null when there is none.
std::string json_or_null(const std::optional<double>& v) {
    if (!v) {
        return "null";
    }
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", *v);
    return text;
}
}  // namespace

std::string summary_to_json(const SimSummary& s) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  R"({"vehicle":"%s","flight_s":%.3f,"landed_at_s":%s,"crashed":%s,)"
                  R"("ground_distance_m":%s,"ground_distance_from_loss_m":%s,"touchdown_mps":%s})",
                  s.vehicle.c_str(), s.flight_s, json_or_null(s.landed_at_s).c_str(),
                  s.crashed ? "true" : "false", json_or_null(s.ground_distance_m).c_str(),
                  json_or_null(s.ground_distance_from_loss_m).c_str(),
                  json_or_null(s.touchdown_mps).c_str());
    return buf;
}

}  // namespace cfguard::gateway::sim
