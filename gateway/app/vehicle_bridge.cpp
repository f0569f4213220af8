// SPDX-License-Identifier: Apache-2.0
#include "vehicle_bridge.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <numbers>
#include <thread>

#include "cfguard/core/crazyflie_model.hpp"
#include "cfguard/core/deck_monitor.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/setpoint.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::gateway::app {

using namespace std::chrono_literals;

namespace {
// 40 ms of 500 Hz. The IMU feeds the unbalance estimator (seconds) and the recordings, nothing
// in the fault path, so fewer, larger samples: each sample costs every reader the same in DDS,
// whatever it holds (a third of the telemetry samples were IMU batches of 5, docs/benchmarks.md).
constexpr std::size_t kImuPerBatch = 20;
constexpr std::size_t kInnovationsPerBatch = 64;  // the IDL's bound
constexpr auto kAckTimeout = 300ms;
constexpr int kOverrideAttempts = 4;
constexpr auto kLinkPublishPeriod = 500ms;
// The stock emergency stop's repeats: at the 50 Hz of the streamed setpoints, for 0.5 s.
constexpr auto kEmergencyStopRepeatPeriod = 20ms;
constexpr auto kEmergencyStopRepeatFor = 500ms;
// A vehicle answers a request within a few ms on a good link; later replies wait for a tick.
constexpr auto kRelayReplyWindow = 5ms;
namespace info = crtp::supervisor_info;
constexpr std::array kObserverFields{session::Field::kVx,    session::Field::kVy,
                                     session::Field::kVz,    session::Field::kRoll,
                                     session::Field::kPitch, session::Field::kYaw};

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

std::uint16_t clamp_ms(std::uint32_t ms) {
    return static_cast<std::uint16_t>(std::min<std::uint32_t>(ms, 0xFFFF));
}

}  // namespace

std::int64_t TimeUnwrapper::to_us(std::uint32_t ms24) {
    constexpr std::int64_t kRange = 1 << 24;
    if (last_ && static_cast<std::int64_t>(*last_) - static_cast<std::int64_t>(ms24) > kRange / 2) {
        ++epochs_;
    }
    last_ = ms24;
    return (epochs_ * kRange + static_cast<std::int64_t>(ms24)) * 1000;
}

crtp::Override to_wire(const msg::OverrideCommand& c, std::uint16_t sequence) {
    crtp::Override o{};
    o.sequence = sequence;
    o.action = wire::to_core(c.action());
    o.reason = crtp::wire_reason(c.reason().c_str());
    o.levelout_timeout_ms = clamp_ms(c.levelout_timeout_ms());
    o.descent_timeout_ms = clamp_ms(c.descent_timeout_ms());
    o.levelout = wire::to_core(c.levelout());
    o.descent = wire::to_core(c.descent());
    return o;
}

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
    build_profile();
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

void VehicleBridge::build_profile() {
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
    std::vector<std::string> subscribed;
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
    publish_capability(subscribed);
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

std::array<double, 3> VehicleBridge::zyx_rad() const {
    // The firmware logs degrees, pitch nose-down positive.
    constexpr double kRad = std::numbers::pi / 180.0;
    return {latest(session::Field::kRoll) * kRad, -latest(session::Field::kPitch) * kRad,
            latest(session::Field::kYaw) * kRad};
}

std::array<double, core::kLoggedAngles> VehicleBridge::logged_angles() const {
    using session::Field;
    return {latest(Field::kAngle0Sweep0), latest(Field::kAngle0Sweep1),
            latest(Field::kAngle1Sweep0), latest(Field::kAngle1Sweep1)};
}

double VehicleBridge::latest(session::Field f) const {
    return profile_.has(f) ? latest_[static_cast<std::size_t>(f)]
                           : std::numeric_limits<double>::quiet_NaN();
}

void VehicleBridge::on_log(const session::LogSample& s) {
    using session::Field;
    const std::uint64_t now = clock_.stamp_ns();
    last_packet_ns_ = now;
    const std::int64_t t_us = vehicle_time_.to_us(s.vehicle_ms);
    last_log_t_us_ = t_us;
    const auto found = block_fields_.find(s.block_id);
    if (found == block_fields_.end() || found->second.size() != s.values.size()) {
        return;
    }
    if (const auto w = watched_blocks_.find(s.block_id); w != watched_blocks_.end()) {
        msg::NamedValues m;
        m.vehicle(name_);
        m.t_us(t_us);
        for (std::size_t i = 0; i < s.values.size(); ++i) {
            msg::NamedValue v;
            v.name(w->second[i]);
            v.value(s.values[i]);
            m.values().push_back(std::move(v));
        }
        m.received_ns(now);
        w_.values(m);
        return;
    }
    bool imu = false;
    bool decks = false;
    bool angles = false;
    for (std::size_t i = 0; i < s.values.size(); ++i) {
        const Field f = found->second[i];
        latest_[static_cast<std::size_t>(f)] = s.values[i];
        imu = imu || f == Field::kGyroX || f == Field::kAccX;
        decks = decks || f == Field::kDecks;
        angles = angles || f == Field::kAngle0Sweep0;
    }
    if (angles) {
        stations_fresh_ = static_cast<std::uint16_t>(stations_fresh_ |
                                                     angle_freshness_.on_sample(logged_angles()));
        if (host_residual_) {
            predict_angles(t_us, now);
        }
    }
    if (profile_.has(Field::kSupervisor)) {
        supervisor_bits_ = static_cast<std::uint16_t>(latest(Field::kSupervisor));
    } else {
        // Firmware without supervisor.info: its sys.* flags at the bits they have there.
        supervisor_bits_ =
            static_cast<std::uint16_t>((latest(Field::kIsFlying) > 0.0 ? info::kIsFlying : 0u) |
                                       (latest(Field::kIsTumbled) > 0.0 ? info::kIsTumbled : 0u));
    }
    const auto f32 = [this](Field f) { return static_cast<float>(latest(f)); };
    if (std::find(state_blocks_.begin(), state_blocks_.end(), s.block_id) != state_blocks_.end()) {
        state_blocks_seen_.insert(s.block_id);
    }
    // A State once every block it is made of has delivered: no supervisor bits of 0 before the
    // attitude block's first sample.
    if (!state_blocks_.empty() && state_blocks_.front() == s.block_id &&
        state_blocks_seen_.size() == state_blocks_.size()) {
        msg::State m;
        m.vehicle(name_);
        m.t_us(t_us);
        m.pos_m({f32(Field::kX), f32(Field::kY), f32(Field::kZ)});
        altitude_m_ = f32(Field::kZ);
        m.vel_mps({f32(Field::kVx), f32(Field::kVy), f32(Field::kVz)});
        m.rpy_deg({f32(Field::kRoll), f32(Field::kPitch), f32(Field::kYaw)});
        m.supervisor_bits(supervisor_bits_);
        m.flying((supervisor_bits_ & info::kIsFlying) != 0);
        m.tumbled((supervisor_bits_ & info::kIsTumbled) != 0);
        m.vbat_v(f32(Field::kVbat));
        m.thrust(f32(Field::kThrust));
        // The stock outage path; the extension's innovations say more, and sooner.
        m.bs_active_valid(profile_.has(Field::kBsActive) && session_->info().extension == 0);
        m.bs_active(m.bs_active_valid() ? static_cast<std::uint16_t>(latest(Field::kBsActive))
                                        : std::uint16_t{0});
        m.lighthouse_deck(lighthouse_deck_);
        m.stations_fresh_valid(m.bs_active_valid() && profile_.has(Field::kAngle0Sweep0));
        m.stations_fresh(m.stations_fresh_valid() ? stations_fresh_ : std::uint16_t{0});
        stations_fresh_ = 0;
        m.received_ns(now);
        w_.state(m);
        // The observer is fed only with every value it needs (a firmware without one leaves it
        // without a fit).
        if (std::all_of(kObserverFields.begin(), kObserverFields.end(),
                        [this](Field f) { return profile_.has(f); })) {
            velocity_.on_state(t_us, {latest(Field::kVx), latest(Field::kVy), latest(Field::kVz)},
                               zyx_rad());
        }
        if (boot_decks_pending_) {
            boot_decks_pending_ = false;
            msg::Decks d;
            d.vehicle(name_);
            d.t_us(t_us);
            d.count(static_cast<std::int32_t>(session_->info().deck_count()));
            w_.decks(d);
        }
    }
    if (imu) {
        msg::ImuSample i;
        i.t_us(t_us);
        const double g = core::kGravityMps2;
        i.acc_mps2({static_cast<float>(latest(Field::kAccX) * g),
                    static_cast<float>(latest(Field::kAccY) * g),
                    static_cast<float>(latest(Field::kAccZ) * g)});
        i.gyro_dps({f32(Field::kGyroX), f32(Field::kGyroY), f32(Field::kGyroZ)});
        const auto pwm = [this](Field f) {
            return profile_.has(f) ? static_cast<std::uint16_t>(latest(f)) : std::uint16_t{0};
        };
        i.pwm({pwm(Field::kM1), pwm(Field::kM2), pwm(Field::kM3), pwm(Field::kM4)});
        if (profile_.has(Field::kAccX) && profile_.has(Field::kAccY) &&
            profile_.has(Field::kAccZ)) {
            velocity_.on_accelerometer(t_us, {latest(Field::kAccX) * g, latest(Field::kAccY) * g,
                                              latest(Field::kAccZ) * g});
        }
        imu_batch_.samples().push_back(i);
        if (imu_batch_.samples().size() >= kImuPerBatch) {
            imu_batch_.raw_acc(profile_.raw_acc);
            imu_batch_.received_ns(now);
            w_.imu(imu_batch_);
            imu_batch_.samples().clear();
        }
    }
    if (decks) {
        msg::Decks d;
        d.vehicle(name_);
        d.t_us(t_us);
        d.count(static_cast<std::int32_t>(latest(Field::kDecks)));
        w_.decks(d);
    }
}

void VehicleBridge::on_innovations(const crtp::InnovationBatch& b) {
    const std::uint64_t now = clock_.stamp_ns();
    last_packet_ns_ = now;
    for (const auto& u : b.samples) {
        msg::Innovation i;
        // The stream's times are the vehicle's ms clock (32 bits, not wrapped like the log's).
        i.t_us(static_cast<std::int64_t>(u.t_ms) * 1000);
        i.channel(static_cast<msg::Channel>(static_cast<int>(u.channel)));
        i.sensor(u.sensor);
        i.basestation(u.basestation);
        i.accepted(u.accepted);
        i.has_residual(false);
        i.nis(u.nis);
        push_innovation(i, now);
        if (u.accepted &&
            (u.channel == crtp::WireChannel::kSweep || u.channel == crtp::WireChannel::kPosition)) {
            // A position reached the filter: on the log's clock, the latest sample's time.
            velocity_.on_position_update(last_log_t_us_);
        }
    }
}

void VehicleBridge::push_innovation(const msg::Innovation& i, std::uint64_t now_ns) {
    if (innovation_batch_.updates().size() == kInnovationsPerBatch) {
        flush_innovations();
    }
    if (innovation_batch_.updates().empty()) {
        innovation_batch_.received_ns(now_ns);
    }
    innovation_batch_.updates().push_back(i);
}

void VehicleBridge::predict_angles(std::int64_t t_us, std::uint64_t now_ns) {
    using session::Field;
    core::LoggedEstimate e;
    e.pos_m = {latest(Field::kX), latest(Field::kY), latest(Field::kZ)};
    e.vel_mps = {latest(Field::kVx), latest(Field::kVy), latest(Field::kVz)};
    const auto [roll, pitch, yaw] = zyx_rad();
    e.att = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
    e.var_pos_m2 = {latest(Field::kVarPX), latest(Field::kVarPY), latest(Field::kVarPZ)};
    host_updates_.clear();
    host_residual_->on_sample(t_us, logged_angles(), e, host_updates_);
    for (const auto& u : host_updates_) {
        msg::Innovation i;
        i.t_us(t_us);
        i.channel(msg::CHANNEL_SWEEP);
        i.sensor(0);
        i.basestation(static_cast<std::uint8_t>(u.basestation));
        i.accepted(true);
        i.has_residual(true);
        i.epsilon(static_cast<float>(u.residual.innovation));
        i.variance(static_cast<float>(u.residual.variance));
        i.nis(static_cast<float>(u.residual.innovation * u.residual.innovation /
                                 u.residual.variance));
        i.predicted(true);
        push_innovation(i, now_ns);
    }
}

void VehicleBridge::flush_innovations() {
    if (innovation_batch_.updates().empty()) {
        return;
    }
    w_.innovation(innovation_batch_);
    innovation_batch_.updates().clear();
}

void VehicleBridge::on_other(const crtp::Packet& p) {
    if (relay_) {
        relay_->relay().forward(p, clock_.now(), relay_out_);
    }
    const auto reply = crtp::decode_hl_reply(p);
    const auto* r = std::get_if<crtp::HlReply>(&reply);
    if (r == nullptr || !stock_) {
        return;
    }
    const auto before = stock_->handover();
    if (auto next = stock_->on_hl_reply(r->command, r->result, clock_.now())) {
        session_->send(*next);
    }
    const auto after = stock_->handover();
    if (after == session::StockOverride::Handover::kLanding &&
        before != session::StockOverride::Handover::kLanding) {
        spdlog::info(
            "{}: descent handed to the vehicle's high-level commander: LAND_2 over {:.1f} s", name_,
            stock_->land_duration_s());
    } else if (after == session::StockOverride::Handover::kFailed &&
               before != session::StockOverride::Handover::kFailed) {
        spdlog::warn(
            "{}: the high-level commander refused the landing (result {}); streaming "
            "the descent instead",
            name_, r->result);
    }
}

void VehicleBridge::publish_ack(const msg::OverrideCommand& c, msg::AckStatus status,
                                const std::string& via, const std::string& detail,
                                std::uint8_t supervisor_state) {
    msg::OverrideAck a;
    a.vehicle(name_);
    a.seq(c.seq());
    a.status(status);
    a.via(via);
    wire::put(a.detail(), detail);
    a.supervisor_state(supervisor_state);
    a.hops(c.hops());
    if (a.hops().override_sent_ns() == 0 && status != msg::ACK_SHADOW) {
        a.hops().override_sent_ns(clock_.stamp_ns());
    }
    a.hops().acked_ns(clock_.stamp_ns());
    w_.ack(a);
}

void VehicleBridge::on_ack(const crtp::OverrideAck& a) {
    const auto found = unacked_.find(a.sequence);
    if (found == unacked_.end()) {
        return;  // an ack for a resend already acknowledged
    }
    msg::OverrideCommand c = found->second.command;
    c.hops().override_sent_ns(found->second.sent_ns);
    const auto status = a.status == crtp::AckStatus::kDelivered  ? msg::ACK_DELIVERED
                        : a.status == crtp::AckStatus::kRejected ? msg::ACK_REJECTED
                                                                 : msg::ACK_UNSUPPORTED;
    publish_ack(c, status, "extension",
                status == msg::ACK_DELIVERED ? "" : "the vehicle's supervisor refused it",
                a.supervisor_state);
    if (status != msg::ACK_DELIVERED && running_ && running_->wire_sequence == a.sequence) {
        running_.reset();  // it runs another plan, or none: nothing of ours to correct
    }
    spdlog::info("{}: override {} ({}) acked by the vehicle: {}", name_, c.seq(),
                 wire::name(c.action()), status == msg::ACK_DELIVERED ? "delivered" : "refused");
    unacked_.erase(found);
}

void VehicleBridge::execute(const msg::OverrideCommand& c) {
    if (last_executed_seq_ && c.seq() <= *last_executed_seq_) {
        return;  // the durable topic's history, or a repeat
    }
    last_executed_seq_ = c.seq();
    const core::Action action = wire::to_core(c.action());
    const auto action_name = core::kActionNames[static_cast<std::size_t>(action)];
    if (c.shadow()) {
        spdlog::info("{}: [shadow] would execute {} ({}), phase {}", name_, action_name,
                     c.reason().c_str(), c.phase().c_str());
        publish_ack(c, msg::ACK_SHADOW, "none", "shadow mode: logged, not executed");
        return;
    }
    if (relay_) {
        if (action >= core::Action::kLevelout) {
            if (!relay_->relay().holding()) {
                hold_seen_flying_ = (supervisor_bits_ & info::kIsFlying) != 0;
                relay_->relay().hold(action_name, relay_out_);
            }
        } else {
            relay_->relay().release(relay_out_);
        }
    }
    if (action < core::Action::kLevelout) {
        running_.reset();
        if (stock_) {
            // The arbiter let go: the commander that flew the vehicle before takes over again.
            stock_.reset();
            last_sent_action_.reset();
            session_->send(crtp::notify_setpoint_stop());
            publish_ack(c, msg::ACK_DELIVERED, "stock",
                        "setpoint stream stopped, control released");
            return;
        }
        publish_ack(c, msg::ACK_DELIVERED, "none", "nothing for the vehicle to do");
        return;
    }
    if (last_sent_action_ == action && stock_ && c.phase() == "descent") {
        // Stock firmware has no supervisor of its own to move on: the gateway is it.
        stock_->descend_now(clock_.now());
        publish_ack(c, msg::ACK_DELIVERED, "stock", "descending");
        return;
    }
    if (last_sent_action_ == action) {
        // A new phase of the same action: the vehicle's supervisor runs its phases itself.
        publish_ack(c, msg::ACK_DELIVERED, "none", "already executing this action");
        return;
    }
    last_sent_action_ = action;
    if (session_->info().extension > 0) {
        const std::uint16_t seq = next_wire_sequence_++;
        if (auto e = session_->send_override(to_wire(c, seq))) {
            publish_ack(c, msg::ACK_FAILED, "extension", *e);
            return;
        }
        unacked_[seq] = Pending{c, seq, clock_.now(), 1, clock_.stamp_ns()};
        running_.reset();
        if (action != core::Action::kFreefall &&
            session_->info().extension >= crtp::kExtensionWithSetpoints) {
            const crtp::Override o = to_wire(c, seq);
            // Restores re-sent for half a second: these messages are not acked.
            running_ = Running{
                seq,
                core::PlanCorrector(core::EmergencyPlan{o.levelout_timeout_ms, o.descent_timeout_ms,
                                                        o.levelout, o.descent, std::nullopt},
                                    10)};
        }
        spdlog::info("{}: override {} sent: {} for {}", name_, c.seq(), action_name,
                     c.reason().c_str());
        return;
    }
    if (action == core::Action::kFreefall) {
        session_->send(session::stock_emergency_stop(session_->info().protocol_version));
        const auto now = clock_.now();
        estop_ =
            EmergencyStopRepeat{now + kEmergencyStopRepeatPeriod, now + kEmergencyStopRepeatFor};
        publish_ack(c, msg::ACK_DELIVERED, "stock", "emergency stop, repeated for 0.5 s");
        return;
    }
    stock_.emplace(to_wire(c, 0), altitude_m_, session_->info().protocol_version, clock_.now());
    stream_stock();
    publish_ack(c, msg::ACK_DELIVERED, "stock", "streaming setpoints at 50 Hz");
    spdlog::info("{}: override {} on stock firmware: {} for {}, streaming setpoints", name_,
                 c.seq(), action_name, c.reason().c_str());
}

void VehicleBridge::repeat_emergency_stop() {
    const auto now = clock_.now();
    if (!estop_ || now < estop_->next) {
        return;
    }
    session_->send(session::stock_emergency_stop(session_->info().protocol_version));
    estop_->next = now + kEmergencyStopRepeatPeriod;
    if (now >= estop_->until) {
        estop_.reset();
    }
}

void VehicleBridge::stream_stock() {
    if (!stock_) {
        return;
    }
    const auto now = clock_.now();
    const auto before = stock_->handover();
    const auto packet = stock_->due(now);
    if (packet) {
        session_->send(*packet);
    }
    if (before != session::StockOverride::Handover::kFailed &&
        stock_->handover() == session::StockOverride::Handover::kFailed) {
        spdlog::warn(
            "{}: no reply from the high-level commander within {} ms; streaming the "
            "descent instead",
            name_, session::StockOverride::kReplyWait.count());
    }
    if (!packet && stock_->phase(now) == session::StockOverride::Phase::kDone) {
        spdlog::info("{}: stock override done (motors stopped)", name_);
        stock_.reset();
    }
}

void VehicleBridge::resend_unacked() {
    const auto now = clock_.now();
    for (auto it = unacked_.begin(); it != unacked_.end();) {
        Pending& p = it->second;
        if (now - p.sent < kAckTimeout) {
            ++it;
            continue;
        }
        if (p.attempts >= kOverrideAttempts) {
            msg::OverrideCommand c = p.command;
            c.hops().override_sent_ns(p.sent_ns);
            publish_ack(c, msg::ACK_FAILED, "extension",
                        "no ack from the vehicle after " + std::to_string(p.attempts) + " sends");
            it = unacked_.erase(it);
            continue;
        }
        session_->send_override(to_wire(p.command, p.wire_sequence));
        p.sent = now;
        ++p.attempts;
        ++it;
    }
}

void VehicleBridge::send_velocity_correction() {
    constexpr auto kPeriod = 50ms;
    const auto now = clock_.now();
    if (running_ && (supervisor_bits_ & info::kIsFlying) == 0) {
        running_.reset();  // not flying (landed, or its motors stopped): nothing left to correct
    }
    if (!running_ || now < next_correction_) {
        return;
    }
    core::PlanCorrector& c = running_->correction;
    const bool was_correcting = c.correcting();
    const auto what = c.step(velocity_);
    if (what == core::PlanCorrector::Send::kNothing) {
        return;
    }
    next_correction_ = now + kPeriod;
    const auto packet = crtp::encode_override_setpoints(
        {running_->wire_sequence, c.setpoints().levelout, c.setpoints().descent});
    if (const auto* p = std::get_if<crtp::Packet>(&packet)) {
        session_->send(*p);
    }
    if (what == core::PlanCorrector::Send::kRestored && c.restores_left() == 0) {
        spdlog::info("{}: positions back: the override's own setpoints restored", name_);
    } else if (what == core::PlanCorrector::Send::kCorrected && !was_correcting) {
        const auto error = velocity_.estimate_error_xy().value_or(std::array<double, 2>{});
        const auto fit = velocity_.calibration();
        spdlog::info(
            "{}: positions lost during the override: correcting its x-y velocity setpoints by "
            "({:.2f}, {:.2f}) m/s from the accelerometer's drag (fit {:.3f} / {:.3f} 1/s), 20 Hz",
            name_, error[0], error[1], fit ? fit->axes[0].drag_per_s : 0.0,
            fit ? fit->axes[1].drag_per_s : 0.0);
    }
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
        spdlog::warn("{}: link lost (nothing for 500 ms); reconnecting", name_);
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
        unacked_.clear();
        innovation_batch_.updates().clear();
        imu_batch_.samples().clear();
        publish_link(false);
    }
}

}  // namespace cfguard::gateway::app
