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

void Imu::sample(const Eigen::Vector3d& specific_force_mps2, const Eigen::Vector3d& rate_rps) {
    const Eigen::Vector3d rate_dps = rate_rps * (180.0 / std::numbers::pi);
    for (int i = 0; i < 3; ++i) {
        acc_raw_[i] = specific_force_mps2[i] + params_.acc_bias_mps2[i] +
                      params_.acc_noise_mps2 * unit_(rng_);
        acc_[i] = acc_lp_[i].update(acc_raw_[i]);
        gyro_[i] = gyro_lp_[i].update(rate_dps[i] + params_.gyro_bias_dps[i] +
                                      params_.gyro_noise_dps * unit_(rng_));
    }
}

}  // namespace cfguard::gateway::sim
