// SPDX-License-Identifier: Apache-2.0
// VehicleBridge: connecting (the session, the telemetry profile, the capability record), the
// relay, the link status, and the step the ticker runs. Telemetry to DDS: bridge_telemetry.cpp;
// overrides executed and acked: bridge_overrides.cpp.
#include "vehicle_bridge.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <limits>
#include <thread>

#include "cfguard/core/deck_monitor.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::gateway::app {

using namespace std::chrono_literals;

namespace {

constexpr auto kLinkPublishPeriod = 500ms;
// A vehicle answers a request within a few ms on a good link; later replies wait for a tick.
constexpr auto kRelayReplyWindow = 5ms;
namespace info = crtp::supervisor_info;

// A base station as the vehicle's Lighthouse memory holds it, in the sweep model's terms
// (the memory's rotation rows are the rotor-to-world matrix's, as in the geometry files).
core::BaseStation base_station(const session::LighthouseStation& s) {
    core::BaseStation bs;
    for (int i = 0; i < 3; ++i) {
        const auto r = static_cast<std::size_t>(i);
        bs.pos_m[i] = s.geometry.origin[r];
        for (int j = 0; j < 3; ++j) {
            bs.rot(i, j) = s.geometry.rotation[r][static_cast<std::size_t>(j)];
        }
    }
    for (std::size_t k = 0; k < 2 && s.calibration; ++k) {
        const auto& c = s.calibration->sweep[k];
        bs.calib[k] = {c.phase, c.tilt, c.gibmag, c.gibphase};
    }
    return bs;
}

}  // namespace

VehicleBridge::VehicleBridge(std::string name, std::string uri, session::SessionOptions options,
                             Writers writers, Ticker& ticker, core::DragObserverConfig velocity,
                             std::vector<std::string> rule_variables,
                             std::unique_ptr<RelayEndpoint> relay, const session::Clock& clock,
                             OpenLink open)
    : name_(std::move(name)),
      uri_(std::move(uri)),
      options_(std::move(options)),
      w_(std::move(writers)),
      clock_(clock),
      open_(std::move(open)),
      ticker_(ticker),
      velocity_(velocity),
      relay_(std::move(relay)) {
    imu_batch_.vehicle(name_);
    innovation_batch_.vehicle(name_);
    rule_variables_ = std::move(rule_variables);
}

std::vector<session::WatchedVariable> VehicleBridge::watched_variables() const {
    std::vector<session::WatchedVariable> w;
    const auto add = [&w](std::string_view variable, std::uint8_t consumer) {
        const auto known =
            std::find_if(w.begin(), w.end(), [&](const auto& x) { return x.variable == variable; });
        if (known != w.end()) {
            known->consumers |= consumer;
        } else {
            w.push_back({std::string(variable), consumer});
        }
    };
    for (const auto& v : rule_variables_) {
        add(v, session::kUserRules);
    }
    // The extension counts its decks live; stock firmware only at boot.
    if (session_->info().extension == 0) {
        std::vector<std::string> decks = session_->info().decks;
        for (const auto& m : session_->info().deck_memories) {
            decks.push_back(m.name);
        }
        for (const auto& d : core::kDeckLiveness) {
            if (std::find(decks.begin(), decks.end(), d.deck) != decks.end()) {
                add(d.variable, session::kDeck);
            }
        }
    }
    return w;
}

void VehicleBridge::enqueue(const msg::OverrideCommand& c) {
    {
        std::lock_guard lock(mutex_);
        queue_.push_back(c);
    }
    ticker_.wake();
}

bool VehicleBridge::connect() {
    auto opened = open_(uri_);
    if (auto* e = std::get_if<std::string>(&opened)) {
        spdlog::error("{}: {}", name_, *e);
        return false;
    }
    session_ = std::make_unique<session::Session>(
        std::move(std::get<std::unique_ptr<link::Link>>(opened)), options_, clock_);
    if (auto e = session_->connect()) {
        spdlog::warn("{}: {}: {}", name_, uri_, *e);
        return false;
    }
    const bool ext = session_->info().extension > 0;
    const std::uint64_t unanswered = session_->stats().unanswered;  // of the connect sequence
    std::vector<std::string> subscribed;
    build_profile(subscribed);
    if (ext) {
        if (auto e = session_->subscribe_innovations()) {
            spdlog::warn("{}: no innovation stream: {}", name_, *e);
        }
    } else {
        spdlog::warn(
            "{}: stock firmware (no cfguard.ext): no innovation stream; overrides are flown by "
            "streaming setpoints from here, so they need the link",
            name_);
    }
    // A request lost on every attempt leaves a block or the innovation stream unset: detectors
    // blind until the next connect. A lossy link costs a connect more, not coverage. (The
    // connect sequence's own losses fail it, or are memories it reports as unread.)
    if (const auto n = session_->stats().unanswered - unanswered; n > 0) {
        spdlog::warn(
            "{}: {} request(s) unanswered while setting up its telemetry (a lossy link); "
            "connecting again",
            name_, n);
        return false;
    }
    publish_capability(subscribed);
    if (auto w = session_->budget_warning()) {
        spdlog::warn("{}: {}", name_, *w);
    }
    session_->on_log = [this](const session::LogSample& s) { on_log(s); };
    session_->on_innovations = [this](const crtp::InnovationBatch& b) { on_innovations(b); };
    session_->on_ack = [this](const crtp::OverrideAck& a) { on_ack(a); };
    session_->on_other = [this](const crtp::Packet& p) { on_other(p); };
    session_->intercept = [this](const crtp::Packet& p) {
        return relay_ && relay_->relay().claim(p, relay_out_);
    };
    vehicle_time_.reset();
    // Stock firmware has no deck count in its logs: the decks found at boot, published once
    // with the first state sample's time (deck.bc* params are only set at boot).
    boot_decks_pending_ = !ext;
    last_sent_action_.reset();  // a rebooted vehicle runs nothing; a running one refuses twice
    stock_.reset();
    running_.reset();
    velocity_.reset();  // the clock may have restarted
    last_log_t_us_ = 0;
    tumbled_readings_ = 0;
    deck_count_heard_.reset();
    deck_count_published_.reset();
    const std::string decks = session_->info().deck_names();
    spdlog::info("{}: connected to {} ({} firmware {}, protocol {}{}; decks: {})", name_, uri_,
                 session_->info().device.empty() ? "unnamed device" : session_->info().device,
                 session_->info().firmware, session_->info().protocol_version,
                 ext ? ", cfguard extension v" + std::to_string(session_->info().extension) : "",
                 decks.empty() ? "none" : decks);
    attach_relay();
    return true;
}

void VehicleBridge::attach_relay() {
    if (!relay_) {
        return;
    }
    // What the client sent while the vehicle was away is stale: a setpoint of seconds ago.
    for (const auto& a : relay_->take()) {
        relay_->relay().from_client(a.packet, a.at, relay_out_);  // counted, not forwarded
    }
    session::RelayVehicle v;
    v.log_toc = session_->log_toc();
    v.param_toc = session_->param_toc();
    v.gateway_blocks = session_->block_ids();
    v.gateway_pps = session_->downlink_pps();
    v.budget_pps = options_.downlink_budget_pps;
    relay_->relay().attach(std::move(v), relay_out_);
    spdlog::info("{}: relay on udp port {} for the lab's own clients", name_, relay_->port());
}

void VehicleBridge::serve_relay() {
    if (!relay_) {
        return;
    }
    session::Relay& r = relay_->relay();
    if (r.holding()) {
        // The action ended when the vehicle, having flown, is down.
        if ((supervisor_bits_ & info::kIsFlying) != 0) {
            hold_seen_flying_ = true;
        } else if (hold_seen_flying_) {
            r.release(relay_out_);
            spdlog::info("{}: landed; the relay's client may command it again", name_);
        }
    }
    for (const auto& a : relay_->take()) {
        r.from_client(a.packet, a.at, relay_out_);
    }
    if (!relay_out_.to_vehicle.empty()) {
        ticker_.hurry(kRelayReplyWindow);  // its reply leaves at once, not a tick later
    }
    for (const auto& p : relay_out_.to_vehicle) {
        session_->send(p);
    }
    relay_out_.to_vehicle.clear();
    relay_->send(relay_out_.to_client);
}

void VehicleBridge::build_profile(std::vector<std::string>& subscribed) {
    profile_ = session::telemetry_profile(session_->log_toc(), session_->info().extension > 0);
    latest_.fill(0.0);  // nothing of the last connection; 0 until a field's first sample
    // The stock residual predicts the angles of stations 0 and 1 with their geometry and
    // calibration (the firmware, too, uses a station's sweeps only with its calibration):
    // without either station its block is not asked for.
    host_residual_.reset();
    if (profile_.has(session::Field::kAngle0Sweep0)) {
        std::array<std::optional<core::BaseStation>, 2> first_two;
        for (const auto& b : session_->info().lighthouse) {
            if (b.id < 2 && b.calibration) {
                first_two[static_cast<std::size_t>(b.id)] = base_station(b);
            }
        }
        const auto block = std::find_if(
            profile_.blocks.begin(), profile_.blocks.end(), [](const session::ProfileBlock& b) {
                return std::find(b.fields.begin(), b.fields.end(), session::Field::kAngle0Sweep0) !=
                       b.fields.end();
            });
        if (first_two[0] || first_two[1]) {
            core::HostResidualStreamConfig c;
            c.log_period_s = block->spec.period_ms / 1000.0;  // the angles' own block
            host_residual_.emplace(first_two, c);
        } else {
            const std::string why =
                session_->info().has_lighthouse_deck()
                    ? "neither base station 0 nor 1 has a geometry and calibration in the "
                      "Lighthouse memory"
                    : "no Lighthouse deck";
            const std::size_t before = profile_.missing.size();
            session::drop_stock_residual(profile_, why);
            for (std::size_t i = before; i < profile_.missing.size(); ++i) {
                reported_missing_.insert(profile_.missing[i].variable);  // said once, here
            }
            spdlog::warn("{}: {}: no residual (stock firmware logs the angles of those two only)",
                         name_, why);
        }
    }
    session::add_watched(
        profile_, session_->log_toc(), watched_variables(), options_.downlink_budget_pps,
        session_->info().extension > 0 ? session::Session::kInnovationStreamPps : 0.0);
    block_fields_.clear();
    watched_blocks_.clear();
    state_blocks_.clear();
    state_blocks_seen_.clear();
    for (const auto& b : profile_.blocks) {
        const auto added = session_->add_block(b.spec);
        if (const auto* e = std::get_if<std::string>(&added)) {
            // The vehicle's refusal blinds what the block carries, not the whole vehicle.
            for (std::size_t i = 0; i < b.fields.size(); ++i) {
                if (!b.watched()) {
                    profile_.present[static_cast<std::size_t>(b.fields[i])] = false;
                }
                profile_.missing.push_back({b.spec.variables[i], b.consumers[i], "refused: " + *e});
            }
            spdlog::error("{}: log block {}: {}", name_, b.spec.name, *e);
            continue;
        }
        const std::uint8_t id = std::get<std::uint8_t>(added);
        block_fields_[id] = b.fields;
        if (b.watched()) {
            watched_blocks_[id] = b.spec.variables;
        }
        if (b.spec.name == "state" || b.spec.name == "attitude") {
            state_blocks_.push_back(id);  // the first: a State sample per sample of it
        }
        subscribed.insert(subscribed.end(), b.spec.variables.begin(), b.spec.variables.end());
    }
    // The vehicle holds 16 blocks and 128 variables in all (log.c): what a relay client has left.
    spdlog::info("{}: logging {} variables in {} blocks", name_, subscribed.size(),
                 session_->block_ids().size());
    for (const auto& m : profile_.missing) {
        if (reported_missing_.insert(m.variable).second) {
            spdlog::warn("{}: no log variable {} ({}): {} go without it", name_, m.variable, m.why,
                         session::consumer_names(m.consumers));
        }
    }
    lighthouse_deck_ = session_->info().has_lighthouse_deck();
    if (lighthouse_deck_) {
        const auto& stations = session_->info().lighthouse;
        spdlog::info(
            "{}: {} base stations in its Lighthouse memory ({} calibrated)", name_, stations.size(),
            std::count_if(
                stations.begin(), stations.end(),
                [](const session::LighthouseStation& b) { return b.calibration.has_value(); }));
    }
    for (const auto& e : session_->info().memory_errors) {
        spdlog::warn("{}: {}", name_, e);
    }
}

void VehicleBridge::publish_capability(const std::vector<std::string>& subscribed) {
    const auto& info = session_->info();
    msg::Capability c;
    c.vehicle(name_);
    wire::put(c.uri(), uri_);
    wire::put(c.firmware(), info.firmware);
    wire::put(c.device(), info.device);
    c.protocol_version(info.protocol_version);
    c.extension(info.extension);
    wire::put(c.decks(), info.deck_names());
    const auto names = [](const auto& from, auto&& name_of) {
        std::vector<msg::LogVariableName> out;
        for (const auto& x : from) {
            if (out.size() == 32) {
                break;  // the IDL's bound; the profile has 28 variables at most
            }
            msg::LogVariableName n;
            wire::put(n.name(), name_of(x));
            out.push_back(std::move(n));
        }
        return out;
    };
    c.subscribed(names(subscribed, [](const std::string& v) { return v; }));
    c.missing(
        names(profile_.missing, [](const session::MissingVariable& m) { return m.variable; }));
    std::vector<msg::DetectorCoverage> detectors;
    for (const auto& d : session::coverage(profile_, info.extension)) {
        msg::DetectorCoverage x;
        x.name(std::string(d.name));
        x.coverage(d.coverage == session::Coverage::kLive      ? msg::COVERAGE_LIVE
                   : d.coverage == session::Coverage::kPartial ? msg::COVERAGE_PARTIAL
                                                               : msg::COVERAGE_NONE);
        wire::put(x.detail(), d.detail);
        detectors.push_back(std::move(x));
    }
    c.detectors(std::move(detectors));
    c.log_packets_per_s(static_cast<float>(session_->log_load_pps()));
    c.connected_ns(clock_.stamp_ns());
    w_.capability(c);
}

void VehicleBridge::publish_link(bool connected) {
    msg::LinkStatus l;
    l.vehicle(name_);
    wire::put(l.uri(), uri_);
    l.connected(connected);
    l.reconnects(reconnects_);
    l.last_packet_ns(last_packet_ns_);
    l.quality(-1.0f);
    l.rssi_dbm(std::numeric_limits<float>::quiet_NaN());
    if (session_) {
        l.quality(static_cast<float>(session_->link_quality().value_or(-1.0)));
        if (const auto rssi = session_->link_rssi_dbm()) {
            l.rssi_dbm(static_cast<float>(*rssi));
        }
        const auto counts = session_->link_stats();
        l.packets_up(counts.sent);
        l.packets_down(counts.received);
        if (const auto air = session_->link_air_stats()) {
            l.radio_exchanges(air->exchanges);
            l.radio_lost(air->lost);
            l.radio_retries(air->retries);
        }
        l.protocol_version(session_->info().protocol_version);
        l.extension(session_->info().extension);
        l.log_samples(session_->stats().log_samples);
        l.gaps(session_->stats().log_gaps);
        l.malformed(session_->stats().malformed);
        l.implausible(implausible_);
    }
    if (relay_) {
        const auto& r = relay_->relay();
        l.relay_port(relay_->port());
        const bool attached = r.client_attached(clock_.now());
        if (attached != relay_client_told_) {
            // What a client that hangs did, for whoever reads the log afterwards.
            const auto& st = r.stats();
            spdlog::info(
                "{}: relay client {}; since the gateway started: {} packets from "
                "clients, {} to the vehicle, {} back, {} answered here, {} held, {} "
                "blocks refused",
                name_, attached ? "attached" : "gone", st.from_client, st.to_vehicle, st.to_client,
                st.answered, st.held, st.refused_blocks);
            relay_client_told_ = attached;
        }
        l.client_attached(attached);
        l.client_packets(r.stats().from_client);
        l.client_held(r.stats().held);
    }
    w_.link(l);
    last_link_publish_ = clock_.now();
}

bool VehicleBridge::step() {
    const bool alive = session_->drain();
    flush_innovations();
    if (!alive) {
        if (session_->loss() == session::LinkLoss::kLogStopped) {
            spdlog::warn(
                "{}: its log blocks stopped (no sample for {} ms while it still answers: it "
                "drops them after 1 s without hearing the gateway); connecting again",
                name_, session_->log_limit().count());
        } else {
            spdlog::warn("{}: link lost (nothing for {} ms); reconnecting", name_,
                         session_->options().link_timeout.count());
        }
        // An override the vehicle had not acked: failed, and said so, not forgotten.
        for (auto& [seq, p] : unacked_) {
            p.command.hops().override_sent_ns(p.sent_ns);
            publish_ack(
                p.command, msg::ACK_FAILED, "extension",
                "link lost before the vehicle acked it (" + std::to_string(p.attempts) + " sends)");
        }
        unacked_.clear();
        if (relay_) {
            relay_->relay().detach();
            relay_out_ = {};
        }
        return false;
    }
    std::deque<msg::OverrideCommand> commands;
    {
        std::lock_guard lock(mutex_);
        commands.swap(queue_);
    }
    for (const auto& c : commands) {
        execute(c);
    }
    resend_unacked();
    send_velocity_correction();
    stream_stock();
    repeat_emergency_stop();
    serve_relay();
    if (clock_.now() - last_link_publish_ >= kLinkPublishPeriod) {
        publish_link(true);
    }
    return true;
}

void VehicleBridge::released() {
    {
        std::lock_guard lock(mutex_);
        stepped_ = false;
    }
    released_cv_.notify_one();
}

void VehicleBridge::run(const std::atomic<bool>& stop) {
    bool first = true;
    while (!stop.load()) {
        if (!connect()) {
            publish_link(false);
            for (int i = 0; i < 10 && !stop.load(); ++i) {
                std::this_thread::sleep_for(100ms);  // retry once a second
                if (clock_.now() - last_link_publish_ >= kLinkPublishPeriod) {
                    publish_link(false);  // still 2 Hz: silence on the link means the gateway
                }
            }
            continue;
        }
        if (!first) {
            ++reconnects_;
        }
        first = false;
        publish_link(true);
        {
            std::unique_lock lock(mutex_);
            stepped_ = true;
        }
        if (ticker_.add(this)) {
            // The ticker owns the session now; it lets go when the link is lost or on stop.
            std::unique_lock lock(mutex_);
            released_cv_.wait(lock, [this] { return !stepped_; });
        }
        unacked_.clear();  // step() failed them when the link went; on stop nobody waits
        innovation_batch_.updates().clear();
        imu_batch_.samples().clear();
        // A vehicle that dropped its blocks still answers: its link is up while it is set up
        // again (a failed connect says down), not a radio lost (radio_down, docs/fleet.md).
        if (stop.load() || session_->loss() != session::LinkLoss::kLogStopped) {
            publish_link(false);
        }
    }
}

}  // namespace cfguard::gateway::app
