// SPDX-License-Identifier: Apache-2.0
#pragma once

// One page's outgoing messages: the events in order and all of them, the bulk telemetry
// decimated to what a browser draws. Time is passed in. Not thread safe: the server holds a lock
// per page around it.

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "fleet_view.hpp"

namespace cfguard::dash {

struct ClientQueueConfig {
    /// Events a page may have outstanding; one more and the page has fallen behind: it is told
    /// and dropped, never sent a history with a hole in it.
    std::size_t max_events = 4096;
    /// [ns] >= 0: a bulk stream (one vehicle's state, say) is sent to a page at most this often;
    /// what arrives in between replaces what is waiting.
    std::int64_t bulk_interval_ns = 50'000'000;
};

class ClientQueue {
public:
    explicit ClientQueue(ClientQueueConfig config = {}) : config_(config) {}

    /// Queues a message. False once the page has fallen behind (and from then on).
    bool push(const Message& m);
    /// What to write now: every queued event in order, then each bulk stream's waiting message
    /// whose stream was last sent at least the interval before `now_ns`.
    std::vector<Message> take_messages(std::int64_t now_ns);
    /// The same as a page is sent it: one JSON array of their texts; empty when nothing is due.
    std::string take(std::int64_t now_ns);

    [[nodiscard]] bool fallen_behind() const { return fallen_behind_; }
    [[nodiscard]] std::size_t events_waiting() const { return events_.size(); }
    /// Bulk messages replaced before they were sent: what decimation left out.
    [[nodiscard]] std::uint64_t replaced() const { return replaced_; }

private:
    ClientQueueConfig config_;
    std::deque<Message> events_;
    std::map<std::string, Message> bulk_;          // stream → waiting
    std::map<std::string, std::int64_t> sent_ns_;  // stream → last sent
    bool fallen_behind_ = false;
    std::uint64_t replaced_ = 0;
};

}  // namespace cfguard::dash
