// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "cfguard/core/crc32.hpp"
#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/crtp/packet.hpp"
#include "cfguard/crtp/setpoint.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::gateway::sim {

struct CrtpVehicleOptions {
    /// What the platform port reports, 8..12. Below 12 the supervisor port stays silent and
    /// the emergency stop comes through the localization port, as on older firmware.
    int protocol_version = 12;
    /// cfguard's supervisor extension (docs/protocol.md): overrides and the innovation stream
    /// on the app channel, advertised by the read-only param `cfguard.ext`.
    bool extension = true;
};

struct CrtpVehicleStats {
    std::uint64_t received = 0;
    std::uint64_t refused = 0;  // malformed or unknown requests: counted, never answered wrongly
    std::uint64_t log_packets = 0;
    std::uint64_t innovation_packets = 0;
    std::uint64_t overrides = 0;
    std::uint64_t override_setpoints = 0;  // accepted for the running override
    std::uint64_t link_resets = 0;         // log blocks dropped after 1 s without traffic
    std::uint64_t setpoints = 0;           // CRTP commander setpoints flown (ports 3 and 7)
};

/// A CRTP commander setpoint as the simulated controller's (reference §6.2): the four-float
/// types, position, fullState (position with velocity feed-forward), manual and legacy RPYT
/// (angles with a raw thrust), stop (motors off). nullopt for what this simulator does not fly
/// (cppmEmu, manual in rate mode).
std::optional<ControlSetpoint> control_setpoint(const crtp::Setpoint& s, double yaw_deg);
std::optional<ControlSetpoint> control_setpoint(const crtp::RpytSetpoint& s);

/// The firmware side of CRTP for one simulated Crazyflie: answers every request a client sends
/// (reference §1-§6, the sequence of §2) from the simulator's state, streams the log blocks a
/// client creates at their periods and, with the extension, the EKF's innovations and executes
/// overrides. No I/O: packets in through receive(), out through the vectors, so the same object
/// serves a UDP socket, an in-memory link or a test.
class CrtpVehicle {
public:
    /// A log TOC variable: a value of the simulator's state in the firmware's units.
    struct LogVariable {
        const char* group;
        const char* name;
        crtp::LogType type;
        double (*get)(const Simulator& sim, const CrtpVehicle& self);
    };
    /// A param: a stored value, or (read-only ones) a value of the simulator's state.
    struct Param {
        const char* group;
        const char* name;
        std::uint8_t type;  // the TOC type byte (reference §4), 0x40 = read-only
        double value;
        double (*get)(const Simulator& sim) = nullptr;
    };

    explicit CrtpVehicle(Simulator& sim, CrtpVehicleOptions options = {});

    /// One packet from the client at the simulator's current time; replies go to `out`.
    void receive(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    /// After each simulator step: due log blocks, innovation batches, watchdogs.
    void tick(std::vector<crtp::Packet>& out);

    [[nodiscard]] const CrtpVehicleStats& stats() const { return stats_; }
    [[nodiscard]] const std::vector<LogVariable>& log_toc() const { return log_toc_; }
    [[nodiscard]] const std::vector<Param>& params() const { return params_; }
    [[nodiscard]] std::uint32_t log_crc() const { return log_crc_; }
    [[nodiscard]] std::uint32_t param_crc() const { return param_crc_; }
    [[nodiscard]] bool connected() const { return connected_; }
    /// The value of a param by "group.name" (tests, the serve status line).
    [[nodiscard]] std::optional<double> param(const std::string& full_name) const;

    static constexpr std::size_t kMaxBlocks = 16;
    static constexpr std::size_t kMaxOps = 128;
    static constexpr std::int64_t kLinkTimeoutMs = 1000;

private:
    struct Block {
        std::vector<std::uint16_t> vars;
        std::vector<crtp::LogType> fetch;
        std::size_t bytes = 0;
        std::uint32_t period_ms = 0;
        bool running = false;
        std::int64_t next_due_ms = 0;
    };

    [[nodiscard]] std::int64_t now_ms() const;
    void on_link(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_platform(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_log_toc(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_memory(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    /// A read of a deck memory or of the Lighthouse memory; nullopt where the firmware's
    /// handler refuses it (EIO).
    std::optional<std::span<const std::uint8_t>> deck_read(std::uint8_t id, std::uint32_t address,
                                                           std::uint8_t length) const;
    std::optional<std::span<const std::uint8_t>> lighthouse_read(std::uint32_t address,
                                                                 std::uint8_t length) const;
    void on_log_control(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_param(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_param_misc(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_supervisor(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_localization(const crtp::Packet& p);
    void on_high_level(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void on_setpoint(const crtp::Packet& p);
    void on_app(const crtp::Packet& p, std::vector<crtp::Packet>& out);
    void set_param(std::size_t id, double value);
    [[nodiscard]] double param_value(std::size_t id) const;
    bool add_variables(Block& b, crtp::ByteReader& r, std::uint8_t& error);
    void reset_log();
    void refuse() { ++stats_.refused; }

    Simulator& sim_;
    CrtpVehicleOptions options_;
    std::vector<LogVariable> log_toc_;
    std::vector<Param> params_;
    std::uint32_t log_crc_ = 0;
    std::uint32_t param_crc_ = 0;
    std::map<std::uint8_t, Block> blocks_;
    /// The one-wire deck EEPROMs the firmware enumerated at boot (they stay listed when a deck
    /// comes loose in flight, as on the firmware).
    std::vector<std::array<std::uint8_t, crtp::kDeckMemorySize>> deck_memories_;
    /// With a Lighthouse deck, the Lighthouse memory (id: after the deck memories) as the
    /// firmware's default build holds it: 4 stations' geometry and calibration pages.
    std::vector<std::array<std::uint8_t, crtp::kLighthouseGeometrySize>> lighthouse_geometry_;
    std::vector<std::array<std::uint8_t, crtp::kLighthouseCalibrationSize>> lighthouse_calibration_;
    std::vector<crtp::InnovationSample> pending_innovations_;
    bool connected_ = false;
    std::int64_t last_rx_ms_ = 0;
    std::optional<std::int64_t> estop_watchdog_ms_;
    std::optional<std::uint16_t> running_override_;  // wire sequence of the override it runs
    CrtpVehicleStats stats_;
};

using core::crc32;  // the TOC CRCs' (cfguard/core/crc32.hpp)

}  // namespace cfguard::gateway::sim
