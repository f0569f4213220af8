// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace cfguard::core {

/// Why a sample was refused. Counted, never fatal.
enum class RejectReason : std::uint8_t {
    kNonFinite,      // NaN or infinite value
    kBadVariance,    // innovation variance <= 0
    kOutOfRange,     // a value outside its documented range
    kTimeBackwards,  // vehicle time went back by up to 1 s (more than that is a reboot)
};
inline constexpr std::array<std::string_view, 4> kRejectReasonNames{
    "non_finite", "bad_variance", "out_of_range", "time_backwards"};
inline constexpr std::string_view to_string(RejectReason r) {
    return kRejectReasonNames[static_cast<std::size_t>(r)];
}

/// The vehicle-time guard every per-vehicle consumer applies: time may stay or advance; going
/// back by up to kRebootJumpUs is a bad sample; going back further means the vehicle rebooted
/// and its clock restarted.
class VehicleClock {
public:
    static constexpr std::int64_t kRebootJumpUs = 1000000;
    enum class Check { kInOrder, kBackwards, kReboot };

    [[nodiscard]] Check check(std::int64_t t_us) const {
        if (!has_time_ || t_us >= last_us_) {
            return Check::kInOrder;
        }
        return last_us_ - t_us > kRebootJumpUs ? Check::kReboot : Check::kBackwards;
    }
    void accept(std::int64_t t_us) {
        last_us_ = t_us;
        has_time_ = true;
    }
    void reset() { has_time_ = false; }
    [[nodiscard]] std::int64_t last_us() const { return last_us_; }
    [[nodiscard]] bool has_time() const { return has_time_; }

private:
    std::int64_t last_us_ = 0;
    bool has_time_ = false;
};

/// The counters every per-vehicle consumer keeps: accepted and rejected samples, reboots.
struct SampleCounters {
    std::array<std::uint64_t, kRejectReasonNames.size()> rejected{};
    std::uint64_t accepted = 0;
    std::uint64_t reboots = 0;

    /// Counts a rejection; returns false so callers can `return counters.reject(r);`.
    bool reject(RejectReason r) {
        ++rejected[static_cast<std::size_t>(r)];
        return false;
    }
};

/// Applies the clock rules to a sample at t_us: a backwards sample is counted as rejected, a
/// reboot is counted and restarts the clock. The caller resets its own state on kReboot and
/// accepts the sample (clock.accept) once it has used it.
inline VehicleClock::Check admit_time(VehicleClock& clock, std::int64_t t_us,
                                      SampleCounters& counters) {
    const auto check = clock.check(t_us);
    if (check == VehicleClock::Check::kBackwards) {
        counters.reject(RejectReason::kTimeBackwards);
    } else if (check == VehicleClock::Check::kReboot) {
        ++counters.reboots;
        clock.reset();
    }
    return check;
}

}  // namespace cfguard::core
