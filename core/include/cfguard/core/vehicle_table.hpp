// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "cfguard/core/vehicle_clock.hpp"

namespace cfguard::core {

/// Per-vehicle state of type V, created on first use as V(id, args...). References stay valid
/// for the table's lifetime (each V is boxed), so a V may hand out views of its id. for_each
/// visits the vehicles in the order they were first seen, so what is decided over all of them
/// comes out in an order that does not depend on the hash. The last vehicle looked up is
/// cached: interleaved logs mostly repeat it. Not thread safe.
template <typename V>
class VehicleTable {
public:
    template <typename... Args>
    V& get(std::string_view id, Args&&... args) {
        if (last_ != nullptr && last_id_ == id) {
            return *last_;
        }
        auto it = map_.find(id);
        if (it == map_.end()) {
            order_.push_back(std::make_unique<V>(std::string(id), std::forward<Args>(args)...));
            it = map_.emplace(std::string(id), order_.back().get()).first;
        }
        last_ = it->second;
        last_id_ = it->first;
        return *last_;
    }
    /// The vehicle's state, or null for one never seen (nothing is created).
    [[nodiscard]] const V* find(std::string_view id) const {
        const auto it = map_.find(id);
        return it == map_.end() ? nullptr : it->second;
    }
    [[nodiscard]] std::size_t size() const { return order_.size(); }
    template <typename F>
    void for_each(F&& f) const {
        for (const auto& v : order_) {
            f(static_cast<const V&>(*v));
        }
    }
    template <typename F>
    void for_each(F&& f) {
        for (const auto& v : order_) {
            f(*v);
        }
    }

private:
    struct Hash {
        using is_transparent = void;
        std::size_t operator()(std::string_view s) const noexcept {
            return std::hash<std::string_view>{}(s);
        }
    };
    std::unordered_map<std::string, V*, Hash, std::equal_to<>> map_;
    std::vector<std::unique_ptr<V>> order_;  // owns them, in the order first seen
    V* last_ = nullptr;
    std::string_view last_id_;
};

/// Read access to the sample counters of a per-vehicle consumer.
class CountsSamples {
public:
    [[nodiscard]] const SampleCounters& counters() const { return counters_; }
    [[nodiscard]] std::uint64_t rejected(RejectReason r) const {
        return counters_.rejected[static_cast<std::size_t>(r)];
    }
    [[nodiscard]] std::uint64_t accepted() const { return counters_.accepted; }
    [[nodiscard]] std::uint64_t reboots() const { return counters_.reboots; }

protected:
    SampleCounters counters_;
};

}  // namespace cfguard::core
