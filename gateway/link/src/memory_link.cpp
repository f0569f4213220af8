// SPDX-License-Identifier: Apache-2.0
#include <condition_variable>
#include <deque>
#include <mutex>

#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {

namespace {

struct Channel {
    std::mutex mutex;
    std::condition_variable ready;
    std::deque<crtp::Packet> queue;
};

class MemoryLink final : public Link {
public:
    MemoryLink(std::shared_ptr<Channel> out, std::shared_ptr<Channel> in)
        : out_(std::move(out)), in_(std::move(in)) {}

    bool send(const crtp::Packet& p) override {
        {
            const std::lock_guard lock(out_->mutex);
            out_->queue.push_back(p);
        }
        out_->ready.notify_one();
        const std::lock_guard lock(stats_mutex_);
        ++stats_.sent;
        return true;
    }

    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) override {
        std::unique_lock lock(in_->mutex);
        if (!in_->ready.wait_for(lock, timeout, [this] { return !in_->queue.empty(); })) {
            return std::nullopt;
        }
        crtp::Packet p = in_->queue.front();
        in_->queue.pop_front();
        lock.unlock();
        const std::lock_guard stats_lock(stats_mutex_);
        ++stats_.received;
        return p;
    }

    [[nodiscard]] LinkStats stats() const override {
        const std::lock_guard lock(stats_mutex_);
        return stats_;
    }

private:
    std::shared_ptr<Channel> out_;
    std::shared_ptr<Channel> in_;
    mutable std::mutex stats_mutex_;
    LinkStats stats_;
};

}  // namespace

std::pair<std::unique_ptr<Link>, std::unique_ptr<Link>> make_memory_pair() {
    auto a_to_b = std::make_shared<Channel>();
    auto b_to_a = std::make_shared<Channel>();
    return {std::make_unique<MemoryLink>(a_to_b, b_to_a),
            std::make_unique<MemoryLink>(b_to_a, a_to_b)};
}

}  // namespace cfguard::gateway::link
