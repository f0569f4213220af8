// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/fleet_correlator.hpp"
#include "cfguard/core/room_maker.hpp"
#include "cfguard/dds/dds.hpp"

namespace cfguard::svc {

/// The arbiter on the DDS messages, without a participant (the node has it): fault events, states
/// and lost detectors in, override commands (and detector_lost fault events) out. One ArbiterBank
/// for every vehicle.
class ArbiterAdapter {
public:
    ArbiterAdapter(const core::ArbiterConfig& config, std::string source, bool shadow,
                   const core::FleetConfig& fleet = {}, const core::RoomConfig& room = {});

    /// A detector's fault event; decided at the vehicle's latest known time (a fault cannot be
    /// older than what the arbiter already decided on). It is also evidence for the fleet's
    /// common causes, heard at host time `now_ns`: a cause raised, grown or cleared gives a
    /// fleet fault and, for each vehicle it covers, a fault event of its kind, decided at once
    /// (take_fleet() hands both out).
    void on_fault(const msg::FaultEvent& f, std::vector<msg::OverrideCommand>& out,
                  std::uint64_t now_ns = dds::now_ns());
    /// The fleet's holds that ended by host time `now_ns` (the node's timer).
    void advance_fleet(std::vector<msg::OverrideCommand>& out,
                       std::uint64_t now_ns = dds::now_ns());
    /// What the fleet's common causes raised or cleared since the last call: the fault events
    /// for the vehicles covered (with others_hold on, fleet_hold for the flying ones not
    /// covered; and the make_room events of neighbours told to hold or released) and the fleet
    /// faults, to publish.
    void take_fleet(std::vector<msg::FaultEvent>& faults, std::vector<msg::FleetFault>& fleet);

    /// A vehicle's link status (cfguard/telemetry/link), published by `gateway` (its
    /// participant's name), at host time `now_ns`: with the fleet's `links` on, a flying
    /// vehicle's link that was up and is reported down is evidence (link_lost) of its radio's
    /// radio_down; up again clears it. Any status clears a silence's evidence. A landed vehicle
    /// switched off is no evidence.
    void on_link(const msg::LinkStatus& l, const std::string& gateway,
                 std::vector<msg::OverrideCommand>& out, std::uint64_t now_ns = dds::now_ns());
    /// The link reader's deadline passed without a status of `vehicle` (its gateway gone, hung
    /// or cut off): evidence (link_silent) of gateway_down, on the gateway of its last status.
    void on_link_silence(const std::string& vehicle, bool silent,
                         std::vector<msg::OverrideCommand>& out,
                         std::uint64_t now_ns = dds::now_ns());
    /// A vehicle's state. With make_room on, it also moves the neighbours: a vehicle falling by
    /// its arbiter's decision makes those within the radius of its path raise make_room (a
    /// fault event of their own, detector "fleet", channel the falling vehicle), cleared when it
    /// has settled; a vehicle flying into a falling one's path raises it too.
    void on_state(const msg::State& s, std::vector<msg::OverrideCommand>& out);
    /// A fault from the durable history read at start-up: kept (the latest per vehicle and
    /// kind) and applied right after the vehicle's first state, once the arbiter knows whether
    /// it flies, so a restarted arbiter keeps the action its predecessor decided. A
    /// predecessor's make_room (the node passes its own) holds on until the room's next
    /// decision: if no falling vehicle holds the neighbour within the settle time of its first
    /// state, it is cleared and the neighbour released. A predecessor's fleet_hold likewise,
    /// if no cause holds the vehicle within a window and a hold of host time of its first state.
    void recover(const msg::FaultEvent& f);
    /// A detector service's heartbeat stopped (lost) or came back, for the vehicles it covered.
    void on_detector(const std::string& service, const std::vector<std::string>& vehicles,
                     bool lost, std::vector<msg::FaultEvent>& faults,
                     std::vector<msg::OverrideCommand>& out);

    /// An operator's request (cfguard/operator/request): land raises operator_land, stop
    /// operator_stop, as the arbiter's own fault events with the operator as their cause
    /// (detector "operator", channel: who asked), decided at the vehicle's latest known time
    /// like any fault; release clears both. A vehicle never heard of, or a request that changes
    /// nothing, gives nothing, and `refused` (when given) says why.
    void on_operator(const msg::OperatorRequest& r, std::vector<msg::FaultEvent>& faults,
                     std::vector<msg::OverrideCommand>& out, std::string* refused = nullptr);

    [[nodiscard]] const core::ArbiterBank& bank() const { return bank_; }

private:
    void emit(const std::vector<core::ArbiterBank::Output>& outputs,
              std::vector<msg::OverrideCommand>& out);
    void on_fleet(const core::FleetChange& c, std::vector<msg::OverrideCommand>& out);
    void on_room(const core::RoomChange& c, std::vector<msg::OverrideCommand>& out);
    /// A fault event of the arbiter's own: its source, the vehicle's latest time and the
    /// vehicle's next sequence number.
    msg::FaultEvent own_fault(const std::string& vehicle, std::string_view kind,
                              const char* detector, std::string_view channel, bool active,
                              std::uint64_t detected_ns);
    /// A fleet cause's fault event of `kind` (its own, or fleet_hold) for `vehicle`, published;
    /// decided when the first cause of the kind covers it or the last clears.
    void fleet_event(const std::string& vehicle, const std::string& kind,
                     const std::string& subject, bool active, double covered, std::uint64_t t_ns,
                     std::vector<msg::OverrideCommand>& out);
    /// A make_room fault event of the arbiter's own for `neighbour`, published and decided.
    void room_event(const std::string& neighbour, const std::string& falling, bool hold,
                    double distance_m, std::vector<msg::OverrideCommand>& out);

    core::ArbiterBank bank_;
    std::string source_;
    bool shadow_;
    std::map<std::string, std::int64_t> last_t_us_;
    std::map<std::string, std::map<std::string, msg::FaultEvent>>
        causes_;  // vehicle → kind → event
    std::map<std::string, std::uint32_t> last_seq_;
    std::map<std::string, std::uint64_t> fault_seq_;      // its own fault events, per vehicle
    std::set<std::pair<std::string, std::string>> lost_;  // (service, vehicle)
    std::map<std::string, std::array<bool, 2>> operator_active_;  // vehicle → land, stop
    std::map<std::string, std::map<std::string, msg::FaultEvent>> recovered_;
    std::vector<core::ArbiterBank::Output> scratch_;
    core::FleetCorrelator fleet_;
    int fleet_min_vehicles_;
    bool fleet_links_;
    bool others_hold_;
    std::int64_t fleet_hold_us_;  // [us] a window and a hold: how long a cause takes to form
    std::map<std::pair<std::string, std::string>, std::uint64_t> fleet_seq_;  // kind, subject
    std::map<std::pair<std::string, std::string>, std::set<std::string>>
        fleet_raised_;  // (vehicle, kind) → the subjects of the causes covering it
    std::vector<msg::FaultEvent> fleet_faults_;  // not yet taken
    std::vector<msg::FleetFault> fleet_out_;
    struct Link {
        std::string radio;           // of the latest status
        std::string gateway;         // that published the latest status
        std::string lost_radio;      // the radio of the link_lost raised; empty: none
        std::string silent_gateway;  // the gateway of the link_silent raised; empty: none
        bool was_up = false;
    };
    /// Raises (`lost`) a vehicle's link evidence of `kind` on `subject`, or clears it on the
    /// subject it was raised on (`raised`, kept here).
    void link_evidence(const std::string& vehicle, core::FaultKind kind, const std::string& subject,
                       std::string& raised, bool lost, std::vector<msg::OverrideCommand>& out,
                       std::uint64_t now_ns);
    /// One step of the correlator (it appends its changes to the vector given), then each
    /// change published and decided.
    template <class Step>
    void step_fleet(Step&& step, std::vector<msg::OverrideCommand>& out);
    std::map<std::string, Link> links_;
    core::RoomMaker room_;
    std::set<std::string> room_held_;  // the neighbours whose make_room is raised
    struct RecoveredHold {
        std::int64_t until_us;  // cleared then unless held again
        std::string held_for;   // what it held for: the falling vehicle, the cause's subject
    };
    std::map<std::string, RecoveredHold> room_recovered_;   // a predecessor's, vehicle time
    std::map<std::string, RecoveredHold> fleet_recovered_;  // a predecessor's, host time
};

/// The radio a link URI goes through, what its vehicles share, read by the gateway's own
/// parse_uri: "radio://0" for a Crazyradio (radio://0/80/2M/E7E7E7E701; a dongle named by its
/// serial, radio://SERIAL), "udp://127.0.0.1" for a UDP link (the host, not the port: a
/// simulator serves every vehicle). A URI it does not parse (usb://0) is its own radio.
std::string link_radio(std::string_view uri);

/// Override sequence numbers stay increasing across arbiter restarts: the 10 ms tick of the
/// host clock, or one more than the last when decisions come faster.
std::uint32_t next_sequence(std::uint32_t last, std::uint64_t now_ns);

/// The DDS form of a decision.
msg::OverrideCommand to_command(const std::string& vehicle, std::int64_t t_us,
                                const core::Decision& d);

}  // namespace cfguard::svc
