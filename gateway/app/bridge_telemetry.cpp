// SPDX-License-Identifier: Apache-2.0
// A vehicle's log blocks and innovations as DDS samples: state, IMU and innovation batches,
// decks, watched values, and on stock firmware the sweep updates predicted from the logged angles.
#include "vehicle_bridge.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <limits>
#include <numbers>

#include "cfguard/core/crazyflie_model.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::gateway::app {

using namespace std::chrono_literals;

namespace {

// 40 ms of 500 Hz. The IMU feeds the unbalance estimator (seconds) and the recordings, nothing
// in the fault path, so fewer, larger samples: each sample costs every reader the same in DDS,
// whatever it holds (a third of the telemetry samples were IMU batches of 5, docs/benchmarks.md).
constexpr std::size_t kImuPerBatch = 20;
constexpr std::size_t kInnovationsPerBatch = 64;  // the IDL's bound
// [us] How far an innovation's time may be from the latest log sample's: the extension sends
// its batch every tick, so its updates are tens of ms old.
constexpr std::int64_t kInnovationSkewUs = 250000;
namespace info = crtp::supervisor_info;
constexpr std::array kObserverFields{session::Field::kVx,    session::Field::kVy,
                                     session::Field::kVz,    session::Field::kRoll,
                                     session::Field::kPitch, session::Field::kYaw};

}  // namespace

std::optional<std::int64_t> TimeUnwrapper::to_us(std::uint32_t ms24) {
    constexpr std::int64_t kRange = 1 << 24;
    // ms24 on the epoch of `ref`, or the next one when it is more than half the range behind.
    const auto unwrap = [&](std::int64_t ref) {
        const std::int64_t epoch = ref - ref % kRange;
        const std::int64_t t = epoch + static_cast<std::int64_t>(ms24 & 0xFFFFFFu);
        return ref - t > kRange / 2 ? t + kRange : t;
    };
    const auto follows = [](std::int64_t from, std::int64_t t) {
        return t >= from && t - from <= kMaxStepMs;
    };
    // On the timeline's epoch (ms24 itself before there is one), so that a reboot's timestamps
    // confirm as a step back.
    const std::int64_t on_timeline = unwrap(last_ms_.value_or(0));
    if (last_ms_ && follows(*last_ms_, on_timeline)) {
        last_ms_ = on_timeline;
    } else if (suspect_ms_ && follows(*suspect_ms_, unwrap(*suspect_ms_))) {
        last_ms_ = unwrap(*suspect_ms_);  // a new timeline: a reboot, a silent link, the start
    } else {
        suspect_ms_ = on_timeline;  // off the timeline
        return std::nullopt;
    }
    suspect_ms_.reset();
    return *last_ms_ * 1000;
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
    const bool had_timeline = vehicle_time_.has_timeline();
    const auto vehicle_us = vehicle_time_.to_us(s.vehicle_ms);
    if (!vehicle_us) {
        implausible_ += had_timeline ? 1 : 0;  // the first after a connect waits, uncounted
        return;
    }
    const std::int64_t t_us = *vehicle_us;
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
    bool supervisor = false;
    for (std::size_t i = 0; i < s.values.size(); ++i) {
        const Field f = found->second[i];
        latest_[static_cast<std::size_t>(f)] = s.values[i];
        imu = imu || f == Field::kGyroX || f == Field::kAccX;
        decks = decks || f == Field::kDecks;
        angles = angles || f == Field::kAngle0Sweep0;
        supervisor = supervisor || f == Field::kSupervisor || f == Field::kIsTumbled;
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
    if (supervisor) {
        // Readings, not states: a state repeats the last reading when the next one was lost.
        const bool bit = (supervisor_bits_ & info::kIsTumbled) != 0;
        tumbled_readings_ = bit ? std::min(tumbled_readings_ + 1, 2) : 0;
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
        // Tumbled only when two supervisor readings in a row say so: a log packet has no
        // checksum, so one corrupted byte could set the bit, and the arbiter answers a tumble
        // with freefall. A tumbled vehicle's supervisor holds the bit (it locks), so a real one
        // shows in every reading that follows: 10 ms later at 100 Hz.
        m.tumbled(tumbled_readings_ >= 2);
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
        // A count is published once the next sample repeats it (500 ms later): the first count
        // is the deck monitor's reference for the whole flight, and one corrupted byte must not
        // set it or raise `ow`. A deck that really went stays gone in every count after.
        const auto count = static_cast<std::int32_t>(latest(Field::kDecks));
        if (deck_count_heard_ == count) {
            msg::Decks d;
            d.vehicle(name_);
            d.t_us(t_us);
            d.count(count);
            w_.decks(d);
            deck_count_published_ = count;
        } else if (deck_count_heard_ && deck_count_heard_ != deck_count_published_) {
            ++implausible_;  // the count held back was not repeated: it was a corrupted one
        }
        deck_count_heard_ = count;
    }
}

void VehicleBridge::on_innovations(const crtp::InnovationBatch& b) {
    const std::uint64_t now = clock_.stamp_ns();
    last_packet_ns_ = now;
    for (const auto& u : b.samples) {
        // The stream's times are the vehicle's ms clock (32 bits, not wrapped like the log's).
        const std::int64_t t_us = static_cast<std::int64_t>(u.t_ms) * 1000;
        if (!vehicle_time_.has_timeline()) {
            continue;  // no timeline yet to check it against: the log's first sample comes soon
        }
        // An update is from the last few ticks; a time further from the log's is a corrupted
        // one (no checksum here either), which would move the vehicle's clock as a log's would.
        if (std::abs(t_us - last_log_t_us_) > kInnovationSkewUs) {
            ++implausible_;
            continue;
        }
        msg::Innovation i;
        i.t_us(t_us);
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

}  // namespace cfguard::gateway::app
