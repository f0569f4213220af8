// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/residual_detector.hpp"

namespace cfguard::core {

std::optional<double> arl0_of(const ResidualConfig& c, std::string_view channel) {
    for (const auto& ch : c.channels) {
        if (ch.name == channel) {
            return ch.arl0_s;
        }
    }
    return std::nullopt;
}

ResidualDetector::ResidualDetector(const ResidualConfig& config)
    : config_(config), speed_lp_(FilterKind::kLowPass, config.cutoff_hz, config.sample_hz) {
    channels_.reserve(config_.channels.size());
    for (const auto& c : config_.channels) {
        channels_.emplace_back(c, config_.clear_after_us);
    }
}

std::optional<std::size_t> ResidualDetector::channel_index(std::string_view name) const {
    for (std::size_t i = 0; i < config_.channels.size(); ++i) {
        if (config_.channels[i].name == name) {
            return i;
        }
    }
    return std::nullopt;
}

double ResidualDetector::threshold(std::size_t channel) const {
    const auto& t = config_.channels[channel].threshold;
    return t.slope * speed_lp_.value() + t.intercept;
}

ResidualStep ResidualDetector::on_update(std::int64_t t_us, std::size_t channel, double nis) {
    return channels_[channel].update(t_us, nis, threshold(channel));
}

void ResidualDetector::reset() {
    speed_lp_.reset();
    for (auto& c : channels_) {
        c.reset();
    }
}

}  // namespace cfguard::core
