// SPDX-License-Identifier: Apache-2.0
// The injected faults as they act on the vehicle and its measurements: the Lighthouse sweeps
// with their noise and outages, decks, motors, the battery.
#include "cfguard/sim/simulator.hpp"

#include <cmath>
#include <numbers>

#include "simulator_internal.hpp"

namespace cfguard::gateway::sim {

using detail::emit;

std::optional<double> Simulator::fault_onset_s() const {
    std::optional<double> first;
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        if (fault_applied_[i] && scenario_.faults[i].type != FaultInjection::Type::kOverride &&
            (!first || fault_started_s_[i] < *first)) {
            first = fault_started_s_[i];
        }
    }
    return first;
}

bool Simulator::fault_active(FaultInjection::Type type, double t_s, double* k,
                             int basestation) const {
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        const FaultInjection& f = scenario_.faults[i];
        const double start = fault_started_s_[i];
        if (f.type == type && start >= 0.0 && t_s >= start &&
            (!f.duration_s || t_s < start + *f.duration_s) &&
            (basestation < 0 || f.basestation < 0 || f.basestation == basestation)) {
            if (k != nullptr) {
                *k = std::max(*k, f.sigma_multiple);
            }
            return true;
        }
    }
    return false;
}

void Simulator::lighthouse_result(std::ostream* telemetry) {
    const double t_s = static_cast<double>(t_us_) / 1e6;
    if (fault_active(FaultInjection::Type::kLighthouseOutage, t_s, nullptr) ||
        scenario_.occlusion.blocks(quad_.state().pos_m) || lighthouse_deck_lost()) {
        return;
    }
    const int b = next_station_;
    next_station_ = 1 - next_station_;
    double k = 0.0;
    static_cast<void>(fault_active(FaultInjection::Type::kSweepNoise, t_s, &k, b));
    if (fault_active(FaultInjection::Type::kPartialOutage, t_s, nullptr, b) ||
        scenario_.occlusion.stations[static_cast<std::size_t>(b)]) {
        return;  // this station's light does not reach the deck
    }
    const core::BaseStation& bs = stations_[b];
    const RigidState& truth = quad_.state();
    const Eigen::Matrix3d r_true = truth.att.toRotationMatrix();
    const auto t = static_cast<long long>(t_us_);
    for (int sensor = 0; sensor < 4; ++sensor) {
        const Eigen::Vector3d offset(core::kDeckSensorsXY[sensor][0],
                                     core::kDeckSensorsXY[sensor][1], 0.0);
        for (int sweep = 0; sweep < 2; ++sweep) {
            const auto real = core::sweep_angle(bs, truth.pos_m + r_true * offset, sweep);
            const Eigen::Vector3d est_point = ekf_.position() + ekf_.attitude() * offset;
            const auto predicted = core::sweep_angle(bs, est_point, sweep);
            if (!real || !predicted) {
                continue;
            }
            // The measurement noise, white or AR(1) with the same variance (with phi = 0 the very
            // draws of the white noise); thesis 5.1: the injected noise enters before the
            // outlier filter.
            const double phi = scenario_.sweep_noise_ar1;
            double& e = sweep_noise_[static_cast<std::size_t>(b * 8 + sensor * 2 + sweep)];
            e = phi * e + std::sqrt(1.0 - phi * phi) * kSweepStdRad * unit_(lighthouse_rng_);
            const double measured = real->angle + e + k * kSweepStdRad * unit_(lighthouse_rng_);
            if (sensor == 0) {
                raw_angles_[static_cast<std::size_t>(b)][static_cast<std::size_t>(sweep)] =
                    measured;
            }
            const double error = measured - predicted->angle;
            const Eigen::Vector3d sr = bs.rot.transpose() * (est_point - bs.pos_m);
            if (!outlier_filter_.validate(t_us_ / 1000, std::hypot(sr.x(), sr.y()), error)) {
                continue;
            }
            core::OnboardEkf::Vector9 h = core::OnboardEkf::Vector9::Zero();
            h.segment<3>(0) = predicted->jacobian;
            const core::ScalarUpdate u = ekf_.update(error, h, kSweepStdRad);
            updates_.push_back(
                {UpdateRecord::Channel::kSweep, sensor, b, u.innovation, u.variance});
            if (telemetry != nullptr) {
                emit(*telemetry,
                     R"({"t_us":%lld,"vehicle":"%s","type":"update","channel":"sweep",)"
                     R"("sensor":%d,"basestation":%d,"innovation":%.9g,"variance":%.9g})"
                     "\n",
                     t, scenario_.vehicle.c_str(), sensor, b, u.innovation, u.variance);
            }
        }
    }
    // Heading: the yaw the deck's beams give, against the estimate's (reference §10.3).
    const auto yaw_of = [](const Eigen::Quaterniond& q) {
        const Eigen::Vector3d fwd = q * Eigen::Vector3d::UnitX();
        return std::atan2(fwd.y(), fwd.x());
    };
    double kh = 0.0;
    static_cast<void>(fault_active(FaultInjection::Type::kHeadingNoise, t_s, &kh));
    const double measured_yaw = yaw_of(truth.att) + kHeadingStdRad * unit_(lighthouse_rng_) +
                                kh * kHeadingStdRad * unit_(lighthouse_rng_);
    const double error =
        std::remainder(measured_yaw - yaw_of(ekf_.attitude()), 2.0 * std::numbers::pi);
    core::OnboardEkf::Vector9 h = core::OnboardEkf::Vector9::Zero();
    h[8] = 1.0;
    const core::ScalarUpdate u = ekf_.update(error, h, kHeadingStdRad);
    updates_.push_back({UpdateRecord::Channel::kHeading, 0, b, u.innovation, u.variance});
    if (telemetry != nullptr) {
        emit(*telemetry,
             R"({"t_us":%lld,"vehicle":"%s","type":"update","channel":"heading",)"
             R"("basestation":%d,"innovation":%.9g,"variance":%.9g})"
             "\n",
             t, scenario_.vehicle.c_str(), b, u.innovation, u.variance);
    }
}

void Simulator::apply_faults(double t_s) {
    const double y = quad_.state().pos_m.y();
    for (std::size_t i = 0; i < scenario_.faults.size(); ++i) {
        const FaultInjection& f = scenario_.faults[i];
        if (fault_applied_[i] || t_s < f.at_s) {
            continue;
        }
        if (f.trigger_y_m) {
            // Thesis 5.1: from the moment the vehicle crosses the line (after at_s), either way.
            const double line = *f.trigger_y_m;
            const bool crossed =
                (previous_y_m_ < line && y >= line) || (previous_y_m_ > line && y <= line);
            if (!crossed) {
                continue;
            }
        }
        fault_applied_[i] = true;
        fault_started_s_[i] = t_s;
        std::string label;
        switch (f.type) {
            case FaultInjection::Type::kUnbalance:
                quad_.set_unbalance(f.propeller - 1, f.mg_mm);
                label = "unbalance_p" + std::to_string(f.propeller);
                break;
            case FaultInjection::Type::kMotorFailure:
                quad_.set_motor_failed(f.propeller - 1, true);
                label = "motor_failure_p" + std::to_string(f.propeller);
                break;
            case FaultInjection::Type::kDeckDetach:
                if (decks_ == 1) {
                    // The Lighthouse deck (the first attached) goes: the firmware refreshes its
                    // station maps only while the deck's frames arrive, so they stay as they
                    // were, and no sweep reaches the estimator any more.
                    frozen_stations_ = basestations_active();
                }
                decks_ = std::max(decks_ - 1, 0);
                label = "deck_detach";
                break;
            case FaultInjection::Type::kUserCheckStop:
                user_stopped_us_ = user_stopped_us_.value_or(t_us_);
                label = "user_check_stop";
                break;
            case FaultInjection::Type::kBatterySag:
                battery_sag_v_ += f.volts;
                label = "battery_sag";
                break;
            case FaultInjection::Type::kSweepNoise:
                label = "sweep_noise";
                break;
            case FaultInjection::Type::kLighthouseOutage:
                if (!positions_lost_pos_) {
                    positions_lost_pos_ = quad_.state().pos_m;
                }
                label = "lighthouse_outage";
                break;
            case FaultInjection::Type::kOverride:
                start_override(f);
                label = "override";
                break;
            case FaultInjection::Type::kHeadingNoise:
                label = "heading_noise";
                break;
            case FaultInjection::Type::kPartialOutage:
                label = "partial_outage_bs" + std::to_string(f.basestation);
                break;
            case FaultInjection::Type::kTumble:
                // Flipped over in an instant: what a collision does.
                quad_.mutable_state().att =
                    quad_.state().att *
                    Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX());
                label = "tumble";
                break;
        }
        active_faults_ = active_faults_ == "none" ? label : active_faults_ + "+" + label;
    }
    previous_y_m_ = y;
}

}  // namespace cfguard::gateway::sim
