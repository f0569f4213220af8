// SPDX-License-Identifier: Apache-2.0
#include "unbalance_service.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <mutex>
#include <thread>

#include "cfguard/core/fault_kind.hpp"
#include "cfguard/wire/wire.hpp"
#include "service.hpp"

namespace cfguard::svc {

using namespace std::chrono_literals;

UnbalanceCore::UnbalanceCore(const core::UnbalanceConfig& config, std::string source)
    : bank_(config, 1000000), source_(std::move(source)) {}

std::vector<std::string> UnbalanceCore::vehicles() const {
    std::vector<std::string> v;
    for (const auto& [name, seq] : seq_) {
        v.push_back(name);
    }
    return v;
}

void UnbalanceCore::on_imu(const msg::ImuBatch& b, const dds::SampleMeta& meta,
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

int run_unbalance_service(int argc, char** argv) {
    CLI::App cli{
        "cfguard-unbalance: the propeller-unbalance estimator of thesis 4.5 on DDS: "
        "subscribes IMU batches, publishes the estimate once a second "
        "(cfguard/health/unbalance) and an unbalance fault event when a propeller is "
        "named damaged"};
    ServiceOptions o;
    o.dds.service = "cfguard-unbalance";
    add_service_options(cli, o);
    auto started_service = start_service(cli, o, argc, argv);
    if (const int* rc = std::get_if<int>(&started_service)) {
        return *rc;
    }
    auto& [participant, config] = std::get<Started>(started_service);
    const std::string me = participant->name();
    UnbalanceCore core(config.unbalance, me);
    bool ok = true;
    auto health = require(
        participant->writer<msg::UnbalanceHealth>(dds::topic::kUnbalance, "health_writer"), ok);
    auto faults =
        require(participant->writer<msg::FaultEvent>(dds::topic::kFault, "fault_writer"), ok);
    auto heartbeat = require(
        participant->writer<msg::Heartbeat>(dds::topic::kHeartbeat, "heartbeat_writer"), ok);
    if (!ok) {
        return 2;
    }
    std::mutex mutex;
    const auto on_imu = [&](msg::ImuBatch&& b, const dds::SampleMeta& meta) {
        std::vector<msg::UnbalanceHealth> h;
        std::vector<msg::FaultEvent> f;
        {
            std::lock_guard lock(mutex);
            core.on_imu(b, meta, h, f);
        }
        for (const auto& x : h) {
            health->write(x);
        }
        for (const auto& x : f) {
            faults->write(x);
            spdlog::info("{}: {} unbalance {} on {} ({:.0f} mg mm, confidence {:.2f})", me,
                         x.vehicle().c_str(), x.active() ? "active" : "cleared",
                         x.channel().c_str(), x.statistic(), x.threshold());
        }
    };
    auto imu =
        require(participant->reader<msg::ImuBatch>(dds::topic::kImu, "imu_reader", on_imu), ok);
    if (!ok) {
        return 2;
    }
    install_stop_handlers();
    spdlog::info("{}: running (unbalance estimator)", me);
    HeartbeatWriter beat(std::move(heartbeat), me, "unbalance", 100ms,
                         std::chrono::steady_clock::now());
    while (!stop_requested().load()) {
        std::this_thread::sleep_for(100ms);
        const auto now = std::chrono::steady_clock::now();
        if (!beat.due(now)) {
            continue;
        }
        std::vector<std::string> vehicles;
        {
            std::lock_guard lock(mutex);
            vehicles = core.vehicles();
        }
        beat.beat(now, vehicles);
    }
    imu.reset();
    spdlog::info("{}: stopping: {} IMU samples accepted, {} vehicles", me,
                 core.bank().counters().accepted, core.bank().vehicle_count());
    health.reset();
    faults.reset();
    beat.close();
    return 0;
}

}  // namespace cfguard::svc
