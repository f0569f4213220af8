// SPDX-License-Identifier: Apache-2.0
#include "unbalance_adapter.hpp"

#include "cfguard/core/fault_kind.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {

UnbalanceAdapter::UnbalanceAdapter(const core::UnbalanceConfig& config, std::string source)
    : bank_(config, 1000000), source_(std::move(source)) {}

std::vector<std::string> UnbalanceAdapter::vehicles() const {
    std::vector<std::string> v;
    for (const auto& [name, seq] : seq_) {
        v.push_back(name);
    }
    return v;
}

void UnbalanceAdapter::on_imu(const msg::ImuBatch& b, const dds::SampleMeta& meta,
                              std::vector<msg::UnbalanceHealth>& health,
                              std::vector<msg::FaultEvent>& faults) {
    const std::string vehicle = b.vehicle().c_str();
    seq_.try_emplace(vehicle, 0);
    for (const auto& s : b.samples()) {
        scratch_.clear();
        const auto& a = s.acc_mps2();
        const auto& p = s.pwm();
        bank_.process(s.t_us(), vehicle, {a[0], a[1], a[2]},
                      {static_cast<double>(p[0]), static_cast<double>(p[1]),
                       static_cast<double>(p[2]), static_cast<double>(p[3])},
                      scratch_);
        for (const auto& r : scratch_) {
            msg::UnbalanceHealth h;
            h.vehicle(vehicle);
            h.t_us(r.t_us);
            for (const double mr : r.estimate.unbalance_mg_mm) {
                h.mr_mg_mm().push_back(static_cast<float>(mr));
            }
            h.flagged(r.estimate.damaged);
            h.confidence(static_cast<float>(r.estimate.confidence));
            health.push_back(h);
            int& last = flagged_[vehicle];
            if (r.estimate.damaged == last) {
                continue;
            }
            msg::FaultEvent f;
            f.vehicle(vehicle);
            wire::put(f.kind(), core::to_string(core::FaultKind::kUnbalance));
            f.detector("unbalance");
            f.channel(r.estimate.damaged != 0 ? "propeller " + std::to_string(r.estimate.damaged)
                                              : "propeller " + std::to_string(last));
            wire::put(f.source(), source_);
            f.active(r.estimate.damaged != 0);
            const int prop = r.estimate.damaged != 0 ? r.estimate.damaged : last;
            f.statistic(r.estimate.unbalance_mg_mm[static_cast<std::size_t>(prop - 1)]);
            f.threshold(r.estimate.confidence);
            f.t_us(r.t_us);
            f.seq(++seq_[vehicle]);
            f.hops().telemetry_received_ns(b.received_ns());
            f.hops().telemetry_published_ns(static_cast<std::uint64_t>(meta.source_ns));
            f.hops().detected_ns(dds::now_ns());
            faults.push_back(std::move(f));
            last = r.estimate.damaged;
        }
    }
}

}  // namespace cfguard::svc
