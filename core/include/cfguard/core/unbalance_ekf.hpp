// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "cfguard/core/biquad.hpp"
#include "cfguard/core/crazyflie_model.hpp"
#include "cfguard/core/vehicle_clock.hpp"
#include "cfguard/core/vehicle_table.hpp"

namespace cfguard::core {

inline constexpr int kPropellers = 4;

/// Tuning of the propeller-unbalance estimator (docs/unbalance.md says how it was chosen).
struct UnbalanceConfig {
    double rate_hz = 500.0;             // EKF rate in vehicle time [Hz] (thesis 4.5), 50..5000
    double highpass_hz = 1.0;           // accelerometer x, y high-pass [Hz], < rate/2
    double mass_kg = kCrazyflieMassKg;  // m_b, > 0
    double kf = kThrustCoefficient;     // k_f [N s^2/rad^2], > 0
    double delta0_mg_mm = 50.0;  // initial guess of every m*r [mg mm] (Delta_0 of (4.21)), > 0
    double sigma_d0_mps2 = 0.5;  // initial guess of the noise std [m/s^2] (4.22), > 0
    double p0_delta = 1.0;       // initial variance of each x_i [log^2], > 0
    double p0_noise = 1.0;       // initial variance of x_{Np+1} [log^2], > 0
    double q_delta = 0.02;       // q_Delta of (4.26) [log / sqrt(s)], >= 0
    double q_noise = 0.05;       // q_d of (4.26) [log / sqrt(s)], >= 0
    double r_rel = 1.0;          // measurement std relative to the predicted y, > 0
    double flag_mg_mm = 150.0;   // a propeller is named only above this m*r [mg mm], > 0
    double flag_ratio = 2.0;     // ... and this many times the second largest, >= 1

    bool operator==(const UnbalanceConfig&) const = default;
};

struct UnbalanceEstimate {
    std::array<double, kPropellers> unbalance_mg_mm{};  // decoded m*r per propeller, (4.21)
    double noise_std_mps2 = 0.0;                        // decoded sigma_d, (4.22)
    int damaged = 0;          // 1..4 (as motors m1..m4), 0 when none stands out
    double confidence = 0.0;  // probability the answer in `damaged` holds, from the covariance
    std::uint64_t steps = 0;
};

/// The (Np+1)-state EKF of thesis 4.5 after Ghalamchi et al.: states x_i with
/// e^{x_i} = Delta_i / Delta_0 (4.21) and e^{x_5} = sigma_d / sigma_d0 (4.22), measurement
/// y = a_x^2 + a_y^2 of the high-passed accelerometer (4.19) against
/// h(x) = sum f_i^2 e^{2x_i} Delta_0^2 + 2 e^{2x_5} sigma_d0^2 (4.23), Jacobian (4.24)-(4.25),
/// random-walk process noise (4.26). Motor forces come from PWM by (3.13). The measurement
/// noise is R = (r_rel h)^2: y is a squared norm whose spread grows with its mean. The
/// covariance update is in Joseph form and symmetrised; states are kept within +-20 so that no
/// exponential overflows, and non-finite input is skipped and counted. Not thread safe.
class UnbalanceEkf {
public:
    using Vector = Eigen::Matrix<double, kPropellers + 1, 1>;
    using Matrix = Eigen::Matrix<double, kPropellers + 1, kPropellers + 1>;

    explicit UnbalanceEkf(const UnbalanceConfig& config);

    /// One IMU sample (any rate >= rate_hz): the first sample at or after each 1/rate_hz tick
    /// is high-passed and runs one EKF step. Returns true when a step ran.
    bool update(std::int64_t t_us, const std::array<double, 3>& acc_mps2,
                const std::array<double, kPropellers>& pwm);
    /// One EKF step on a measurement y [m^2/s^4] and motor forces [N] (after filtering).
    void step(double y, const std::array<double, kPropellers>& force_n);
    void reset();

    [[nodiscard]] UnbalanceEstimate estimate() const;
    [[nodiscard]] const Vector& state() const { return x_; }
    [[nodiscard]] const Matrix& covariance() const { return p_; }
    [[nodiscard]] std::uint64_t skipped() const { return skipped_; }

private:
    UnbalanceConfig config_;
    double delta0_;  // Delta_0 [1/kg]
    double dt_s_;
    std::int64_t period_us_;
    Matrix q_;
    Vector x_;
    Matrix p_;
    Biquad hp_x_;
    Biquad hp_y_;
    bool started_ = false;
    std::int64_t next_tick_us_ = 0;
    std::uint64_t steps_ = 0;
    std::uint64_t skipped_ = 0;
};

/// Unbalance estimators for any number of vehicles, with the time rules of the detector
/// engine (up to 1 s back: rejected; further: reboot, estimator restarts). Non-finite
/// accelerations or PWM are rejected as non_finite, PWM outside 0..65535 as out_of_range.
/// With report_every_us > 0 an estimate is reported every that many microseconds of each
/// vehicle's time. Not thread safe.
class UnbalanceBank : public CountsSamples {
public:
    struct Report {
        std::int64_t t_us;
        std::string_view vehicle;
        UnbalanceEstimate estimate;
    };

    UnbalanceBank(UnbalanceConfig config, std::int64_t report_every_us);
    ~UnbalanceBank();
    UnbalanceBank(const UnbalanceBank&) = delete;
    UnbalanceBank& operator=(const UnbalanceBank&) = delete;

    bool process(std::int64_t t_us, std::string_view vehicle, const std::array<double, 3>& acc,
                 const std::array<double, kPropellers>& pwm, std::vector<Report>& out);
    /// The latest estimate of every vehicle, sorted by vehicle id.
    [[nodiscard]] std::vector<Report> final_estimates() const;

    [[nodiscard]] std::size_t vehicle_count() const { return vehicles_.size(); }

private:
    struct Vehicle;
    UnbalanceConfig config_;
    std::int64_t report_every_us_;
    VehicleTable<Vehicle> vehicles_;
};

}  // namespace cfguard::core
