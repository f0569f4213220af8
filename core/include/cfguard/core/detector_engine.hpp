// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "cfguard/core/detection_event.hpp"
#include "cfguard/core/detector_config.hpp"
#include "cfguard/core/station_monitor.hpp"
#include "cfguard/core/vehicle_clock.hpp"
#include "cfguard/core/vehicle_table.hpp"

namespace cfguard::core {

/// The outage channel of a stock vehicle's Lighthouse stations (StateSample::bs_active).
inline constexpr std::string_view kLighthouseChannel = "lighthouse";

struct StateSample {
    std::int64_t t_us;
    std::string_view vehicle;
    std::array<double, 3> vel_mps;
    std::array<double, 3> pos_m;
    std::optional<bool> flying;  // absent: unchanged (initially not flying)
    /// Stock firmware's Lighthouse stations in use by its estimator (lighthouse.bsActive bits):
    /// a sample with any bit set is an update of the `lighthouse` outage channel. Absent where
    /// the vehicle sends its innovations (the sweep channel then says more, and sooner).
    std::optional<std::uint16_t> bs_active = std::nullopt;
    /// The vehicle carries a Lighthouse deck: the channel is watched from take-off even if no
    /// station was ever in use (a deck that sees no light flies blind).
    bool lighthouse_deck = false;
    /// Of stations 0 and 1 (the ones stock firmware logs raw angles of), those whose logged
    /// angle changed since the previous state sample, as bits: the cross-check of bs_active,
    /// which the firmware refreshes only while its deck delivers frames (a deck gone leaves it,
    /// and the angles, at their last values). With it, a station 0 or 1 in bs_active counts as
    /// positions only while its angles move; stations 2 and up cannot be checked and count as
    /// bs_active says. Absent where the angles are not logged.
    std::optional<std::uint16_t> stations_fresh = std::nullopt;
};

/// One scalar EKF update: innovation and variance, or an already computed NIS.
struct UpdateSample {
    std::int64_t t_us;
    std::string_view vehicle;
    std::string_view channel;
    double innovation = 0.0;
    double variance = 1.0;
    std::optional<double> nis;
    /// Predicted on the ground (a stock vehicle's host residual), not an update the vehicle's
    /// filter made: it feeds the residual detector, not the channel's outage watch.
    bool predicted = false;
    /// The Lighthouse base station (0..15) the update's light came from, where it has one (the
    /// sweep and heading channels). A vehicle's state samples without bs_active then take the
    /// stations heard within the last kStationInUseUs as theirs, so a single lost station is
    /// station_lost on the innovation stream too.
    std::optional<int> basestation = std::nullopt;
};

/// A station is in use while an update of it came within this much vehicle time: stock
/// firmware's bsActive interval (its status every 100 ms).
inline constexpr std::int64_t kStationInUseUs = 100000;

struct DeckSample {
    std::int64_t t_us;
    std::string_view vehicle;
    std::int64_t count;
};

struct VarSample {
    std::int64_t t_us;
    std::string_view vehicle;
    std::string_view name;
    double value;
};

/// No sample of a vehicle at all for this long of its own time [us] is a gap in what reached the
/// ground: its gateway restarted, or its radio link was lost and came back. The outage monitor
/// then counts silence from the first sample after it (OutageMonitor::resume). Telemetry comes
/// at 100 Hz or more; the gateway itself gives up on a link after 500 ms of nothing.
inline constexpr std::int64_t kTelemetryGapUs = 500000;

/// A state whose speed is above this [m/s] is out of range (RejectReason::kOutOfRange): no
/// Crazyflie flies at it, and one such sample (a corrupted log packet: they carry no checksum)
/// would hold the residual detector's low-passed speed, hence its threshold, far off for
/// seconds.
inline constexpr double kMaxSpeedMps = 30.0;

/// All detectors of thesis 4.1-4.4 for any number of vehicles, and residual.station_channel run
/// one base station at a time (station_noise), fed one sample at a time in vehicle-time order
/// per vehicle (vehicles may interleave). Each process() call appends the events it decides, in
/// time order, and returns false when it rejects the sample.
///
/// A vehicle whose time goes back by more than VehicleClock::kRebootJumpUs is taken as rebooted:
/// its active faults are cleared (flagged cleared_by_reboot), a reboot event is emitted and its
/// detector state starts afresh. After a gap of kTelemetryGapUs no outage is decided for the
/// gap. Not thread safe; one engine per processing thread.
class DetectorEngine : public CountsSamples {
public:
    explicit DetectorEngine(DetectorConfig config);
    ~DetectorEngine();
    DetectorEngine(const DetectorEngine&) = delete;
    DetectorEngine& operator=(const DetectorEngine&) = delete;

    bool process(const StateSample& s, std::vector<DetectionEvent>& out);
    bool process(const UpdateSample& s, std::vector<DetectionEvent>& out);
    bool process(const DeckSample& s, std::vector<DetectionEvent>& out);
    bool process(const VarSample& s, std::vector<DetectionEvent>& out);

    [[nodiscard]] std::size_t vehicle_count() const { return vehicles_.size(); }
    [[nodiscard]] const DetectorConfig& config() const { return config_; }

    /// A residual channel of a vehicle now: its CUSUM statistic g against the run test's
    /// threshold h at the vehicle's filtered speed (thesis Algorithm 3, (4.3)), and whether its
    /// fault is active. What a dashboard plots beside the faults; views into the engine, valid
    /// until its next call.
    struct ResidualStatus {
        std::string_view vehicle;
        std::int64_t t_us;  // the vehicle's latest time
        std::string_view channel;
        double g;
        double h;
        bool active;
    };
    /// Every vehicle's residual channels (in no particular order of vehicles).
    void residual_status(std::vector<ResidualStatus>& out) const;

private:
    struct Vehicle;
    struct StringHash {
        using is_transparent = void;
        std::size_t operator()(std::string_view s) const noexcept {
            return std::hash<std::string_view>{}(s);
        }
    };

    std::size_t channel_id(std::string_view name);
    /// Time check, reboot handling and the periodic evaluations before t; false = reject.
    bool admit(Vehicle& v, std::int64_t t_us, std::vector<DetectionEvent>& out);
    void finish(Vehicle& v, std::int64_t t_us, std::vector<DetectionEvent>& out);
    void emit_outage(const Vehicle& v, std::vector<DetectionEvent>& out);
    /// The station monitor on the stations in use at t_us (off with the outage detector).
    void watch_stations(Vehicle& v, std::int64_t t_us, std::uint16_t in_use,
                        std::vector<DetectionEvent>& out);
    void emit_user(const Vehicle& v, std::vector<DetectionEvent>& out);
    void emit_deck_live(const Vehicle& v, std::vector<DetectionEvent>& out);

    DetectorConfig config_;
    std::vector<UserRule> deck_rules_;  // deck_liveness_rules(config_.deck) when enabled
    /// The residual channel also run one station at a time (residual.station_channel), by its
    /// index in config_.residual.channels; none when it names no channel.
    std::optional<std::size_t> station_channel_;
    VehicleTable<Vehicle> vehicles_;
    std::unordered_map<std::string, std::size_t, StringHash, std::equal_to<>> channel_ids_;
    std::vector<std::string_view> channel_names_;
    std::vector<OutageChange> outage_scratch_;
    std::vector<UserRuleChange> user_scratch_;
    std::vector<UserRuleChange> deck_scratch_;
    std::vector<StationChange> station_scratch_;
};

}  // namespace cfguard::core
