// SPDX-License-Identifier: Apache-2.0
#include "cfguard/sim/imu.hpp"

#include <numbers>

namespace cfguard::gateway::sim {

namespace {
std::array<core::Biquad, 3> lowpasses(double cutoff_hz, double rate_hz) {
    return {core::Biquad(core::FilterKind::kLowPass, cutoff_hz, rate_hz),
            core::Biquad(core::FilterKind::kLowPass, cutoff_hz, rate_hz),
            core::Biquad(core::FilterKind::kLowPass, cutoff_hz, rate_hz)};
}
}  // namespace

Imu::Imu(const ImuParams& params, std::uint64_t seed)
    : params_(params),
      rng_(seed),
      acc_lp_(lowpasses(params.acc_lowpass_hz, params.rate_hz)),
      gyro_lp_(lowpasses(params.gyro_lowpass_hz, params.rate_hz)) {}

void Imu::sample(const Eigen::Vector3d& specific_force_mps2, const Eigen::Vector3d& rate_rps,
                 bool at_rest) {
    const Eigen::Vector3d rate_dps = rate_rps * (180.0 / std::numbers::pi);
    Eigen::Vector3d gyro_raw;
    for (int i = 0; i < 3; ++i) {
        acc_raw_[i] = specific_force_mps2[i] + params_.acc_bias_mps2[i] +
                      params_.acc_noise_mps2 * unit_(rng_);
        acc_[i] = acc_lp_[i].update(acc_raw_[i]);
        gyro_raw[i] = rate_dps[i] + params_.gyro_bias_dps[i] + params_.gyro_noise_dps * unit_(rng_);
    }
    if (!bias_found_) {
        if (at_rest && bias_count_ < params_.gyro_bias_samples) {
            bias_sum_ += gyro_raw;
            ++bias_count_;
        }
        bias_found_ = bias_count_ >= params_.gyro_bias_samples || !at_rest;
        if (!bias_found_) {
            gyro_.setZero();
            return;
        }
    }
    const Eigen::Vector3d bias = gyro_bias_estimate_dps();
    for (int i = 0; i < 3; ++i) {
        gyro_[i] = gyro_lp_[i].update(gyro_raw[i] - bias[i]);
    }
}

Eigen::Vector3d Imu::gyro_bias_estimate_dps() const {
    return bias_found_ && bias_count_ > 0 ? Eigen::Vector3d(bias_sum_ / bias_count_)
                                          : Eigen::Vector3d::Zero();
}

}  // namespace cfguard::gateway::sim
