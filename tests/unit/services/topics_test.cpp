// SPDX-License-Identifier: Apache-2.0
// cfguard topics against participants of this test on a DDS domain of its own (47; 48 stays
// empty): a writer of state samples for two vehicles, a reader of fault events.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <sstream>
#include <thread>

#include "cfguard/dds/dds.hpp"
#include "dds_tools.hpp"

namespace cfguard::svc {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<dds::Participant> participant(const std::string& service, int domain) {
    dds::ParticipantOptions o;
    o.service = service;
    o.domain = domain;
    o.participant_profile = "cfguard_participant_udp";
    auto p = dds::Participant::create(o);
    if (auto* e = std::get_if<std::string>(&p)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<dds::Participant>>(p));
}

TopicsOptions options(int domain, double seconds) {
    TopicsOptions o;
    o.dds.domain = domain;
    o.dds.participant_profile = "cfguard_participant_udp";
    o.duration_s = seconds;
    o.json = true;
    return o;
}

const nlohmann::json* find(const nlohmann::json& doc, const std::string& topic) {
    for (const auto& t : doc["topics"]) {
        if (t["topic"] == topic) {
            return &t;
        }
    }
    return nullptr;
}

TEST(Topics, ListsWritersReadersRateAndVehiclesOfWhatRuns) {
    auto pub = participant("test-pub", 47);
    auto sub = participant("test-sub", 47);
    ASSERT_TRUE(pub && sub);
    auto w = std::get<0>(pub->writer<msg::State>(dds::topic::kState, "state_writer"));
    auto r = std::get<0>(sub->reader<msg::FaultEvent>(dds::topic::kFault, "fault_reader",
                                                      [](msg::FaultEvent&&, const auto&) {}));
    std::atomic<bool> stop{false};
    std::thread writing([&] {
        msg::State s;
        while (!stop.load()) {  // two vehicles, each at most 100 Hz
            for (const char* v : {"cf1", "cf2"}) {
                s.vehicle(v);
                w->write(s);
            }
            std::this_thread::sleep_for(10ms);
        }
    });
    std::ostringstream out;
    std::ostringstream err;
    const std::atomic<bool> never{false};
    const int rc = run_topics(options(47, 2.0), out, err, never);
    stop.store(true);
    writing.join();
    ASSERT_EQ(rc, 0) << err.str();
    const auto doc = nlohmann::json::parse(out.str());
    EXPECT_EQ(doc["domain"], 47);
    const auto host = dds::host_name();
    const auto* state = find(doc, dds::topic::kState);
    ASSERT_NE(state, nullptr) << out.str();
    EXPECT_EQ((*state)["type"], "cfguard::msg::State");
    EXPECT_EQ((*state)["writers"], nlohmann::json::array({"test-pub@" + host}));
    EXPECT_TRUE((*state)["readers"].empty()) << "its own reader is not listed";
    EXPECT_EQ((*state)["vehicles"], 2);
    // Two vehicles every >= 10 ms: at most 200 samples/s; a loaded machine sleeps longer.
    EXPECT_GT((*state)["rate_hz"].get<double>(), 20.0);
    EXPECT_LE((*state)["rate_hz"].get<double>(), 205.0);
    const auto* fault = find(doc, dds::topic::kFault);
    ASSERT_NE(fault, nullptr);
    EXPECT_TRUE((*fault)["writers"].empty());
    EXPECT_EQ((*fault)["readers"], nlohmann::json::array({"test-sub@" + host}));
    EXPECT_EQ((*fault)["samples"], 0);
    EXPECT_EQ(find(doc, dds::topic::kImu), nullptr) << "nobody writes or reads it";
}

TEST(Topics, AnEmptyDomainIsSaidAndExitsOne) {
    std::ostringstream out;
    std::ostringstream err;
    const std::atomic<bool> never{false};
    EXPECT_EQ(run_topics(options(48, 0.5), out, err, never), 1);
    EXPECT_NE(err.str().find("nothing discovered on DDS domain 48"), std::string::npos)
        << err.str();
}

}  // namespace
}  // namespace cfguard::svc
