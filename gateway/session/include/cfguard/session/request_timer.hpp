// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <chrono>
#include <optional>

namespace cfguard::gateway::session {

/// How long a request waits for its reply before it is sent again: the round trip measured on
/// this link, as TCP measures it (RFC 6298: SRTT + 4 RTTVAR, from replies to first sends only,
/// since a reply to a resent request could answer either send), doubled at each timeout, within
/// [kMinWait, max_wait]. Before any round trip is measured it is max_wait, the configured
/// request timeout. On a fast link a lost request or reply then costs tens of milliseconds, not
/// the 200 ms the official client waits; how long a request is waited for in all is the
/// caller's, and unchanged. Pure: the caller measures the time.
class RequestTimer {
public:
    using duration = std::chrono::microseconds;
    static constexpr duration kMinWait{40000};  // a vehicle under load answers within this

    explicit RequestTimer(duration max_wait) : max_(max_wait), wait_(max_wait) {}

    /// What a send waits for its reply now.
    [[nodiscard]] duration wait() const { return wait_; }
    /// A send got no reply within wait(): the next waits twice as long (up to max_wait).
    void on_timeout() { wait_ = std::min(max_, 2 * wait_); }
    /// A reply to a first send came `rtt` after it.
    void on_round_trip(duration rtt) {
        if (!srtt_) {
            srtt_ = rtt;
            rttvar_ = rtt / 2;
        } else {
            const duration error = *srtt_ > rtt ? *srtt_ - rtt : rtt - *srtt_;
            rttvar_ = (3 * rttvar_ + error) / 4;
            srtt_ = (7 * *srtt_ + rtt) / 8;
        }
        wait_ = std::clamp(*srtt_ + 4 * rttvar_, std::min(kMinWait, max_), max_);
    }

private:
    duration max_;
    duration wait_;
    std::optional<duration> srtt_;
    duration rttvar_{0};
};

}  // namespace cfguard::gateway::session
