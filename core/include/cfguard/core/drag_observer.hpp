// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "cfguard/core/emergency_strategy.hpp"

namespace cfguard::core {

/// Settings of the drag velocity observer (docs/arbiter.md, "Velocity during an outage").
struct DragObserverConfig {
    bool enabled = true;
    double filter_tau_s = 0.05;      // low-pass applied alike to the accelerometer and velocity
    double memory_s = 30.0;          // the fit forgets with this time constant
    double fresh_position_s = 0.1;   // calibrate only while a position update is this recent
    double min_samples = 200.0;      // effective samples in the fit before it is trusted
    double min_speed_std_mps = 0.1;  // each body axis must have moved this much (std dev)
    double min_drag_per_s = 0.02;    // plausible drag over mass [1/s] (Crazyflie 2.1: ~0.2)
    double max_drag_per_s = 2.0;
    // The estimate's error drifts slowly and the accelerometer's velocity is noisy: the error is
    // tracked by a critically damped second-order filter of this bandwidth, which follows a
    // steadily growing error without lag.
    double error_bandwidth_hz = 1.0;

    bool operator==(const DragObserverConfig&) const = default;
};

/// The horizontal velocity a quadrotor's accelerometer tells, independent of the position
/// system. A quadrotor's accelerometer reads thrust along body z and the rotor drag in the body
/// x-y plane, which is proportional to the body velocity: a_xy = -c v_xy + b (c = drag / mass,
/// b the accelerometer's bias). While position updates flow, the on-board estimate's body
/// velocity is good and the observer fits c and b per axis by least squares (with forgetting);
/// during an outage it inverts the fit: v_xy = (b - a_xy) / c. That does not drift as the
/// on-board filter's dead reckoning does (its prediction has no drag: reference §9.1).
///
/// Angles are ZYX Euler angles in radians, pitch positive nose-up (the firmware logs pitch
/// negated). One instance per vehicle; not thread-safe.
class DragVelocityObserver {
public:
    explicit DragVelocityObserver(const DragObserverConfig& config = {});

    struct AxisFit {
        double drag_per_s = 0.0;  // c
        double bias_mps2 = 0.0;   // b
    };
    struct Calibration {
        std::array<AxisFit, 2> axes{};  // body x, y
        double samples = 0.0;           // effective (forgetting-weighted) sample count
    };

    /// A position measurement (sweep angles, crossing beam, mocap) reached the vehicle's filter.
    void on_position_update(std::int64_t t_us);
    /// One accelerometer sample in the body frame [m/s^2].
    void on_accelerometer(std::int64_t t_us, const std::array<double, 3>& acc_body_mps2);
    /// The on-board estimate: world velocity and attitude. Adds a calibration sample while
    /// position updates are fresh.
    void on_state(std::int64_t t_us, const std::array<double, 3>& vel_world_mps,
                  const std::array<double, 3>& rpy_rad);

    /// The fit, when it is trusted (enough samples, enough motion, plausible drag).
    [[nodiscard]] std::optional<Calibration> calibration() const;
    /// The world x-y velocity the accelerometer tells, at the last state's attitude and body z
    /// velocity; empty while the fit is not trusted.
    [[nodiscard]] std::optional<std::array<double, 2>> velocity_world_xy() const;
    /// What the on-board estimate gets wrong in x-y (estimate minus the accelerometer's, tracked
    /// since positions were lost), to add to world-frame velocity setpoints so that the vehicle
    /// flies the velocity it is told. Zero while positioned; empty while the fit is not trusted.
    [[nodiscard]] std::optional<std::array<double, 2>> estimate_error_xy() const;
    /// Whether position updates are fresh at the last state (the estimate is then trustworthy
    /// and needs no correction).
    [[nodiscard]] bool positioned() const;
    /// Forgets everything but the config (a reconnected vehicle, whose clock may have restarted).
    void reset() { *this = DragVelocityObserver(config_); }

private:
    struct Sums {
        double n = 0.0, x = 0.0, y = 0.0, xx = 0.0, xy = 0.0;
    };
    std::optional<AxisFit> fit(const Sums& s) const;
    void track_error(double dt);

    DragObserverConfig config_;
    std::optional<std::int64_t> last_position_us_;
    std::optional<std::int64_t> last_acc_us_;
    std::optional<std::int64_t> last_state_us_;
    std::array<double, 2> acc_lp_{};
    std::array<double, 2> vel_body_lp_{};
    bool vel_started_ = false;
    std::array<Sums, 2> sums_{};
    std::array<double, 3> vel_world_{};
    std::array<double, 3> rpy_{};
    double vel_body_z_ = 0.0;
    struct Tracker {
        double error = 0.0;  // [m/s]
        double rate = 0.0;   // [m/s^2]
    };
    std::array<Tracker, 2> error_{};  // world x, y; restarted from zero while positioned
    bool tracking_ = false;
};

/// The plan an executor flies while positions are lost and the observer's fit is trusted:
/// `error_xy` (DragVelocityObserver::estimate_error_xy) added to every x and y setpoint in
/// velocity mode, so that the controller, which tracks the vehicle's own estimate, flies the
/// velocity the plan names; and a descent on z velocity that holds roll and pitch at zero after
/// a velocity levelout (Algorithm 4's outage descent, which holds attitude only because the
/// estimate's velocity drifts) holds the corrected x-y velocity zero instead. A raw-thrust
/// descent keeps its level hold. Timeouts and the other axes are left as they are.
EmergencyPlan velocity_corrected(const EmergencyPlan& plan, const std::array<double, 2>& error_xy);

/// The executor's side of the correction for one running plan, asked once per send period:
/// the corrected plan while positions are lost and the observer's fit is trusted; once they are
/// back after a correction, the plan's own setpoints `restore_sends` times (more than once where
/// the messages may be lost), then nothing.
class PlanCorrector {
public:
    enum class Send : std::uint8_t { kNothing, kCorrected, kRestored };

    PlanCorrector(const EmergencyPlan& plan, int restore_sends);

    /// What to send now; its setpoints are setpoints().
    Send step(const DragVelocityObserver& observer);
    [[nodiscard]] const EmergencyPlan& setpoints() const { return setpoints_; }
    /// Corrected at the last step (a kCorrected after a step that was not one starts a
    /// correction).
    [[nodiscard]] bool correcting() const { return correcting_; }
    /// Restores still to send.
    [[nodiscard]] int restores_left() const { return restores_left_; }

private:
    EmergencyPlan plan_;
    EmergencyPlan setpoints_;
    int restore_sends_;
    int restores_left_ = 0;
    bool correcting_ = false;
};

}  // namespace cfguard::core
