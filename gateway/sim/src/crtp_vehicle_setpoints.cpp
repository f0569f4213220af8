// SPDX-License-Identifier: Apache-2.0
// The commander ports (reference §6.2): CRTP setpoints as the simulated controller's.
#include "crtp_vehicle_internal.hpp"

#include <cmath>

namespace cfguard::gateway::sim {

using namespace detail;

namespace {

double heading_deg(const Eigen::Quaterniond& q) {
    return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()),
                      1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z())) *
           kRad2Deg;
}

// Roll and pitch absolute (x/y disabled) with a yaw rate: what the angle setpoints share.
ControlSetpoint attitude_setpoint(double roll_deg, double pitch_deg, double yaw_rate_dps) {
    ControlSetpoint c;
    c.x = c.y = ControlSetpoint::Mode::kDisable;
    c.roll_deg = roll_deg;
    c.pitch_deg = pitch_deg;
    c.yaw_rate_dps = yaw_rate_dps;
    return c;
}

}  // namespace

std::optional<ControlSetpoint> control_setpoint(const crtp::Setpoint& s, double yaw_deg) {
    using Mode = ControlSetpoint::Mode;
    using crtp::SetpointType;
    ControlSetpoint c;
    if (std::holds_alternative<crtp::StopSetpoint>(s)) {
        c.motors_off = true;
        return c;
    }
    if (const auto* f = std::get_if<crtp::FourFloatSetpoint>(&s)) {
        const auto& v = f->v;
        switch (f->type) {
            case SetpointType::kVelocityWorld:
            case SetpointType::kVelocityWorldLegacy:
                c.x = c.y = c.z = Mode::kVelocity;
                c.vel_mps = {v[0], v[1], v[2]};
                c.yaw_rate_dps = v[3];
                return c;
            case SetpointType::kZDistance:
            case SetpointType::kZDistanceLegacy:
                c = attitude_setpoint(v[0], v[1], v[2]);
                c.z = Mode::kAbs;
                c.pos_m.z() = v[3];
                return c;
            case SetpointType::kAltHold:
                c = attitude_setpoint(v[0], v[1], v[2]);
                c.z = Mode::kVelocity;
                c.vel_mps.z() = v[3];
                return c;
            case SetpointType::kHover:
            case SetpointType::kHoverLegacy: {
                // Body-frame velocities, turned into the world frame by the heading.
                const double yaw = yaw_deg * std::numbers::pi / 180.0;
                c.x = c.y = Mode::kVelocity;
                c.vel_mps.x() = std::cos(yaw) * v[0] - std::sin(yaw) * v[1];
                c.vel_mps.y() = std::sin(yaw) * v[0] + std::cos(yaw) * v[1];
                c.yaw_rate_dps = v[2];
                c.z = Mode::kAbs;
                c.pos_m.z() = v[3];
                return c;
            }
            case SetpointType::kPosition:
                c.pos_m = {v[0], v[1], v[2]};
                c.yaw_deg = v[3];
                return c;
            default:
                return std::nullopt;
        }
    }
    if (const auto* f = std::get_if<crtp::FullStateSetpoint>(&s)) {
        for (int i = 0; i < 3; ++i) {
            c.pos_m[i] = f->pos_mm[static_cast<std::size_t>(i)] / 1000.0;
            c.vel_mps[i] = f->vel_mmps[static_cast<std::size_t>(i)] / 1000.0;
        }
        const auto& q = f->quat_xyzw;
        c.yaw_deg = heading_deg(Eigen::Quaterniond(q[3], q[0], q[1], q[2]));
        return c;
    }
    if (const auto* m = std::get_if<crtp::ManualSetpoint>(&s); m != nullptr && !m->rate_mode) {
        return control_setpoint(crtp::RpytSetpoint{m->roll, m->pitch, m->yawrate, m->thrust});
    }
    return std::nullopt;
}

std::optional<ControlSetpoint> control_setpoint(const crtp::RpytSetpoint& s) {
    if (s.thrust == 0) {
        ControlSetpoint off;
        off.motors_off = true;  // the legacy commander's idle: thrust 0 resets the controller
        return off;
    }
    ControlSetpoint c = attitude_setpoint(s.roll, s.pitch, s.yawrate);
    c.z_raw = true;
    c.raw_thrust = s.thrust;
    return c;
}

void CrtpVehicle::on_setpoint(const Packet& p) {
    if (p.port() == static_cast<std::uint8_t>(Port::kGenericSetpoint) && p.channel() == 1) {
        if (!p.payload().empty() && p.payload()[0] == 0x00) {
            sim_.release_setpoint();  // NOTIFY_SETPOINT_STOP
        } else {
            refuse();
        }
        return;
    }
    std::optional<ControlSetpoint> c;
    if (p.port() == static_cast<std::uint8_t>(Port::kCommander)) {
        const auto r = crtp::decode_rpyt(p);
        if (const auto* s = std::get_if<crtp::RpytSetpoint>(&r)) {
            c = control_setpoint(*s);
        }
    } else {
        const auto r = crtp::decode_setpoint(p);
        if (const auto* s = std::get_if<crtp::Setpoint>(&r)) {
            c = control_setpoint(*s, heading_deg(sim_.ekf().attitude()));
        } else if (std::get<crtp::Error>(r) == crtp::Error::kUnknownCommand) {
            // The firmware zeroes the setpoint before decoding: an unknown type is a stop.
            ControlSetpoint stop;
            stop.motors_off = true;
            c = stop;
        }
    }
    if (!c) {
        refuse();
        return;
    }
    ++stats_.setpoints;
    sim_.command_setpoint(*c);
}

}  // namespace cfguard::gateway::sim
