// SPDX-License-Identifier: Apache-2.0
#pragma once

// What the dashboard knows of the lab, on the DDS messages and without a participant: every
// vehicle's card (the state a page draws), the recent events, and the messages a page is sent.
// Host time is passed in. Not thread safe: the node calls it under one lock, which is also what
// keeps a page's snapshot and the events after it in order.

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "cfguard/dds/dds.hpp"

namespace cfguard::dash {

/// How a message travels to a page (client_queue.hpp): an event is numbered, never dropped and
/// never reordered; a bulk message replaces the one of its stream a page has not been sent yet.
enum class Lane : std::uint8_t { kEvent, kBulk };

/// One message for every page, serialized once. `stream` names a bulk message's decimation
/// stream ("state/cf1"); empty for events. A message of a DDS topic also names the topic and
/// keeps its sample's JSON alone (`payload`, what a Foxglove client is sent) and the host time
/// it was received.
struct Message {
    Lane lane = Lane::kEvent;
    std::string stream;
    std::shared_ptr<const std::string> text;
    const char* topic = nullptr;
    std::shared_ptr<const std::string> payload;
    std::int64_t t_ns = 0;
};

/// The firmware supervisor's state as one word for a person, from its bits (reference §6.6):
/// crashed, locked, tumbled, flying, armed, ready (can fly), checks passed (can be armed), not
/// ready; the first that applies, in that order.
std::string_view supervisor_phase(std::uint16_t bits);

struct FleetViewConfig {
    std::size_t recent_events = 256;           // events a late page is sent, oldest dropped first
    std::int64_t nis_window_ns = 100'000'000;  // [ns] > 0: sweep NIS points a message carries
    /// [ns] >= 0: a vehicle's state is serialized for the pages at most this often (its card
    /// keeps the last one sent; its age of telemetry counts every sample)
    std::int64_t state_interval_ns = 50'000'000;
    /// [us] > 0: the sweep NIS sent is the largest of each bin this long (vehicle time), from
    /// the bin's first update: 400 updates a second would be more than a page draws
    std::int64_t nis_bin_us = 20'000;
};

class FleetView {
public:
    explicit FleetView(FleetViewConfig config = {});

    // Each appends the messages for every page to `out`. `now_ns` is host time.
    void on_state(const msg::State& s, std::int64_t now_ns, std::vector<Message>& out);
    void on_innovation(const msg::InnovationBatch& b, std::int64_t now_ns,
                       std::vector<Message>& out);
    void on_link(const msg::LinkStatus& l, std::int64_t now_ns, std::vector<Message>& out);
    /// The link reader's deadline: what `cfguard watch` prints as SILENT.
    void on_silence(const std::string& vehicle, bool silent, std::vector<Message>& out);
    void on_capability(const msg::Capability& c, std::vector<Message>& out);
    void on_fault(const msg::FaultEvent& f, std::int64_t now_ns, std::vector<Message>& out);
    void on_override(const msg::OverrideCommand& c, std::int64_t now_ns, std::vector<Message>& out);
    void on_ack(const msg::OverrideAck& a, std::int64_t now_ns, std::vector<Message>& out);
    void on_unbalance(const msg::UnbalanceHealth& h, std::int64_t now_ns,
                      std::vector<Message>& out);
    /// The residual detector's CUSUM g against h per channel (cfguard/health/residual).
    void on_residual(const msg::ResidualHealth& h, std::int64_t now_ns, std::vector<Message>& out);

    /// What a page is sent first: every card (with each vehicle's age of telemetry at `now_ns`),
    /// the recent events in order, and the sequence number of the last event, after which the
    /// page's events follow.
    [[nodiscard]] std::string snapshot(std::int64_t now_ns) const;
    [[nodiscard]] std::uint64_t last_seq() const { return seq_; }
    [[nodiscard]] std::vector<std::string> vehicles() const;
    [[nodiscard]] bool knows(const std::string& vehicle) const { return cards_.count(vehicle) > 0; }

private:
    struct Card {
        nlohmann::json json = nlohmann::json::object();
        std::int64_t last_state_ns = 0;
        std::int64_t state_sent_ns = 0;
        std::vector<std::pair<std::int64_t, float>> nis;  // sweep NIS bins not yet sent
        std::int64_t nis_sent_ns = 0;
    };
    Card& card(const std::string& vehicle);
    /// `now_ns` and `topic` for a message of a DDS topic; 0 and nullptr for the dashboard's own.
    void event(const std::string& type, const std::string& vehicle, const nlohmann::json& data,
               std::vector<Message>& out, const char* topic = nullptr, std::int64_t now_ns = 0);
    static void bulk(const std::string& type, const std::string& vehicle,
                     const nlohmann::json& data, std::vector<Message>& out,
                     const char* topic = nullptr, std::int64_t now_ns = 0);

    FleetViewConfig config_;
    std::map<std::string, Card> cards_;
    std::deque<std::shared_ptr<const std::string>> recent_;
    std::uint64_t seq_ = 0;
};

}  // namespace cfguard::dash
