// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <string>
#include <vector>

#include "cfguard/core/unbalance_ekf.hpp"
#include "cfguard/dds/dds.hpp"

namespace cfguard::svc {

/// The unbalance service on the DDS messages, without a participant (the node has it): IMU
/// batches in; once a second of vehicle time per vehicle
/// the estimate (UnbalanceHealth), and an `unbalance` fault event when the verdict names a
/// damaged propeller (cleared when it no longer does).
class UnbalanceAdapter {
public:
    UnbalanceAdapter(const core::UnbalanceConfig& config, std::string source);
    void on_imu(const msg::ImuBatch& b, const dds::SampleMeta& meta,
                std::vector<msg::UnbalanceHealth>& health, std::vector<msg::FaultEvent>& faults);
    [[nodiscard]] std::vector<std::string> vehicles() const;
    [[nodiscard]] const core::UnbalanceBank& bank() const { return bank_; }

private:
    core::UnbalanceBank bank_;
    std::string source_;
    std::map<std::string, int> flagged_;  // the propeller in the last fault event, 0 = none
    std::map<std::string, std::uint64_t> seq_;
    std::vector<core::UnbalanceBank::Report> scratch_;
};

}  // namespace cfguard::svc
