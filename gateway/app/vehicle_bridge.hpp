// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/drag_observer.hpp"
#include "cfguard/core/host_residual.hpp"
#include "cfguard/dds/dds.hpp"
#include "cfguard/session/clock.hpp"
#include "cfguard/session/profile.hpp"
#include "cfguard/session/session.hpp"
#include "cfguard/session/stock_override.hpp"
#include "relay_endpoint.hpp"
#include "ticker.hpp"

namespace cfguard::gateway::app {

/// The 24-bit millisecond log timestamp as a monotonic vehicle time in microseconds: a step
/// back of more than half the range is a wrap (every 4.66 h). A log packet has no checksum, and
/// one corrupted timestamp taken at its word would move the vehicle's clock for every service:
/// hours ahead (every later sample then "in the past"), or back (a reboot). So a timestamp that
/// leaves the timeline, back or more than kMaxStepMs ahead, is believed only when the next one
/// follows on from it, as after a real reboot or a silent link every sample does; until then
/// its sample is dropped. The first timestamp after a reset needs its follower too.
class TimeUnwrapper {
public:
    /// The vehicle time of a sample stamped `ms24`, or nullopt: not believed (yet).
    std::optional<std::int64_t> to_us(std::uint32_t ms24);
    void reset() { last_ms_.reset(), suspect_ms_.reset(); }
    /// A timestamp was believed since the reset: one not believed now is off the timeline.
    [[nodiscard]] bool has_timeline() const { return last_ms_.has_value(); }
    /// [ms] The furthest one sample follows on from the one before: the profile's blocks send
    /// every 2 to 10 ms, so this is ten or more packets lost in a row.
    static constexpr std::int64_t kMaxStepMs = 100;

private:
    std::optional<std::int64_t> last_ms_;     // the timeline's latest, unwrapped
    std::optional<std::int64_t> suspect_ms_;  // a timestamp off the timeline, unwrapped
};

/// Where a bridge's samples go: a DDS writer in the gateway (publish_to), a list in a test.
template <class T>
using Publish = std::function<void(const T&)>;

/// The writer as a Publish (it must outlive the bridge).
template <class T>
Publish<T> publish_to(dds::Writer<T>& w) {
    return [&w](const T& sample) { w.write(sample); };
}

/// The topics every vehicle publishes on, shared by all (DataWriter::write is thread safe).
struct Writers {
    Publish<msg::State> state;
    Publish<msg::InnovationBatch> innovation;
    Publish<msg::ImuBatch> imu;
    Publish<msg::Decks> decks;
    Publish<msg::NamedValues> values;
    Publish<msg::LinkStatus> link;
    Publish<msg::Capability> capability;
    Publish<msg::OverrideAck> ack;
};

/// How a bridge turns its URI into a link: link::open_link in the gateway.
using OpenLink =
    std::function<std::variant<std::unique_ptr<link::Link>, std::string>(std::string_view uri)>;

/// The override as the vehicle's extension wants it (docs/protocol.md), from the DDS command.
crtp::Override to_wire(const msg::OverrideCommand& c, std::uint16_t sequence);

/// One vehicle behind the gateway: its session (connect, the telemetry profile, innovations),
/// the conversion of its log blocks to DDS samples, and the execution of the overrides the
/// arbiter sends for it: the extension's override packet when the vehicle has it; on stock
/// firmware the emergency stop for freefall and, for levelout and descent, the plan's
/// setpoints streamed at 50 Hz (session::StockOverride), released with NOTIFY_SETPOINT_STOP
/// when the arbiter lets go. Run by one thread; overrides arrive from a DDS thread
/// through enqueue().
///
/// Its own thread connects it and, once connected, hands it to the gateway's Ticker, which
/// steps it (takes the packets that arrived, publishes the tick's samples, executes
/// overrides) with every other connected vehicle until the link is lost; then the own thread
/// reconnects. Telemetry waits at most one tick; an override wakes the ticker at once.
class VehicleBridge : public Steppable {
public:
    /// `relay`: the vehicle's CRTP relay, or none. `rule_variables`: the log variables the
    /// lab's user rules read, published by name on the values topic. `clock` times everything
    /// the bridge and its sessions do (it must outlive the bridge); `open` makes their links.
    VehicleBridge(std::string name, std::string uri, session::SessionOptions options,
                  Writers writers, Ticker& ticker, core::DragObserverConfig velocity = {},
                  std::vector<std::string> rule_variables = {},
                  std::unique_ptr<RelayEndpoint> relay = nullptr,
                  const session::Clock& clock = session::machine_clock(),
                  OpenLink open = link::open_link);

    /// Connects, streams and reconnects until `stop`.
    void run(const std::atomic<bool>& stop);
    /// One connection attempt: the session, its telemetry profile, the capability published.
    /// run() calls it; a test calls it and then step(), on its own clock.
    bool connect();
    /// One tick of a connected vehicle (the ticker's): what arrived dispatched and published,
    /// the queued overrides executed, what is due sent. False once the link is lost.
    bool step() override;
    /// A command for this vehicle (from the DDS reader's thread).
    void enqueue(const msg::OverrideCommand& c);

    [[nodiscard]] const std::string& name() const { return name_; }

private:
    /// The telemetry profile from the vehicle's TOC, its blocks started, their variables in
    /// `subscribed`; what is missing logged once per vehicle.
    void build_profile(std::vector<std::string>& subscribed);
    void publish_capability(const std::vector<std::string>& subscribed);
    /// The user rules' variables and, on stock firmware, the liveness variable of each boot
    /// deck that has one (core::kDeckLiveness), each once.
    [[nodiscard]] std::vector<session::WatchedVariable> watched_variables() const;
    /// The logged roll, pitch and yaw as ZYX angles in radians.
    [[nodiscard]] std::array<double, 3> zyx_rad() const;
    [[nodiscard]] double latest(session::Field f) const;  // NaN when the vehicle lacks it
    /// The lighthouse block's raw angles, in core::kLoggedAngles' slot order.
    [[nodiscard]] std::array<double, core::kLoggedAngles> logged_angles() const;
    void on_log(const session::LogSample& s);
    void on_innovations(const crtp::InnovationBatch& b);
    void on_ack(const crtp::OverrideAck& a);
    void on_other(const crtp::Packet& p);  // high-level commander replies
    void execute(const msg::OverrideCommand& c);
    /// The command to the extension under a new wire sequence, kept until acked; none (a
    /// failed ack published) when it could not be sent.
    std::optional<std::uint16_t> send_to_extension(const msg::OverrideCommand& c);
    void resend_unacked();
    void stream_stock();
    void repeat_emergency_stop();
    void publish_link(bool connected);
    /// The relay's client: its packets routed (after this tick's overrides, so none slips
    /// past one), its hold-back ended when the vehicle has landed, what is due sent.
    void serve_relay();
    void attach_relay();
    void flush_innovations();
    void send_velocity_correction();
    void released() override;
    /// The stock host residual of the lighthouse block's sample at t_us, into this tick's batch.
    void predict_angles(std::int64_t t_us, std::uint64_t now_ns);
    void push_innovation(const msg::Innovation& i, std::uint64_t now_ns);
    void publish_ack(const msg::OverrideCommand& c, msg::AckStatus status, const std::string& via,
                     const std::string& detail, std::uint8_t supervisor_state = 255);

    std::string name_;
    std::string uri_;
    session::SessionOptions options_;
    Writers w_;
    const session::Clock& clock_;
    OpenLink open_;
    std::unique_ptr<session::Session> session_;
    TimeUnwrapper vehicle_time_;
    std::uint64_t reconnects_ = 0;
    std::uint64_t last_packet_ns_ = 0;
    std::uint64_t implausible_ = 0;  // log samples dropped as corrupted (LinkStatus.implausible)
    session::Clock::time_point last_link_publish_{};

    // The telemetry profile of this connection and the latest value of each of its fields,
    // merged into each state sample.
    session::TelemetryProfile profile_;
    std::map<std::uint8_t, std::vector<session::Field>> block_fields_;  // by block id
    std::map<std::uint8_t, std::vector<std::string>> watched_blocks_;   // their names, by id
    std::vector<std::string> rule_variables_;
    std::vector<std::uint8_t> state_blocks_;  // the blocks a State is made of, its trigger first
    std::set<std::uint8_t> state_blocks_seen_;
    std::array<double, session::kFieldCount> latest_{};
    std::set<std::string> reported_missing_;  // logged once per vehicle, not per reconnect
    std::uint16_t supervisor_bits_ = 0;
    int tumbled_readings_ = 0;  // supervisor readings in a row with the tumbled bit (to 2)
    std::optional<std::int32_t> deck_count_heard_;      // the last deck count received
    std::optional<std::int32_t> deck_count_published_;  // and the last one repeated
    std::uint16_t stations_fresh_ = 0;  // stations 0/1 whose logged angle moved since the State
    core::LoggedAngleFreshness angle_freshness_;
    bool lighthouse_deck_ = false;     // found at connect
    bool boot_decks_pending_ = false;  // stock firmware: publish the boot decks once
    msg::ImuBatch imu_batch_;
    msg::InnovationBatch innovation_batch_;  // this tick's updates
    // Stock firmware: the sweep channel predicted here from the logged angles (built at connect
    // from the Lighthouse memory's stations 0 and 1; none without them).
    std::optional<core::HostResidualStream> host_residual_;
    std::vector<core::HostSweepUpdate> host_updates_;

    Ticker& ticker_;
    std::mutex mutex_;
    std::condition_variable released_cv_;
    bool stepped_ = false;  // under mutex_: the ticker holds this vehicle
    std::deque<msg::OverrideCommand> queue_;
    std::optional<std::uint32_t> last_executed_seq_;
    std::optional<core::Action> last_sent_action_;
    std::optional<session::StockOverride> stock_;  // streaming on stock firmware
    // A stock freefall's emergency stop, sent again every 20 ms until `until`: it is one
    // unacknowledged packet that a lossy link can drop, and the firmware takes it any number
    // of times.
    struct EmergencyStopRepeat {
        session::Clock::time_point next;
        session::Clock::time_point until;
    };
    std::optional<EmergencyStopRepeat> estop_;
    float altitude_m_ = 0.0f;  // the latest state sample's z
    struct Pending {
        msg::OverrideCommand command;
        std::uint16_t wire_sequence;
        session::Clock::time_point sent;
        int attempts;
        std::uint64_t sent_ns;
    };
    std::map<std::uint16_t, Pending> unacked_;
    std::uint16_t next_wire_sequence_ = 1;

    // The velocity correction of a running plan while positions are lost (docs/arbiter.md):
    // fed by this vehicle's IMU, state and innovation stream; sent as override setpoints
    // (extension revision 2) at 20 Hz.
    core::DragVelocityObserver velocity_;
    std::unique_ptr<RelayEndpoint> relay_;
    bool relay_client_told_ = false;  // its attach was logged, its leave is still to be
    session::Relay::Out relay_out_;
    bool hold_seen_flying_ = false;  // the vehicle flew during the relay's hold-back
    std::int64_t last_log_t_us_ = 0;
    struct Running {
        std::uint16_t wire_sequence;
        core::PlanCorrector correction;
    };
    std::optional<Running> running_;
    session::Clock::time_point next_correction_{};
};

}  // namespace cfguard::gateway::app
