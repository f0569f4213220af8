// SPDX-License-Identifier: Apache-2.0
#include "hub.hpp"

namespace cfguard::dash {

void Hub::Client::set_wake(std::function<void()> wake) {
    std::lock_guard lock(mutex_);
    wake_ = std::move(wake);
}

bool Hub::Client::push(const Message& m) {
    std::lock_guard lock(mutex_);
    const bool queued = queue_.push(m);
    // A page that fell behind is woken too: its writer tells it and closes.
    if ((m.lane == Lane::kEvent || !queued) && wake_armed_ && wake_) {
        wake_armed_ = false;
        return true;
    }
    return false;
}

std::string Hub::Client::take(std::int64_t now_ns) {
    std::lock_guard lock(mutex_);
    wake_armed_ = true;
    return queue_.take(now_ns);
}

std::vector<Message> Hub::Client::take_messages(std::int64_t now_ns) {
    std::lock_guard lock(mutex_);
    wake_armed_ = true;
    return queue_.take_messages(now_ns);
}

bool Hub::Client::fallen_behind() const {
    std::lock_guard lock(mutex_);
    return queue_.fallen_behind();
}

std::uint64_t Hub::Client::replaced() const {
    std::lock_guard lock(mutex_);
    return queue_.replaced();
}

void Hub::update(const std::function<void(FleetView&, std::vector<Message>&)>& f) {
    std::vector<std::shared_ptr<Client>> woken;
    {
        std::lock_guard lock(mutex_);
        scratch_.clear();
        f(view_, scratch_);
        for (const auto& client : clients_) {
            bool wake = false;
            for (const auto& m : scratch_) {
                wake = client->push(m) || wake;
            }
            if (wake) {
                woken.push_back(client);
            }
        }
    }
    for (const auto& client : woken) {
        std::function<void()> wake;
        {
            std::lock_guard lock(client->mutex_);
            wake = client->wake_;
        }
        wake();
    }
}

std::shared_ptr<Hub::Client> Hub::join(std::int64_t now_ns, bool snapshot) {
    auto client = std::make_shared<Client>(queue_config_);
    std::lock_guard lock(mutex_);
    if (snapshot) {
        client->push({Lane::kEvent, "", std::make_shared<const std::string>(view_.snapshot(now_ns)),
                      nullptr, nullptr, now_ns});
    }
    clients_.insert(client);
    return client;
}

void Hub::leave(const std::shared_ptr<Client>& client) {
    std::lock_guard lock(mutex_);
    clients_.erase(client);
}

std::string Hub::snapshot(std::int64_t now_ns) const {
    std::lock_guard lock(mutex_);
    return view_.snapshot(now_ns);
}

std::vector<std::string> Hub::vehicles() const {
    std::lock_guard lock(mutex_);
    return view_.vehicles();
}

bool Hub::knows(const std::string& vehicle) const {
    std::lock_guard lock(mutex_);
    return view_.knows(vehicle);
}

std::size_t Hub::clients() const {
    std::lock_guard lock(mutex_);
    return clients_.size();
}

}  // namespace cfguard::dash
