// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/outage_monitor.hpp"
#include "cfguard/core/time.hpp"

#include <algorithm>

namespace cfguard::core {

OutageMonitor::OutageMonitor(const OutageConfig& config)
    : config_(config), clock_(config.evaluate_hz) {}

std::int64_t OutageMonitor::silent_since(const Slot& s) const {
    return std::max({s.last_update_us, flying_since_us_, gap_end_us_});
}

std::int64_t OutageMonitor::deadline(const Slot& s) const { return silent_since(s) + s.timeout_us; }

void OutageMonitor::activate(Slot& s, std::size_t channel, std::int64_t at_us,
                             std::vector<OutageChange>& out) const {
    s.active = true;
    const auto silent_us = at_us - silent_since(s);
    out.push_back({at_us, channel, true, to_seconds(silent_us), to_seconds(s.timeout_us)});
}

void OutageMonitor::advance(std::int64_t t_us, std::vector<OutageChange>& out) {
    if (!config_.enabled || !flying_) {
        return;
    }
    const auto first = out.size();
    for (std::size_t i = 0; i < slots_.size(); ++i) {
        Slot& s = slots_[i];
        if (!s.watched || s.active) {
            continue;
        }
        if (const auto tick = clock_.tick_before(deadline(s), t_us)) {
            activate(s, i, *tick, out);
        }
    }
    std::stable_sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
                     [](const OutageChange& a, const OutageChange& b) { return a.t_us < b.t_us; });
}

void OutageMonitor::on_update(std::int64_t t_us, std::size_t channel, std::string_view name,
                              std::vector<OutageChange>& out) {
    if (!config_.enabled) {
        return;
    }
    Slot& s = slot(channel, name);
    s.last_update_us = t_us;
    if (s.active) {
        s.active = false;
        out.push_back({t_us, channel, false, 0.0, to_seconds(s.timeout_us)});
    }
}

OutageMonitor::Slot& OutageMonitor::slot(std::size_t channel, std::string_view name) {
    if (channel >= slots_.size()) {
        slots_.resize(channel + 1);
    }
    Slot& s = slots_[channel];
    if (!s.seen) {
        s.seen = true;
        s.watched = config_.all_channels;
        s.timeout_us = config_.timeout_us;
        for (const auto& c : config_.channels) {
            if (c.name == name) {
                s.watched = true;
                s.timeout_us = c.timeout_us;
            }
        }
    }
    return s;
}

void OutageMonitor::expect(std::size_t channel, std::string_view name) {
    if (config_.enabled) {
        slot(channel, name);  // last_update_us 0: silent since take-off
    }
}

void OutageMonitor::on_flying(std::int64_t t_us, bool flying, std::vector<OutageChange>& out) {
    if (flying && !flying_) {
        flying_since_us_ = t_us;
    }
    if (!flying && flying_) {
        for (std::size_t i = 0; i < slots_.size(); ++i) {
            if (slots_[i].active) {
                slots_[i].active = false;
                out.push_back({t_us, i, false, 0.0, to_seconds(slots_[i].timeout_us)});
            }
        }
    }
    flying_ = flying;
}

void OutageMonitor::evaluate(std::int64_t t_us, std::vector<OutageChange>& out) {
    if (!config_.enabled || !flying_) {
        return;
    }
    for (std::size_t i = 0; i < slots_.size(); ++i) {
        Slot& s = slots_[i];
        if (s.watched && !s.active && deadline(s) <= t_us) {
            activate(s, i, t_us, out);
        }
    }
}

void OutageMonitor::resume(std::int64_t t_us) { gap_end_us_ = std::max(gap_end_us_, t_us); }

void OutageMonitor::reset() {
    slots_.clear();
    flying_ = false;
    flying_since_us_ = 0;
    gap_end_us_ = 0;
}

bool OutageMonitor::active(std::size_t channel) const {
    return channel < slots_.size() && slots_[channel].active;
}

}  // namespace cfguard::core
