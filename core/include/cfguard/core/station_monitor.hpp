// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace cfguard::core {

/// A change of one base station's loss.
struct StationChange {
    std::int64_t t_us;
    int station;      // 0..15, the bit of lighthouse.bsActive
    bool active;      // lost (true) or back or landed (false)
    double silent_s;  // unused for this long when it became active (0 when cleared)
};

/// A vehicle's base stations one by one, from the stations its estimator used in its last
/// status interval (stock firmware's lighthouse.bsActive, or the stations the innovation
/// stream's updates came from in the last 100 ms): a station it used that stays unused for
/// `timeout_us` while flying and while another station is still in use is lost on its own. That is
/// a warning, not an outage: the vehicle still has positions (with every station gone the
/// `lighthouse` outage channel reports instead, and no station is blamed for it). Silence
/// counts from the latest of the station's last use, take-off and the last sample without any
/// station (after an outage the stations come back one at a time); its use again clears the
/// loss, and so does landing. Decided on each state sample (100 Hz). Not thread
/// safe.
class StationMonitor {
public:
    explicit StationMonitor(std::int64_t timeout_us) : timeout_us_(timeout_us) { reset(); }

    void on_sample(std::int64_t t_us, std::uint16_t bs_active, bool flying,
                   std::vector<StationChange>& out);
    void reset();

    [[nodiscard]] bool active(int station) const { return ((lost_ >> station) & 1u) != 0; }
    [[nodiscard]] std::int64_t timeout_us() const { return timeout_us_; }

private:
    std::int64_t timeout_us_;
    std::array<std::int64_t, 16> last_used_us_{};  // -1: never used
    std::uint16_t lost_ = 0;
    bool flying_ = false;
    std::int64_t took_off_us_ = 0;
    std::int64_t none_us_ = -1;  // the last sample with no station in use
};

}  // namespace cfguard::core
