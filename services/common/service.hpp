// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/dds/dds.hpp"

namespace CLI {
class App;
}

namespace cfguard::svc {

/// The options every DDS service takes: domain, QoS file, partitions, config file.
struct ServiceOptions {
    dds::ParticipantOptions dds;
    std::string config_path;  // empty: built-in defaults (identical to config/detectors.json)
};
void add_service_options(CLI::App& app, ServiceOptions& o);

/// SIGINT and SIGTERM set the flag; services stop their loop and shut down in order.
void install_stop_handlers();
const std::atomic<bool>& stop_requested();

void log_fatal(const std::string& what);

/// Unwraps a writer/reader creation result, logging the reason on failure.
template <class T>
std::unique_ptr<T> require(std::variant<std::unique_ptr<T>, std::string> v, bool& ok) {
    if (auto* e = std::get_if<std::string>(&v)) {
        log_fatal(*e);
        ok = false;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<T>>(v));
}

}  // namespace cfguard::svc
