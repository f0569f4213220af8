// SPDX-License-Identifier: Apache-2.0
#include "unbalance_node.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <mutex>
#include <thread>

#include "cfguard/wire/wire.hpp"
#include "service.hpp"
#include "unbalance_adapter.hpp"

namespace cfguard::svc {

using namespace std::chrono_literals;

int run_unbalance_node(int argc, char** argv) {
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
    UnbalanceAdapter core(config.unbalance, me);
    bool ok = true;
    FaultWriters writers = fault_writers(*participant, ok);
    auto health = require(
        participant->writer<msg::UnbalanceHealth>(dds::topic::kUnbalance, "health_writer"), ok);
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
            writers.faults->write(x);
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
    HeartbeatWriter beat(std::move(writers.heartbeat), me, "unbalance", 100ms,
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
    writers.faults.reset();
    beat.close();
    return 0;
}

}  // namespace cfguard::svc
