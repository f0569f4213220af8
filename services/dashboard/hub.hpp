// SPDX-License-Identifier: Apache-2.0
#pragma once

// Between the DDS side and the pages: the fleet view under one lock and the pages' queues. A DDS
// callback updates the view and queues what it produced for every page; it never waits on a
// page. A page joins with a snapshot queued first, under the same lock, so that the events after
// it follow it in order with none missing. Thread safe.

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "client_queue.hpp"
#include "fleet_view.hpp"

namespace cfguard::dash {

class Hub {
public:
    /// One page. `wake` is called (from the thread that queued, never under the page's lock) when
    /// an event is waiting and the page had nothing waiting before: the page's writer posts
    /// itself there, so an event is written at once and bulk on the writer's own tick.
    class Client {
    public:
        explicit Client(ClientQueueConfig config) : queue_(config) {}
        void set_wake(std::function<void()> wake);
        /// What to write now (ClientQueue::take, take_messages); re-arms the wake.
        std::string take(std::int64_t now_ns);
        std::vector<Message> take_messages(std::int64_t now_ns);
        [[nodiscard]] bool fallen_behind() const;
        [[nodiscard]] std::uint64_t replaced() const;

    private:
        friend class Hub;
        /// Queues; true when the page must be woken.
        bool push(const Message& m);
        mutable std::mutex mutex_;
        ClientQueue queue_;
        std::function<void()> wake_;
        bool wake_armed_ = true;
    };

    Hub(FleetViewConfig view, ClientQueueConfig queue) : view_(view), queue_config_(queue) {}

    /// Runs `f(view, messages)` under the lock and queues the messages for every page.
    void update(const std::function<void(FleetView&, std::vector<Message>&)>& f);
    /// A new page, its snapshot at `now_ns` queued as its first event (unless `snapshot` is
    /// false: a Foxglove client, which gets the topics' samples only).
    std::shared_ptr<Client> join(std::int64_t now_ns, bool snapshot = true);
    void leave(const std::shared_ptr<Client>& client);

    [[nodiscard]] std::string snapshot(std::int64_t now_ns) const;
    [[nodiscard]] std::vector<std::string> vehicles() const;
    [[nodiscard]] bool knows(const std::string& vehicle) const;
    [[nodiscard]] std::size_t clients() const;

private:
    mutable std::mutex mutex_;
    FleetView view_;
    ClientQueueConfig queue_config_;
    std::set<std::shared_ptr<Client>> clients_;
    std::vector<Message> scratch_;
};

}  // namespace cfguard::dash
