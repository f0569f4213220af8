// SPDX-License-Identifier: Apache-2.0
#include "client_queue.hpp"

namespace cfguard::dash {

bool ClientQueue::push(const Message& m) {
    if (fallen_behind_) {
        return false;
    }
    if (m.lane == Lane::kEvent) {
        if (events_.size() >= config_.max_events) {
            fallen_behind_ = true;
            events_.clear();  // never sent: the page is dropped and reloads a snapshot
            bulk_.clear();
            return false;
        }
        events_.push_back(m);
        return true;
    }
    const auto [waiting, added] = bulk_.insert_or_assign(m.stream, m);
    replaced_ += added ? 0 : 1;
    return true;
}

std::vector<Message> ClientQueue::take_messages(std::int64_t now_ns) {
    std::vector<Message> out(events_.begin(), events_.end());
    events_.clear();
    for (auto it = bulk_.begin(); it != bulk_.end();) {
        auto [sent, first] = sent_ns_.try_emplace(it->first, now_ns);
        if (first || now_ns - sent->second >= config_.bulk_interval_ns) {
            sent->second = now_ns;
            out.push_back(std::move(it->second));
            it = bulk_.erase(it);
        } else {
            ++it;
        }
    }
    return out;
}

std::string ClientQueue::take(std::int64_t now_ns) {
    std::string out;
    for (const auto& m : take_messages(now_ns)) {
        out += out.empty() ? "[" : ",";
        out += *m.text;
    }
    if (!out.empty()) {
        out += "]";
    }
    return out;
}

}  // namespace cfguard::dash
