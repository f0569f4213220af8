// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/run_test.hpp"

namespace cfguard::core {

FaultChange RunTest::on_violation(std::int64_t t_us) {
    last_violation_us_ = t_us;
    if (active_) {
        return FaultChange::kNone;
    }
    const int n = config_.violations < 1                ? 1
                  : config_.violations > kMaxViolations ? kMaxViolations
                                                        : config_.violations;
    if (count_ == n) {
        head_ = (head_ + 1) % kMaxViolations;
        --count_;
    }
    times_[(head_ + count_) % kMaxViolations] = t_us;
    ++count_;
    if (count_ == n && t_us - times_[head_] <= config_.window_us) {
        active_ = true;
        count_ = 0;
        head_ = 0;
        return FaultChange::kActivated;
    }
    return FaultChange::kNone;
}

FaultChange RunTest::on_update(std::int64_t t_us) {
    if (active_ && t_us - last_violation_us_ >= config_.clear_after_us) {
        active_ = false;
        return FaultChange::kCleared;
    }
    return FaultChange::kNone;
}

void RunTest::reset() {
    head_ = 0;
    count_ = 0;
    active_ = false;
    last_violation_us_ = 0;
}

}  // namespace cfguard::core
