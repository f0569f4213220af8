// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/vehicle_table.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace cfguard::core {
namespace {

struct Counted {
    Counted(std::string id_, int start) : id(std::move(id_)), n(start) {}
    std::string id;
    int n;
};

TEST(VehicleTable, AVehicleIsCreatedOnceAndKeepsItsAddress) {
    VehicleTable<Counted> t;
    Counted& a = t.get("a", 5);
    ++a.n;
    t.get("b", 0);
    EXPECT_EQ(&t.get("a", 99), &a) << "created once, boxed";
    EXPECT_EQ(t.get("a", 0).n, 6) << "the arguments only create";
    EXPECT_EQ(t.size(), 2u);
    EXPECT_EQ(t.find("a"), &a);
    EXPECT_EQ(t.find("c"), nullptr);
    EXPECT_EQ(t.size(), 2u) << "find creates nothing";
}

TEST(VehicleTable, ForEachVisitsTheVehiclesInTheOrderFirstSeen) {
    VehicleTable<Counted> t;
    const std::vector<std::string> names{"zeta", "cf7", "alpha", "cf10", "m", "cf1"};
    for (const auto& n : names) {
        t.get(n, 0);
        t.get(names.front(), 0);  // lookups in between change nothing
    }
    std::vector<std::string> seen;
    t.for_each([&](Counted& v) {
        ++v.n;
        seen.push_back(v.id);
    });
    EXPECT_EQ(seen, names);
    const auto& view = t;
    int total = 0;
    view.for_each([&](const Counted& v) { total += v.n; });
    EXPECT_EQ(total, 6) << "the mutable visit changed each once";
}

}  // namespace
}  // namespace cfguard::core
