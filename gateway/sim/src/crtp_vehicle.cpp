// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/crtp_vehicle.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string_view>

namespace cfguard::gateway::sim {

using crtp::ByteReader;
using crtp::ByteWriter;
using crtp::LogType;
using crtp::Packet;
using crtp::Port;

namespace {

constexpr double kRad2Deg = 180.0 / std::numbers::pi;
constexpr std::uint8_t kEnoent = 2;
constexpr std::uint8_t kE2big = 7;
constexpr std::uint8_t kEnoexec = 8;
constexpr std::uint8_t kEnomem = 12;
constexpr std::uint8_t kEexist = 17;
constexpr std::uint8_t kReadOnly = 0x40;
constexpr std::size_t kMaxBlockBytes = 26;  // 30 minus block id and 24-bit timestamp
constexpr std::int64_t kInnovationFlushMs = 20;
constexpr std::int64_t kEstopWatchdogMs = 1000;

// Param type bytes (reference §4).
constexpr std::uint8_t kU8 = 0x08;
constexpr std::uint8_t kU16 = 0x09;
constexpr std::uint8_t kU32 = 0x0A;
constexpr std::uint8_t kFloat = 0x06;

Packet reply(Port port, std::uint8_t channel, const ByteWriter& w) {
    return std::get<Packet>(w.packet(port, channel));  // every reply here is well under 30 bytes
}

Packet reply(Port port, std::uint8_t channel, std::initializer_list<std::uint8_t> bytes) {
    ByteWriter w;
    for (const auto b : bytes) {
        w.u8(b);
    }
    return reply(port, channel, w);
}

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

using S = const Simulator&;
using V = const CrtpVehicle&;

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

}  // namespace

CrtpVehicle::CrtpVehicle(Simulator& sim, CrtpVehicleOptions options)
    : sim_(sim),
      options_(options),
      log_toc_(make_log_toc(options, sim)),
      params_(make_params(options)),
      log_crc_(toc_crc(log_toc_,
                       [](const LogVariable& v) { return static_cast<std::uint8_t>(v.type); })),
      param_crc_(toc_crc(params_, [](const Param& p) { return p.type; })) {
    options_.protocol_version = std::clamp(options_.protocol_version, 8, 12);
    // The decks at boot, in the order the deck params list them (vid 0xBC, pid from the
    // firmware's deck drivers: lighthouse4 0x10, flow2 0x0F).
    const std::array<crtp::DeckMemory, 2> kDecks{
        {{0, 0xBC, 0x10, "bcLighthouse4", "C"}, {0, 0xBC, 0x0F, "bcFlow2", "A"}}};
    for (int i = 0; i < std::min<int>(sim_.decks(), static_cast<int>(kDecks.size())); ++i) {
        deck_memories_.push_back(crtp::encode_deck_memory(kDecks[static_cast<std::size_t>(i)]));
    }
    // The firmware registers its Lighthouse memory with the Lighthouse deck (lighthouseCoreInit),
    // CONFIG_DECK_LIGHTHOUSE_MAX_N_BS stations (4 by default), those it was given valid.
    if (sim_.decks() >= 1) {
        constexpr std::size_t kStations = 4;
        lighthouse_geometry_.resize(kStations, crtp::encode_lighthouse_geometry({}));
        lighthouse_calibration_.resize(kStations, crtp::encode_lighthouse_calibration({}));
        for (std::size_t b = 0; b < sim_.stations().size(); ++b) {
            const core::BaseStation& bs = sim_.stations()[b];
            crtp::LighthouseGeometry g;
            for (int i = 0; i < 3; ++i) {
                g.origin[static_cast<std::size_t>(i)] = static_cast<float>(bs.pos_m[i]);
                for (int j = 0; j < 3; ++j) {
                    g.rotation[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
                        static_cast<float>(bs.rot(i, j));
                }
            }
            g.valid = true;
            lighthouse_geometry_[b] = crtp::encode_lighthouse_geometry(g);
            crtp::LighthouseCalibration c;
            for (std::size_t s = 0; s < 2; ++s) {
                c.sweep[s].phase = static_cast<float>(bs.calib[s].phase);
                c.sweep[s].tilt = static_cast<float>(bs.calib[s].tilt);
                c.sweep[s].gibmag = static_cast<float>(bs.calib[s].gibmag);
                c.sweep[s].gibphase = static_cast<float>(bs.calib[s].gibphase);
            }
            c.uid = 0x5117B500u + static_cast<std::uint32_t>(b);
            c.valid = true;
            lighthouse_calibration_[b] = crtp::encode_lighthouse_calibration(c);
        }
    }
}

std::int64_t CrtpVehicle::now_ms() const { return sim_.t_us() / 1000; }

std::optional<double> CrtpVehicle::param(const std::string& full_name) const {
    for (std::size_t i = 0; i < params_.size(); ++i) {
        if (std::string(params_[i].group) + "." + params_[i].name == full_name) {
            return param_value(i);
        }
    }
    return std::nullopt;
}

double CrtpVehicle::param_value(std::size_t id) const {
    const Param& p = params_[id];
    return p.get != nullptr ? p.get(sim_) : p.value;
}

void CrtpVehicle::set_param(std::size_t id, double value) {
    Param& p = params_[id];
    p.value = value;
    const std::string_view group = p.group;
    const std::string_view name = p.name;
    if (group == "stabilizer" && name == "stop" && value != 0.0) {
        sim_.emergency_stop();
    }
    if (group == "cfguard" && name == "innovations" && value == 0.0) {
        pending_innovations_.clear();
    }
}

void CrtpVehicle::receive(const Packet& p, std::vector<Packet>& out) {
    ++stats_.received;
    connected_ = true;
    last_rx_ms_ = now_ms();
    switch (static_cast<Port>(p.port())) {
        case Port::kLink:
            on_link(p, out);
            return;
        case Port::kPlatform:
            if (p.channel() == crtp::kAppChannel) {
                on_app(p, out);
            } else {
                on_platform(p, out);
            }
            return;
        case Port::kLog:
            if (p.channel() == 0) {
                on_log_toc(p, out);
            } else if (p.channel() == 1) {
                on_log_control(p, out);
            } else {
                refuse();  // the data channel only goes to the host
            }
            return;
        case Port::kParam:
            if (p.channel() == 3) {
                on_param_misc(p, out);
            } else {
                on_param(p, out);
            }
            return;
        case Port::kMemory:
            on_memory(p, out);
            return;
        case Port::kSupervisor:
            if (options_.protocol_version >= 12) {
                on_supervisor(p, out);
            } else {
                refuse();
            }
            return;
        case Port::kLocalization:
            on_localization(p);
            return;
        case Port::kHighLevel:
            on_high_level(p, out);
            return;
        case Port::kCommander:
        case Port::kGenericSetpoint:
            on_setpoint(p);
            return;
        case Port::kConsole:
            refuse();
            return;
    }
    refuse();  // a port the firmware does not have
}

void CrtpVehicle::on_link(const Packet& p, std::vector<Packet>& out) {
    switch (p.channel()) {
        case 0:  // echo, cflib's 10 Hz latency ping among others
            out.push_back(p.with_link_bits(0));
            return;
        case 1: {  // source: "Bitcraze Crazyflie" padded to 30 bytes
            ByteWriter w;
            constexpr std::string_view kSource = "Bitcraze Crazyflie";
            w.bytes({reinterpret_cast<const std::uint8_t*>(kSource.data()), kSource.size()});
            while (w.data().size() < Packet::kMaxPayload) {
                w.u8(0);
            }
            out.push_back(reply(Port::kLink, 1, w));
            return;
        }
        case 2:
            return;  // sink
        default:
            // Null packet: a one-byte 0xFF is cflib's scan probe, answered so a scan lists us.
            if (p.payload().empty()) {
                out.push_back(std::get<Packet>(Packet::parse(std::array<std::uint8_t, 1>{0xFF})));
            }
            return;
    }
}

void CrtpVehicle::on_platform(const Packet& p, std::vector<Packet>& out) {
    const auto b = p.payload();
    if (b.empty()) {
        refuse();
        return;
    }
    if (p.channel() == 1) {
        ByteWriter w;
        w.u8(b[0]);
        std::string_view text;
        switch (b[0]) {
            case 0x00:
                w.u32(static_cast<std::uint32_t>(options_.protocol_version));
                out.push_back(reply(Port::kPlatform, 1, w));
                return;
            case 0x01:
                text = "2026.08 +cfguard-sim";
                break;
            case 0x02:
                text = "CF2.1";
                break;
            default:
                refuse();
                return;
        }
        w.bytes({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
        out.push_back(reply(Port::kPlatform, 1, w));
        return;
    }
    if (p.channel() != 0) {
        refuse();
        return;
    }
    const std::uint16_t bits = sim_.supervisor_bits();
    switch (b[0]) {
        case 0x01:  // deprecated arm: the simulator auto-arms, so only the current state succeeds
            if (b.size() == 2) {
                const bool armed = (bits & crtp::supervisor_info::kIsArmed) != 0;
                out.push_back(
                    reply(Port::kPlatform, 0,
                          {0x01, static_cast<std::uint8_t>((b[1] != 0) == armed), armed}));
                return;
            }
            break;
        case 0x02:  // deprecated recover: nothing to recover unless crashed, which is final here
            if (b.size() == 1) {
                const bool crashed = (bits & crtp::supervisor_info::kIsCrashed) != 0;
                out.push_back(reply(Port::kPlatform, 0,
                                    {0x02, static_cast<std::uint8_t>(!crashed), !crashed}));
                return;
            }
            break;
        case 0x03:  // user notification LED: a 0-byte reply
            if (b.size() == 2) {
                out.push_back(reply(Port::kPlatform, 0, {}));
                return;
            }
            break;
        default:
            break;
    }
    refuse();
}

void CrtpVehicle::on_log_toc(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (cmd == 0x03 && r.remaining() == 0) {
        out.push_back(crtp::toc_info_reply(crtp::TocInfo{
            static_cast<std::uint16_t>(log_toc_.size()), log_crc_,
            static_cast<std::uint8_t>(kMaxBlocks), static_cast<std::uint8_t>(kMaxOps)}));
        return;
    }
    const auto id = cmd == 0x02 ? r.u16() : std::nullopt;
    if (!id || r.remaining() != 0) {
        refuse();  // v1 TOC commands are gone in 2026.04+ firmware, as here
        return;
    }
    if (*id >= log_toc_.size()) {
        out.push_back(crtp::toc_item_absent(Port::kLog));
    } else {
        const LogVariable& v = log_toc_[*id];
        out.push_back(std::get<Packet>(crtp::toc_item_reply(
            Port::kLog, *id, static_cast<std::uint8_t>(v.type), v.group, v.name)));
    }
}

void CrtpVehicle::on_memory(const Packet& p, std::vector<Packet>& out) {
    // The one-wire deck memories, then the Lighthouse memory (reference §5): count, info, reads.
    const std::size_t lighthouse_id = deck_memories_.size();
    const std::size_t count = lighthouse_id + (lighthouse_geometry_.empty() ? 0 : 1);
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (p.channel() == 0 && cmd == 0x01 && r.remaining() == 0) {
        out.push_back(reply(Port::kMemory, 0, {0x01, static_cast<std::uint8_t>(count)}));
        return;
    }
    if (p.channel() == 0 && cmd == 0x02) {
        const auto id = r.u8();
        if (!id || r.remaining() != 0 || *id >= count) {
            refuse();
            return;
        }
        const bool lighthouse = *id == lighthouse_id;
        ByteWriter w;
        w.u8(0x02);
        w.u8(*id);
        w.u8(lighthouse ? crtp::kMemTypeLighthouse : crtp::kMemTypeOneWire);
        // handleMemGetSize: the calibration pages' start and the calibrations themselves.
        w.u32(lighthouse ? static_cast<std::uint32_t>(crtp::kLighthouseCalibrationAddress +
                                                      lighthouse_calibration_.size() *
                                                          crtp::kLighthouseCalibrationSize)
                         : static_cast<std::uint32_t>(crtp::kDeckMemorySize));
        w.u32(lighthouse ? 0 : 0xBC000000u + *id);  // a one-wire EEPROM's serial, low word
        w.u32(0);
        out.push_back(reply(Port::kMemory, 0, w));
        return;
    }
    if (p.channel() == 1) {
        const auto id = cmd;
        const auto address = r.u32();
        const auto length = r.u8();
        if (!id || !address || !length || r.remaining() != 0 || *id >= count) {
            refuse();
            return;
        }
        const auto data = *id == lighthouse_id ? lighthouse_read(*address, *length)
                                               : deck_read(*id, *address, *length);
        ByteWriter w;
        w.u8(*id);
        w.u32(*address);
        if (!data) {
            w.u8(5);  // EIO, as crtp_mem.c answers a read its handler refuses
        } else {
            w.u8(0);
            w.bytes(*data);
        }
        out.push_back(reply(Port::kMemory, 1, w));
        return;
    }
    refuse();
}

std::optional<std::span<const std::uint8_t>> CrtpVehicle::deck_read(std::uint8_t id,
                                                                    std::uint32_t address,
                                                                    std::uint8_t length) const {
    if (length > crtp::kMemReadMax || address + length > crtp::kDeckMemorySize) {
        return std::nullopt;
    }
    return std::span<const std::uint8_t>(deck_memories_[id]).subspan(address, length);
}

std::optional<std::span<const std::uint8_t>> CrtpVehicle::lighthouse_read(
    std::uint32_t address, std::uint8_t length) const {
    // handleMemRead: a page per station; a read must stay inside its page's struct.
    const bool calibration = address >= crtp::kLighthouseCalibrationAddress;
    const std::uint32_t offset =
        calibration ? address - crtp::kLighthouseCalibrationAddress : address;
    const std::size_t index = offset / crtp::kLighthousePage;
    const std::size_t in_page = offset % crtp::kLighthousePage;
    const std::size_t size =
        calibration ? crtp::kLighthouseCalibrationSize : crtp::kLighthouseGeometrySize;
    if (length > crtp::kMemReadMax || index >= lighthouse_geometry_.size() ||
        in_page + length > size) {
        return std::nullopt;
    }
    const std::span<const std::uint8_t> page =
        calibration ? std::span<const std::uint8_t>(lighthouse_calibration_[index])
                    : std::span<const std::uint8_t>(lighthouse_geometry_[index]);
    return page.subspan(in_page, length);
}

bool CrtpVehicle::add_variables(Block& b, ByteReader& r, std::uint8_t& error) {
    Block next = b;
    while (r.remaining() > 0) {
        const auto type = r.u8();
        const auto id = r.u16();
        if (!type || !id) {
            error = kEnoent;  // a truncated variable
            return false;
        }
        const std::size_t size = crtp::log_type_size(*type & 0x0F);
        if (*id >= log_toc_.size() || size == 0) {
            error = kEnoent;  // raw-memory variables (0xFFFF) are not simulated
            return false;
        }
        next.vars.push_back(*id);
        next.fetch.push_back(static_cast<LogType>(*type & 0x0F));
        next.bytes += size;
    }
    if (next.bytes > kMaxBlockBytes) {
        error = kE2big;
        return false;
    }
    std::size_t ops = 0;
    for (const auto& [id, block] : blocks_) {
        ops += block.vars.size();
    }
    if (ops - b.vars.size() + next.vars.size() > kMaxOps) {
        error = kEnomem;
        return false;
    }
    b = std::move(next);
    return true;
}

void CrtpVehicle::reset_log() { blocks_.clear(); }

void CrtpVehicle::on_log_control(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (!cmd) {
        refuse();
        return;
    }
    if (*cmd == 0x05) {  // RESET
        reset_log();
        out.push_back(reply(Port::kLog, 1, {0x05, 0x00, 0x00}));
        return;
    }
    const auto id = r.u8();
    if (!id) {
        refuse();
        return;
    }
    const auto answer = [&](std::uint8_t result) {
        out.push_back(reply(Port::kLog, 1, {*cmd, *id, result}));
    };
    const auto found = blocks_.find(*id);
    switch (*cmd) {
        case 0x06: {  // CREATE_BLOCK_V2
            if (found != blocks_.end()) {
                answer(kEexist);
                return;
            }
            if (blocks_.size() >= kMaxBlocks) {
                answer(kEnomem);
                return;
            }
            Block b;
            std::uint8_t error = 0;
            if (!add_variables(b, r, error)) {
                answer(error);
                return;
            }
            blocks_[*id] = std::move(b);
            answer(0);
            return;
        }
        case 0x07: {  // APPEND_BLOCK_V2
            if (found == blocks_.end()) {
                answer(kEnoent);
                return;
            }
            std::uint8_t error = 0;
            answer(add_variables(found->second, r, error) ? 0 : error);
            return;
        }
        case 0x02:  // DELETE_BLOCK
            if (r.remaining() != 0) {
                break;
            }
            if (found == blocks_.end()) {
                answer(kEnoent);
                return;
            }
            blocks_.erase(found);
            answer(0);
            return;
        case 0x03:    // START_BLOCK, period in 10 ms units
        case 0x08: {  // START_BLOCK_V2, period in ms
            const std::optional<std::uint32_t> period =
                *cmd == 0x03
                    ? (r.remaining() == 1 ? std::optional<std::uint32_t>(*r.u8() * 10u)
                                          : std::nullopt)
                    : (r.remaining() == 2 ? std::optional<std::uint32_t>(*r.u16()) : std::nullopt);
            if (!period) {
                break;
            }
            if (found == blocks_.end()) {
                answer(kEnoent);
                return;
            }
            found->second.period_ms = *period;
            found->second.running = true;
            // The firmware's timer: the first sample one period after the start (period 0:
            // the one sample at the next tick).
            found->second.next_due_ms = now_ms() + *period;
            answer(0);
            return;
        }
        case 0x04:  // STOP_BLOCK
            if (r.remaining() != 0) {
                break;
            }
            if (found == blocks_.end()) {
                answer(kEnoent);
                return;
            }
            found->second.running = false;
            answer(0);
            return;
        default:
            answer(kEnoexec);  // v1 CREATE/APPEND are gone in 2026.04+ firmware
            return;
    }
    refuse();
}

void CrtpVehicle::on_param(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    if (p.channel() == 0) {
        const auto cmd = r.u8();
        if (cmd == 0x03 && r.remaining() == 0) {
            out.push_back(crtp::param_toc_info_reply(
                crtp::ParamTocInfo{static_cast<std::uint16_t>(params_.size()), param_crc_}));
            return;
        }
        const auto id = cmd == 0x02 ? r.u16() : std::nullopt;
        if (!id || r.remaining() != 0) {
            refuse();
            return;
        }
        if (*id >= params_.size()) {
            out.push_back(crtp::toc_item_absent(Port::kParam));
        } else {
            out.push_back(std::get<Packet>(crtp::toc_item_reply(
                Port::kParam, *id, params_[*id].type, params_[*id].group, params_[*id].name)));
        }
        return;
    }
    const auto id = r.u16();
    if (!id) {
        refuse();
        return;
    }
    ByteWriter w;
    w.u16(*id);
    if (*id >= params_.size()) {
        if (p.channel() == 1 && r.remaining() != 0) {
            refuse();
            return;
        }
        w.u8(kEnoent);
        out.push_back(reply(Port::kParam, p.channel(), w));
        return;
    }
    const crtp::ParamType type{params_[*id].type};
    if (p.channel() == 1) {  // READ
        if (r.remaining() != 0) {
            refuse();
            return;
        }
        w.u8(0);
        crtp::write_param_value(w, type, param_value(*id));
        out.push_back(reply(Port::kParam, 1, w));
        return;
    }
    // WRITE: a read-only param never answers (reference §4); a value of the wrong size is
    // refused in the same way, so a confused client cannot take silence for success.
    const auto value = crtp::read_param_value(r, type);
    if (type.read_only() || !value || r.remaining() != 0) {
        refuse();
        return;
    }
    set_param(*id, *value);
    out.push_back(p.with_link_bits(0));
}

void CrtpVehicle::on_param_misc(const Packet& p, std::vector<Packet>& out) {
    ByteReader r(p.payload());
    const auto cmd = r.u8();
    if (cmd == 0x00) {  // SET_BY_NAME
        const auto group = r.cstring();
        const auto name = group ? r.cstring() : std::nullopt;
        const auto type = name ? r.u8() : std::nullopt;
        if (!type) {
            refuse();
            return;
        }
        std::uint8_t result = kEnoent;
        for (std::size_t i = 0; i < params_.size(); ++i) {
            if (*group != params_[i].group || *name != params_[i].name) {
                continue;
            }
            const crtp::ParamType t{params_[i].type};
            const auto value = crtp::read_param_value(r, t);
            if (t.read_only()) {
                result = 13;  // EACCES
            } else if ((*type & 0x0F) != (t.code & 0x0F) || !value || r.remaining() != 0) {
                result = 22;  // EINVAL: type mismatch
            } else {
                set_param(i, *value);
                result = 0;
            }
            break;
        }
        ByteWriter w;
        w.u8(0x00);
        w.bytes({reinterpret_cast<const std::uint8_t*>(group->data()), group->size() + 1});
        w.bytes({reinterpret_cast<const std::uint8_t*>(name->data()), name->size() + 1});
        w.u8(result);
        out.push_back(reply(Port::kParam, 3, w));
        return;
    }
    if (cmd == 0x07 || cmd == 0x02) {  // GET_EXTENDED_TYPE v2 / v1: nothing here is persistent
        const auto id = r.u16();
        if (!id || r.remaining() != 0) {
            refuse();
            return;
        }
        ByteWriter w;
        w.u8(*cmd);
        w.u16(*id);
        if (*cmd == 0x07) {
            w.u8(*id < params_.size() ? 0 : kEnoent);
        }
        w.u8(0);
        out.push_back(reply(Port::kParam, 3, w));
        return;
    }
    refuse();
}

void CrtpVehicle::on_supervisor(const Packet& p, std::vector<Packet>& out) {
    const auto b = p.payload();
    if (b.empty()) {
        refuse();
        return;
    }
    const std::uint16_t bits = sim_.supervisor_bits();
    const auto cmd = static_cast<std::uint8_t>(b[0] | 0x80);
    if (p.channel() == 0) {
        if (b.size() != 1 || b[0] < 0x01 || b[0] > 0x0C) {
            refuse();
            return;
        }
        if (b[0] == 0x0C) {
            ByteWriter w;
            w.u8(cmd);
            w.u16(bits);
            out.push_back(reply(Port::kSupervisor, 0, w));
        } else {
            // 0x01 canBeArmed ... 0x0B HL disabled: bit (cmd - 1) of the bitfield.
            out.push_back(reply(Port::kSupervisor, 0,
                                {cmd, static_cast<std::uint8_t>((bits >> (b[0] - 1)) & 1u)}));
        }
        return;
    }
    if (p.channel() != 1) {
        refuse();
        return;
    }
    switch (b[0]) {
        case 0x01:
            if (b.size() == 2) {
                const bool armed = (bits & crtp::supervisor_info::kIsArmed) != 0;
                out.push_back(reply(Port::kSupervisor, 1,
                                    {cmd, static_cast<std::uint8_t>((b[1] != 0) == armed), armed}));
                return;
            }
            break;
        case 0x02:
            if (b.size() == 1) {
                const bool crashed = (bits & crtp::supervisor_info::kIsCrashed) != 0;
                out.push_back(reply(Port::kSupervisor, 1,
                                    {cmd, static_cast<std::uint8_t>(!crashed), !crashed}));
                return;
            }
            break;
        case 0x03:
            if (b.size() == 1) {
                sim_.emergency_stop();
                return;
            }
            break;
        case 0x04:
            if (b.size() == 1) {
                estop_watchdog_ms_ = now_ms();
                return;
            }
            break;
        default:
            break;
    }
    refuse();
}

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

void CrtpVehicle::on_high_level(const Packet& p, std::vector<Packet>& out) {
    if (p.channel() != 0 || p.payload().empty()) {
        refuse();
        return;
    }
    std::uint8_t result = 8;  // ENOEXEC: a command this planner does not run
    const auto decoded = crtp::decode_hl_command(p);
    if (const auto* c = std::get_if<crtp::HlCommand>(&decoded)) {
        // The craft runs group 0 and the groups of its mask (reference §6.4); others are
        // answered OK and ignored.
        const auto mask = static_cast<unsigned>(param("hlCommander.groupmask").value_or(0.0));
        if (c->group != 0 && (c->group & mask) == 0) {
            result = 0;
        } else {
            HlRequest r;
            using K = crtp::HlCommand::Kind;
            r.kind = c->kind == K::kTakeoff ? HlRequest::Kind::kTakeoff
                     : c->kind == K::kLand  ? HlRequest::Kind::kLand
                     : c->kind == K::kGoTo  ? HlRequest::Kind::kGoTo
                                            : HlRequest::Kind::kStop;
            r.target_m = {c->x, c->y, c->z};
            if (!c->use_current_yaw) {
                r.yaw_deg = c->yaw_rad * 180.0 / std::numbers::pi;
            }
            r.relative = c->relative;
            r.duration_s = c->duration_s;
            result = sim_.high_level(r);
        }
    } else if (std::get<crtp::Error>(decoded) != crtp::Error::kUnknownCommand) {
        refuse();  // malformed: nothing the planner could read
        return;
    }
    const auto& b = p.payload();
    out.push_back(reply(Port::kHighLevel, 0,
                        {b[0], b.size() > 1 ? b[1] : std::uint8_t{0},
                         b.size() > 2 ? b[2] : std::uint8_t{0}, result}));
}

void CrtpVehicle::on_localization(const Packet& p) {
    if (p.channel() != 1 || p.payload().size() != 1) {
        return;  // external positions are accepted and not used: Lighthouse is the only source
    }
    if (p.payload()[0] == 3) {
        sim_.emergency_stop();
    } else if (p.payload()[0] == 4) {
        estop_watchdog_ms_ = now_ms();
    } else {
        refuse();
    }
}

void CrtpVehicle::on_app(const Packet& p, std::vector<Packet>& out) {
    if (!options_.extension) {
        refuse();  // stock firmware has no app on this channel
        return;
    }
    if (p.payload().size() > 1 &&
        p.payload()[1] == static_cast<std::uint8_t>(crtp::AppMessage::kOverrideSetpoints)) {
        const auto s = crtp::decode_override_setpoints(p);
        const auto* o = std::get_if<crtp::OverrideSetpoints>(&s);
        if (o == nullptr) {
            refuse();
            return;
        }
        // Only for the override running now (a late packet for an older one is dropped).
        if (running_override_ == o->sequence) {
            sim_.retarget_override(o->levelout, o->descent);
            ++stats_.override_setpoints;
        }
        return;
    }
    const auto decoded = crtp::decode_override(p);
    if (const auto* e = std::get_if<crtp::Error>(&decoded)) {
        static_cast<void>(e);
        refuse();
        return;
    }
    const crtp::Override& o = std::get<crtp::Override>(decoded);
    ++stats_.overrides;
    crtp::AckStatus status = crtp::AckStatus::kRejected;
    if (o.action == core::Action::kNone || o.action == core::Action::kAlert) {
        status = crtp::AckStatus::kDelivered;  // nothing for the supervisor to do
    } else {
        // The packet carries the setpoints, not where a raw thrust came from.
        core::EmergencyPlan plan{o.levelout_timeout_ms, o.descent_timeout_ms, o.levelout, o.descent,
                                 std::nullopt};
        if (sim_.command_override(o.action, crtp::wire_reason_kind(o.reason), plan)) {
            status = crtp::AckStatus::kDelivered;
            running_override_ = o.sequence;
        }
    }
    out.push_back(crtp::encode_override_ack(
        {o.sequence, status, static_cast<std::uint8_t>(sim_.supervisor_state())}));
}

void CrtpVehicle::tick(std::vector<Packet>& out) {
    const std::int64_t t = now_ms();
    if (connected_ && t - last_rx_ms_ > kLinkTimeoutMs) {
        // The firmware's log subsystem resets itself when the link goes quiet (reference §1.4).
        connected_ = false;
        reset_log();
        pending_innovations_.clear();
        ++stats_.link_resets;
    }
    if (estop_watchdog_ms_ && t - *estop_watchdog_ms_ > kEstopWatchdogMs) {
        sim_.emergency_stop();
        estop_watchdog_ms_.reset();
    }
    for (auto& [id, block] : blocks_) {
        if (!block.running || t < block.next_due_ms) {
            continue;
        }
        std::vector<double> values;
        values.reserve(block.vars.size());
        for (const std::uint16_t v : block.vars) {
            values.push_back(log_toc_[v].get(sim_, *this));
        }
        const auto packet = crtp::encode_log_data(id, static_cast<std::uint32_t>(t) & 0xFFFFFFu,
                                                  block.fetch, values);
        if (const auto* pk = std::get_if<Packet>(&packet)) {
            out.push_back(*pk);
            ++stats_.log_packets;
        }
        if (block.period_ms == 0) {
            block.running = false;  // period 0: one sample
        } else {
            block.next_due_ms += block.period_ms;
            if (block.next_due_ms <= t) {
                block.next_due_ms = t + block.period_ms;  // fell behind: no burst to catch up
            }
        }
    }
    const auto innovations = param("cfguard.innovations");
    if (!connected_ || !innovations || *innovations == 0.0) {
        return;
    }
    for (const UpdateRecord& u : sim_.updates()) {
        crtp::InnovationSample s{};
        s.channel = u.channel == UpdateRecord::Channel::kSweep ? crtp::WireChannel::kSweep
                                                               : crtp::WireChannel::kHeading;
        s.sensor = static_cast<std::uint8_t>(u.sensor);
        s.basestation = static_cast<std::uint8_t>(u.basestation);
        s.accepted = true;
        s.t_ms = static_cast<std::uint32_t>(t);
        s.nis =
            u.variance > 0.0 ? static_cast<float>(u.innovation * u.innovation / u.variance) : 0.0f;
        pending_innovations_.push_back(s);
    }
    // Full batches at once; a partial one when its oldest update has waited kInnovationFlushMs.
    while (
        pending_innovations_.size() >= crtp::kInnovationsPerPacket ||
        (!pending_innovations_.empty() &&
         t - static_cast<std::int64_t>(pending_innovations_.front().t_ms) >= kInnovationFlushMs)) {
        const std::size_t n = std::min(pending_innovations_.size(), crtp::kInnovationsPerPacket);
        crtp::InnovationBatch batch;
        batch.samples.assign(pending_innovations_.begin(),
                             pending_innovations_.begin() + static_cast<std::ptrdiff_t>(n));
        pending_innovations_.erase(pending_innovations_.begin(),
                                   pending_innovations_.begin() + static_cast<std::ptrdiff_t>(n));
        const auto packet = crtp::encode_innovations(batch);
        if (const auto* pk = std::get_if<Packet>(&packet)) {
            out.push_back(*pk);
            ++stats_.innovation_packets;
        }
    }
}

}  // namespace cfguard::gateway::sim
