// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <array>
#include <random>
#include <string_view>

#include "cfguard/core/lighthouse_model.hpp"
#include "cfguard/core/onboard_ekf.hpp"
#include "cfguard/sim/complementary.hpp"
#include "cfguard/sim/controller.hpp"
#include "cfguard/sim/hl_planner.hpp"
#include "cfguard/sim/imu.hpp"
#include "cfguard/sim/quadrotor.hpp"
#include "cfguard/sim/scenario.hpp"
#include "cfguard/sim/supervisor.hpp"

namespace cfguard::gateway::sim {

struct SimSummary {
    std::string vehicle;
    double flight_s = 0.0;                    // time airborne
    std::optional<double> landed_at_s;        // first touchdown after having flown
    std::optional<double> touchdown_mps;      // fastest vertical impact with the floor in flight
    bool crashed = false;                     // an impact faster than 1 m/s, or tilted over 90 deg
    std::optional<double> ground_distance_m;  // first override to touchdown, horizontal (truth)
    /// From where the first total Lighthouse outage began (the positions' loss, before the
    /// detector's wait) to touchdown, horizontal (truth); none without an outage.
    std::optional<double> ground_distance_from_loss_m;
};

/// One scalar EKF update of the last tick, as the innovation stream reports it.
struct UpdateRecord {
    enum class Channel : std::uint8_t { kSweep, kHeading };
    Channel channel;
    int sensor;  // 0..3 (0 for heading)
    int basestation;
    double innovation;
    double variance;
};

/// The supervisor phases of an override (thesis Fig. 4.14).
enum class OverridePhase { kNone, kLevelout, kDescent, kLanded, kFreefall };
inline constexpr std::array<std::string_view, 5> kOverridePhaseNames{"none", "levelout", "descent",
                                                                     "landed", "freefall"};

/// The Algorithm-4 setpoints laid over the commander's: set axes override, the rest pass.
ControlSetpoint apply_override(const core::Setpoints& s, ControlSetpoint base);

/// One simulated Crazyflie: physics and motors at 1 kHz, the IMU at 1 kHz, the on-board EKF
/// (predict at 100 Hz on the averaged IMU), Lighthouse V2 with two base stations (a result every
/// 20 ms, alternating stations, each giving 4 sensors x 2 sweeps of angle updates with
/// sigma_R = 1 mrad, then a heading update), the outlier filter, the firmware's cascaded PID
/// controller flying on the EKF's estimate, the scenario's trajectory and fault injections. Writes
/// `cfguard detect`/`arbitrate`/`unbalance` input lines: state at 100 Hz, imu at 500 Hz (the
/// accelerometer before the firmware's 30 Hz low-pass, as cfguard's IMU stream carries it;
/// docs/unbalance.md says why), decks at 2 Hz, and truth.csv rows at 100 Hz. Deterministic for a
/// scenario and seed. Not thread safe.
/// A high-level commander request (port 8, reference §6.4), decoded.
struct HlRequest {
    enum class Kind { kTakeoff, kLand, kStop, kGoTo };
    Kind kind = Kind::kStop;
    Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  // go-to (relative: an offset); height in z
    std::optional<double> yaw_deg;                       // nullopt: keep the current yaw
    bool relative = false;
    double duration_s = 0.0;
};

class Simulator {
public:
    static constexpr std::int64_t kTickUs = 1000;

    Simulator(const Scenario& scenario, std::uint64_t seed);

    /// One 1 kHz tick; lines go to the streams when given.
    void step(std::ostream* telemetry, std::ostream* truth);
    /// Runs to the scenario's duration (or duration_s) and returns the summary.
    SimSummary run(std::ostream& telemetry, std::ostream& truth,
                   std::optional<double> duration_s = std::nullopt);

    [[nodiscard]] std::int64_t t_us() const { return t_us_; }
    [[nodiscard]] const Quadrotor& quadrotor() const { return quad_; }
    [[nodiscard]] const SimSummary& summary() const { return summary_; }

    static void write_truth_header(std::ostream& truth);

    [[nodiscard]] const core::OnboardEkf& ekf() const { return ekf_; }

    /// sigma_R of LH2 sweep angles (reference §9.3, thesis 5.1).
    static constexpr double kSweepStdRad = core::kLh2SweepStdRad;
    /// Heading (yaw error) measurement std (reference §10.3).
    static constexpr double kHeadingStdRad = core::kYawErrorStdRad;

    [[nodiscard]] SupervisorState supervisor_state() const { return supervisor_; }
    /// Whether the supervisor counts the vehicle as flying (flying, warning level-out, or an
    /// override's levelout or descent): the `flying` of the state lines.
    [[nodiscard]] bool flying() const;
    /// The tumble detector's verdict: the `tumbled` of the state lines.
    [[nodiscard]] bool tumbled() const { return tumble_.tumbled(); }
    /// When the first injected fault began [s], scripted overrides not counted (they are what
    /// a detector would decide, not a fault); empty while none has.
    [[nodiscard]] std::optional<double> fault_onset_s() const;
    /// The supervisor bitfield of reference §6.6 (bit 0 canBeArmed ... bit 11 deck fault).
    [[nodiscard]] std::uint16_t supervisor_bits() const;
    [[nodiscard]] const Imu& imu() const { return imu_; }
    /// The controller's collective thrust command (PWM ratio): stabilizer.thrust, the
    /// `thrust` of the state lines.
    [[nodiscard]] double thrust_command() const { return controller_.thrust(); }
    [[nodiscard]] int decks() const { return decks_; }
    /// The Flow deck's down ranger as the firmware logs it (`range.zrange`, mm): the height
    /// with the sensor's noise every 25 ms; 0 without the deck at boot. After the deck is lost
    /// it keeps its last value: the firmware's ranger task waits for a reading that never comes.
    [[nodiscard]] double range_mm() const { return range_mm_; }
    /// The stations whose sweeps reached the estimator within the last 100 ms, as bits: what
    /// stock firmware logs as lighthouse.bsReceive and bsActive (every received station's
    /// sweeps reach the estimator here: no missing geometry or calibration is modelled).
    [[nodiscard]] std::uint16_t basestations_active() const {
        if (lighthouse_deck_lost()) {
            return frozen_stations_;
        }
        std::uint16_t mask = 0;
        for (std::size_t b = 0; b < station_used_us_.size(); ++b) {
            if (t_us_ - station_used_us_[b] <= 100000) {
                mask = static_cast<std::uint16_t>(mask | (1u << b));
            }
        }
        return mask;
    }
    /// The Lighthouse deck (the first boot deck) was lost in flight: no sweeps from then on,
    /// and the station maps keep the value they had.
    [[nodiscard]] bool lighthouse_deck_lost() const { return scenario_.decks >= 1 && decks_ < 1; }
    /// The battery's sag injected by battery_sag faults [V].
    [[nodiscard]] double battery_sag_v() const { return battery_sag_v_; }
    /// The user counter's group and name in the log TOC; empty without one.
    [[nodiscard]] const std::pair<std::string, std::string>& user_counter_toc_name() const {
        return user_counter_toc_name_;
    }
    /// The user module's counter (Scenario::user_counter): counts at 10 Hz from boot.
    [[nodiscard]] double user_counter_value() const {
        return static_cast<double>(user_stopped_us_.value_or(t_us_) / 100000);
    }
    /// The base stations the vehicle's Lighthouse deck sees (geometry and calibration).
    [[nodiscard]] const std::array<core::BaseStation, 2>& stations() const { return stations_; }
    [[nodiscard]] const Scenario& scenario() const { return scenario_; }
    /// The scalar EKF updates made during the last step() (empty on most ticks).
    [[nodiscard]] const std::vector<UpdateRecord>& updates() const { return updates_; }
    /// The latest raw sweep angle of photodiode 0 from station `basestation` (0, 1), as the
    /// deck measured it before the outlier filter: what stock firmware logs as
    /// `lighthouse.rawAngle{bs}{x,y}lh2` (x: sweep 0). 0 until the station was first seen; it
    /// keeps its value while the station is not (the firmware's does too).
    [[nodiscard]] double raw_angle(int basestation, int sweep) const {
        return raw_angles_[static_cast<std::size_t>(basestation & 1)]
                          [static_cast<std::size_t>(sweep & 1)];
    }

    /// An override from outside (the arbiter, through the gateway): the action with `plan`
    /// (its setpoints and timeouts) or, without one, the Algorithm-4 plan for the fault
    /// `reason` from the vehicle's own estimate now. False when it is refused: below levelout,
    /// or another override already running (the thesis' supervisor does not replace a running
    /// plan).
    bool command_override(core::Action action, std::string_view reason,
                          const std::optional<core::EmergencyPlan>& plan = std::nullopt);
    /// New setpoints for the running override (the gateway re-sending its setpoints with
    /// a velocity correction, docs/arbiter.md): the phases and their timeouts stay those of the
    /// first plan. False when no override with a plan is running.
    bool retarget_override(const core::Setpoints& levelout, const core::Setpoints& descent);
    /// The arbiter gives control back (an override of action none): a running levelout ends
    /// and the vehicle flies its own plan again (thesis 4.4's transition back); a later
    /// override may start. False when no levelout runs: a descent is never given back.
    bool release_override();
    /// The supervisor's emergency stop (port 9 or localization): motors off, latched.
    void emergency_stop();
    /// A setpoint from the CRTP commander (ports 3 and 7, reference §6.3): it outranks the
    /// scenario's trajectory (which stands for the high-level commander) from now until
    /// release_setpoint(), and the supervisor's watchdog counts from the latest one (level-out
    /// after 500 ms, free fall after 2000 ms).
    void command_setpoint(const ControlSetpoint& sp);
    /// NOTIFY_SETPOINT_STOP: the scenario's trajectory takes over again.
    void release_setpoint();
    [[nodiscard]] bool commander_has_priority() const { return external_.has_value(); }
    /// The high-level commander. The scenario's trajectory stands for it until a request is
    /// accepted (a land then starts where the trajectory is); from then on its planner flies
    /// the vehicle whenever no CRTP setpoint outranks it, and an idle planner means motors off
    /// (a finished landing). A CRTP setpoint stops the planner, as in the firmware. Returns the
    /// reply's result: 0 accepted, 1 refused by the planner, 16 the supervisor does not allow
    /// flying.
    std::uint8_t high_level(const HlRequest& r);
    [[nodiscard]] HlPlanner::State hl_state() const { return hl_.state(); }

private:
    void apply_faults(double t_s);
    void start_override(const FaultInjection& f);
    void run_supervisor();
    ControlSetpoint supervise(const ControlSetpoint& commander);
    void lighthouse_result(std::ostream* telemetry);
    /// Whether a fault of `type` is active at t_s (and the largest sigma_multiple among them).
    [[nodiscard]] bool fault_active(FaultInjection::Type type, double t_s, double* k,
                                    int basestation = -1) const;
    void write_lines(std::ostream* telemetry, std::ostream* truth);

    Scenario scenario_;
    Quadrotor quad_;
    Imu imu_;
    CascadedController controller_;
    core::OnboardEkf ekf_;
    ComplementaryFilter complementary_;
    std::optional<std::int64_t> user_stopped_us_;  // when a user_check_stop fault froze the counter
    double battery_sag_v_ = 0.0;
    std::array<std::int64_t, 2> station_used_us_{-100000000, -100000000};
    std::uint16_t frozen_stations_ = 0;  // the maps when the Lighthouse deck went
    std::pair<std::string, std::string> user_counter_toc_name_;
    double range_mm_ = 0.0;
    // Their own stream and distribution (a normal distribution caches its second value): the
    // ranger changes no other draw.
    std::mt19937_64 range_rng_;
    std::normal_distribution<double> range_unit_{0.0, 1.0};
    std::array<core::BaseStation, 2> stations_;
    core::LighthouseOutlierFilter outlier_filter_;
    std::mt19937_64 lighthouse_rng_;
    std::normal_distribution<double> unit_{0.0, 1.0};
    Eigen::Vector3d acc_sum_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyro_sum_ = Eigen::Vector3d::Zero();
    int imu_count_ = 0;
    int next_station_ = 0;
    std::array<std::array<double, 2>, 2> raw_angles_{};  // [station][sweep], photodiode 0
    std::array<double, 16> sweep_noise_{};  // [station][sensor][sweep]: the AR(1) state [rad]
    SupervisorState supervisor_ = SupervisorState::kNotInitialized;
    TumbleDetector tumble_;
    bool armed_ = false;
    bool crashed_flag_ = false;
    std::int64_t motors_last_on_us_ = -1;
    std::int64_t state_entered_us_ = 0;
    bool override_started_ = false;
    bool override_landed_ = false;
    bool override_released_ = false;  // asked back during its levelout: the supervisor flies on
    core::Action override_action_ = core::Action::kNone;
    core::EmergencyPlan plan_{};
    core::HoverThrustEstimate hover_;  // the supervisor's, for plans of its own
    std::int64_t override_start_us_ = 0;
    Eigen::Vector3d override_start_pos_ = Eigen::Vector3d::Zero();
    std::optional<Eigen::Vector3d> positions_lost_pos_;  // where the first total outage began
    std::int64_t t_us_ = 0;
    std::uint64_t tick_ = 0;
    int decks_;
    std::vector<bool> fault_applied_;
    std::vector<double> fault_started_s_;  // when each fault began (its time or its trigger)
    double previous_y_m_ = 0.0;
    std::string active_faults_ = "none";
    std::vector<UpdateRecord> updates_;
    bool emergency_stopped_ = false;
    bool has_flown_ = false;
    bool touchdown_bump_ = false;              // the descent's accelerometer saw the floor
    std::optional<ControlSetpoint> external_;  // the CRTP commander's latest setpoint
    HlPlanner hl_;
    bool hl_in_control_ = false;  // the planner, not the scenario, is the high-level commander
    std::int64_t external_at_us_ = 0;
    double external_yaw_deg_ = 0.0;   // its yaw target, integrated in yaw-rate mode
    std::uint64_t impacts_seen_ = 0;  // floor impacts already counted
    SimSummary summary_;
};

/// The one-line JSON summary `cfguard-sim run` prints.
std::string summary_to_json(const SimSummary& s);

}  // namespace cfguard::gateway::sim
