// SPDX-License-Identifier: Apache-2.0
#pragma once

// Lookups in a constexpr table of pairs, the form every code mapping of cfguard takes (one row
// per value: core's vocabulary beside a wire code), so each mapping is data and one lookup.

#include <algorithm>
#include <optional>

namespace cfguard::core {

/// The first of the row whose second is `key`; none when no row has it.
template <class Table, class Key>
constexpr std::optional<typename Table::value_type::first_type> first_of(const Table& t, Key key) {
    const auto row =
        std::find_if(t.begin(), t.end(), [&](const auto& r) { return r.second == key; });
    if (row == t.end()) {
        return std::nullopt;
    }
    return row->first;
}

/// The second of the row whose first is `key`; none when no row has it.
template <class Table, class Key>
constexpr std::optional<typename Table::value_type::second_type> second_of(const Table& t,
                                                                           Key key) {
    const auto row =
        std::find_if(t.begin(), t.end(), [&](const auto& r) { return r.first == key; });
    if (row == t.end()) {
        return std::nullopt;
    }
    return row->second;
}

}  // namespace cfguard::core
