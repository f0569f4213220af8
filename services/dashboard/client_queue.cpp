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
        events_.push_back(m.text);
        return true;
    }
    auto& waiting = bulk_[m.stream];
    replaced_ += waiting ? 1 : 0;
    waiting = m.text;
    return true;
}

std::string ClientQueue::take(std::int64_t now_ns) {
    std::string out;
    const auto append = [&out](const std::string& text) {
        out += out.empty() ? "[" : ",";
        out += text;
    };
    for (const auto& e : events_) {
        append(*e);
    }
    events_.clear();
    for (auto it = bulk_.begin(); it != bulk_.end();) {
        auto [sent, first] = sent_ns_.try_emplace(it->first, now_ns);
        if (first || now_ns - sent->second >= config_.bulk_interval_ns) {
            sent->second = now_ns;
            append(*it->second);
            it = bulk_.erase(it);
        } else {
            ++it;
        }
    }
    if (!out.empty()) {
        out += "]";
    }
    return out;
}

}  // namespace cfguard::dash
