// SPDX-License-Identifier: Apache-2.0
#include "service.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <csignal>

namespace cfguard::svc {

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }
}  // namespace

void add_service_options(CLI::App& app, ServiceOptions& o) {
    app.add_option("--domain", o.dds.domain, "DDS domain id (default $CFGUARD_DOMAIN or 0)")
        ->check(CLI::Range(0, 232));
    app.add_option("--qos", o.dds.qos_file,
                   "QoS profile file (default $FASTRTPS_DEFAULT_PROFILES_FILE or "
                   "config/qos/cfguard.xml)");
    app.add_option("--partition", o.dds.partitions, "DDS partition; repeatable");
    app.add_option("--config", o.config_path,
                   "Config file (config/detectors.json format; default: built-in defaults)")
        ->check(CLI::ExistingFile);
}

void install_stop_handlers() {
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
}

const std::atomic<bool>& stop_requested() { return g_stop; }

void log_fatal(const std::string& what) { spdlog::critical("{}", what); }

}  // namespace cfguard::svc
