// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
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

/// Samples handed from DDS threads to a service's one processing thread, which keeps the core
/// objects single-threaded (as they are written).
template <class... T>
class Inbox {
public:
    using Item = std::variant<T...>;
    struct Entry {
        Item item;
        dds::SampleMeta meta;
        std::chrono::steady_clock::time_point arrived;
    };
    void push(Item item, const dds::SampleMeta& meta) {
        {
            std::lock_guard lock(m_);
            q_.push_back({std::move(item), meta, std::chrono::steady_clock::now()});
        }
        cv_.notify_one();
    }
    /// Everything queued, waiting up to `timeout` for the first.
    std::deque<Entry> take(std::chrono::milliseconds timeout) {
        std::unique_lock lock(m_);
        cv_.wait_for(lock, timeout, [&] { return !q_.empty(); });
        std::deque<Entry> out;
        out.swap(q_);
        return out;
    }

private:
    std::mutex m_;
    std::condition_variable cv_;
    std::deque<Entry> q_;
};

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
