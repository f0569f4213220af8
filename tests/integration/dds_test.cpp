// SPDX-License-Identifier: Apache-2.0
// services/dds on loopback UDP (no shared memory), one DDS domain per test so ctest -j is safe.
#include "cfguard/dds/dds.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

namespace cfguard::dds {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<Participant> make(const std::string& service, int domain) {
    ParticipantOptions o;
    o.service = service;
    o.domain = domain;
    o.participant_profile = "cfguard_participant_udp";
    auto p = Participant::create(o);
    if (auto* e = std::get_if<std::string>(&p)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<Participant>>(p));
}

template <class T>
std::unique_ptr<T> must(std::variant<std::unique_ptr<T>, std::string> v) {
    if (auto* e = std::get_if<std::string>(&v)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<T>>(v));
}

/// Samples received from a DDS thread, waited for in the test thread.
template <class T>
struct Inbox {
    std::mutex m;
    std::condition_variable cv;
    std::vector<T> items;
    void push(T&& t) {
        std::lock_guard l(m);
        items.push_back(std::move(t));
        cv.notify_all();
    }
    bool wait_for(std::size_t n, std::chrono::milliseconds limit) {
        std::unique_lock l(m);
        return cv.wait_for(l, limit, [&] { return items.size() >= n; });
    }
};

template <class W, class R>
bool wait_matched(const W& w, const R& r, std::chrono::milliseconds limit = 5s) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
        if (w.matched() > 0 && r.matched() > 0) {
            return true;
        }
        std::this_thread::sleep_for(10ms);
    }
    return false;
}

/// A fault-event writer and a reader that fills an inbox, on two participants of one domain.
struct FaultLink {
    std::unique_ptr<Participant> pub;
    std::unique_ptr<Participant> sub;
    Inbox<msg::FaultEvent> inbox;
    std::unique_ptr<Reader<msg::FaultEvent>> reader;
    std::unique_ptr<Writer<msg::FaultEvent>> writer;

    /// True once both ends are matched.
    bool open(int domain) {
        pub = make("test-pub", domain);
        sub = make("test-sub", domain);
        if (!pub || !sub) {
            return false;
        }
        reader = must(sub->reader<msg::FaultEvent>(
            topic::kFault, "fault_reader",
            [this](msg::FaultEvent&& e, const SampleMeta&) { inbox.push(std::move(e)); }));
        writer = must(pub->writer<msg::FaultEvent>(topic::kFault, "fault_writer"));
        return reader && writer && wait_matched(*writer, *reader);
    }
};

TEST(Dds, FaultEventsArriveWithEveryField) {
    FaultLink link;
    ASSERT_TRUE(link.open(41));
    msg::FaultEvent e;
    e.vehicle("cf7");
    e.kind("run_test");
    e.detector("residual");
    e.channel("sweep");
    e.active(true);
    e.statistic(41.5);
    e.threshold(30.0);
    e.t_us(12345678);
    e.seq(3);
    e.hops().detected_ns(now_ns());
    ASSERT_TRUE(link.writer->write(e));
    ASSERT_TRUE(link.inbox.wait_for(1, 3s));
    const auto& got = link.inbox.items.front();
    EXPECT_STREQ(got.vehicle().c_str(), "cf7");
    EXPECT_STREQ(got.kind().c_str(), "run_test");
    EXPECT_TRUE(got.active());
    EXPECT_DOUBLE_EQ(got.statistic(), 41.5);
    EXPECT_EQ(got.t_us(), 12345678);
    EXPECT_EQ(got.hops().detected_ns(), e.hops().detected_ns());
    EXPECT_EQ(link.sub->counters().incompatible_qos.load(), 0u);
}

// The gateway's bridges write one keyed writer from a thread each. The generated type computes
// a sample's key in one buffer of its own; unlocked, two threads corrupted each other's key, a
// race `deploy/test.sh --tsan` reports here. Delivery is checked in every build.
TEST(Dds, TwoThreadsWritingOneKeyedTopicDeliverEverySampleOfEachVehicle) {
    FaultLink link;
    ASSERT_TRUE(link.open(40));
    auto& inbox = link.inbox;
    constexpr int kPerVehicle = 200;
    const auto write_all = [&link](const char* vehicle) {
        for (int i = 1; i <= kPerVehicle; ++i) {
            msg::FaultEvent e;
            e.vehicle(vehicle);
            e.kind("run_test");
            e.seq(static_cast<std::uint64_t>(i));
            EXPECT_TRUE(link.writer->write(e));
        }
    };
    std::thread a(write_all, "cf1");
    std::thread b(write_all, "cf2");
    a.join();
    b.join();
    ASSERT_TRUE(inbox.wait_for(2 * kPerVehicle, 10s)) << inbox.items.size();
    std::map<std::string, std::uint64_t> last;
    for (const auto& e : inbox.items) {
        auto& seq = last[e.vehicle().c_str()];
        EXPECT_EQ(e.seq(), seq + 1) << e.vehicle().c_str();  // in order, none lost per vehicle
        seq = e.seq();
    }
    EXPECT_EQ(last["cf1"], static_cast<std::uint64_t>(kPerVehicle));
    EXPECT_EQ(last["cf2"], static_cast<std::uint64_t>(kPerVehicle));
}

TEST(Dds, ALateReaderGetsTheDurableFaultHistory) {
    auto pub = make("test-pub", 42);
    ASSERT_TRUE(pub);
    auto writer = must(pub->writer<msg::FaultEvent>(topic::kFault, "fault_writer"));
    ASSERT_TRUE(writer);
    for (int i = 0; i < 3; ++i) {
        msg::FaultEvent e;
        e.vehicle("cf" + std::to_string(i + 1));
        e.kind("scalar_freq");
        e.active(true);
        ASSERT_TRUE(writer->write(e));
    }
    auto sub = make("test-late", 42);
    Inbox<msg::FaultEvent> inbox;
    auto reader = must(sub->reader<msg::FaultEvent>(
        topic::kFault, "fault_reader",
        [&](msg::FaultEvent&& e, const SampleMeta&) { inbox.push(std::move(e)); }));
    ASSERT_TRUE(inbox.wait_for(3, 5s)) << "transient local: the three faults written before";
}

TEST(Dds, ManyVehiclesAreManyInstancesNotTen) {
    // Fast DDS keeps 10 instances by default: the profiles must raise that.
    auto pub = make("test-pub", 46);
    auto sub = make("test-sub", 46);
    ASSERT_TRUE(pub && sub);
    Inbox<msg::FaultEvent> inbox;
    auto reader = must(sub->reader<msg::FaultEvent>(
        topic::kFault, "fault_reader",
        [&](msg::FaultEvent&& e, const SampleMeta&) { inbox.push(std::move(e)); }));
    auto writer = must(pub->writer<msg::FaultEvent>(topic::kFault, "fault_writer"));
    auto state_reader = must(sub->reader<msg::State>(topic::kState, "state_reader",
                                                     [](msg::State&&, const SampleMeta&) {}));
    auto state_writer = must(pub->writer<msg::State>(topic::kState, "state_writer"));
    ASSERT_TRUE(reader && writer && state_reader && state_writer);
    ASSERT_TRUE(wait_matched(*writer, *reader));
    for (int i = 0; i < 60; ++i) {
        msg::FaultEvent e;
        e.vehicle("v" + std::to_string(i));
        e.kind("ow");
        e.active(true);
        ASSERT_TRUE(writer->write(e)) << "vehicle " << i;
        msg::State s;
        s.vehicle("v" + std::to_string(i));
        ASSERT_TRUE(state_writer->write(s)) << "vehicle " << i;
    }
    ASSERT_TRUE(inbox.wait_for(60, 5s)) << "got " << inbox.items.size();
    EXPECT_EQ(pub->counters().write_failures.load(), 0u);
}

TEST(Dds, AVehicleThatFallsSilentIsReportedOnceAndSoIsItsReturn) {
    // The link profiles' 2 s deadline is per vehicle: b stops for 3 s while a goes on at 5 Hz.
    auto pub = make("test-pub", 72);
    auto sub = make("test-sub", 72);
    ASSERT_TRUE(pub && sub);
    std::mutex m;
    std::vector<std::pair<std::string, bool>> events;
    auto reader = must(sub->reader<msg::LinkStatus>(
        topic::kLink, "link_reader", [](msg::LinkStatus&&, const SampleMeta&) {}, {},
        [&](const std::string& vehicle, bool silent) {
            const std::lock_guard l(m);
            events.emplace_back(vehicle, silent);
        }));
    auto writer = must(pub->writer<msg::LinkStatus>(topic::kLink, "link_writer"));
    ASSERT_TRUE(reader && writer);
    ASSERT_TRUE(wait_matched(*writer, *reader));
    const auto run = [&](std::chrono::milliseconds for_how_long, bool with_b) {
        const auto end = std::chrono::steady_clock::now() + for_how_long;
        while (std::chrono::steady_clock::now() < end) {
            for (const char* v : {"a", "b"}) {
                if (with_b || std::string(v) == "a") {
                    msg::LinkStatus s;
                    s.vehicle(v);
                    s.connected(true);
                    ASSERT_TRUE(writer->write(s));
                }
            }
            std::this_thread::sleep_for(200ms);
        }
    };
    run(600ms, true);
    {
        const std::lock_guard l(m);
        EXPECT_TRUE(events.empty()) << "both at 5 Hz: nobody is silent";
    }
    run(4500ms, false);  // two deadline periods and more: still one report
    {
        const std::lock_guard l(m);
        ASSERT_EQ(events.size(), 1u);
        EXPECT_EQ(events[0], (std::pair<std::string, bool>{"b", true}));
    }
    run(600ms, true);
    const std::lock_guard l(m);
    ASSERT_EQ(events.size(), 2u);
    EXPECT_EQ(events[1], (std::pair<std::string, bool>{"b", false}));
    EXPECT_GE(sub->counters().deadline_missed.load(), 2u) << "every period is still counted";
}

TEST(Dds, UdpDatagramsAreCountedOnlyWhereTheProfileHasAUdpTransport) {
    ParticipantOptions o;
    o.service = "test-count";
    o.domain = 48;
    o.participant_profile = "cfguard_participant_udp";
    const auto plain = must(Participant::create(o));
    ASSERT_TRUE(plain);
    EXPECT_FALSE(plain->counts_udp()) << "not asked";
    o.count_udp_datagrams = true;
    const auto counted = must(Participant::create(o));
    ASSERT_TRUE(counted);
    EXPECT_TRUE(counted->counts_udp());
    // A profile whose only transport is shared memory: asked, but nothing to count.
    const auto dir =
        std::filesystem::temp_directory_path() / ("cfguard-dds-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const auto file = dir / "shm-only.xml";
    std::ofstream(file) << R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <transport_descriptors><transport_descriptor><transport_id>test_shm</transport_id>
    <type>SHM</type></transport_descriptor></transport_descriptors>
  <participant profile_name="test_shm_only"><rtps>
    <userTransports><transport_id>test_shm</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports></rtps></participant>
</profiles></dds>
)";
    o.qos_file = file.string();
    o.participant_profile = "test_shm_only";
    auto shm = must(Participant::create(o));
    ASSERT_TRUE(shm);
    EXPECT_FALSE(shm->counts_udp());
    shm.reset();
    std::filesystem::remove_all(dir);
}

TEST(Dds, AQosMismatchIsCountedNotSilent) {
    auto pub = make("test-pub", 43);
    auto sub = make("test-sub", 43);
    ASSERT_TRUE(pub && sub);
    // A volatile writer cannot serve a transient-local (durable) reader.
    auto writer = must(pub->writer<msg::State>(topic::kState, "state_writer"));
    auto reader = must(sub->reader<msg::State>(topic::kState, "fault_reader",
                                               [](msg::State&&, const SampleMeta&) {}));
    ASSERT_TRUE(writer && reader);
    const auto end = std::chrono::steady_clock::now() + 5s;
    // Each side learns of the mismatch on its own discovery thread: wait for both.
    while ((sub->counters().incompatible_qos.load() == 0 ||
            pub->counters().incompatible_qos.load() == 0) &&
           std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(20ms);
    }
    EXPECT_GT(sub->counters().incompatible_qos.load(), 0u);
    EXPECT_GT(pub->counters().incompatible_qos.load(), 0u);
    EXPECT_EQ(reader->matched(), 0);
}

TEST(Dds, TheRecordersBestEffortInnovationReaderGetsWhatTheDetectorsReliableOneGets) {
    auto pub = make("test-gateway", 49);
    auto sub = make("test-recorder", 49);
    ASSERT_TRUE(pub && sub);
    Inbox<msg::InnovationBatch> detector;
    Inbox<msg::InnovationBatch> recorder;
    auto reliable = must(sub->reader<msg::InnovationBatch>(
        topic::kInnovation, "innovation_reader",
        [&](msg::InnovationBatch&& b, const SampleMeta&) { detector.push(std::move(b)); }));
    auto best_effort = must(sub->reader<msg::InnovationBatch>(
        topic::kInnovation, "recorder_innovation_reader",
        [&](msg::InnovationBatch&& b, const SampleMeta&) { recorder.push(std::move(b)); }));
    auto writer = must(pub->writer<msg::InnovationBatch>(topic::kInnovation, "innovation_writer"));
    ASSERT_TRUE(reliable && best_effort && writer);
    ASSERT_TRUE(wait_matched(*writer, *reliable));
    ASSERT_TRUE(wait_matched(*writer, *best_effort));
    constexpr int kBatches = 20;
    for (int i = 0; i < kBatches; ++i) {
        msg::InnovationBatch b;
        b.vehicle("cf" + std::to_string(i % 3));
        msg::Innovation u;
        u.t_us(1000 * i);
        b.updates().push_back(u);
        ASSERT_TRUE(writer->write(b));
        std::this_thread::sleep_for(2ms);  // paced: a best-effort reader may drop a burst
    }
    ASSERT_TRUE(detector.wait_for(kBatches, 3s));
    ASSERT_TRUE(recorder.wait_for(kBatches, 3s));
    for (int i = 0; i < kBatches; ++i) {
        EXPECT_EQ(recorder.items[static_cast<std::size_t>(i)].updates().front().t_us(), 1000 * i);
    }
    EXPECT_EQ(sub->counters().incompatible_qos.load(), 0u);
    EXPECT_EQ(pub->counters().incompatible_qos.load(), 0u);
}

TEST(Dds, AHeartbeatWriterThatStopsAssertingIsReportedLost) {
    auto pub = make("test-detector", 44);
    auto sub = make("test-arbiter", 44);
    ASSERT_TRUE(pub && sub);
    std::mutex m;
    std::vector<LivelinessChange> changes;
    Inbox<msg::Heartbeat> beats;
    auto reader = must(sub->reader<msg::Heartbeat>(
        topic::kHeartbeat, "heartbeat_reader",
        [&](msg::Heartbeat&& h, const SampleMeta&) { beats.push(std::move(h)); },
        [&](const LivelinessChange& c) {
            std::lock_guard l(m);
            changes.push_back(c);
        }));
    auto writer = must(pub->writer<msg::Heartbeat>(topic::kHeartbeat, "heartbeat_writer"));
    ASSERT_TRUE(reader && writer);
    ASSERT_TRUE(wait_matched(*writer, *reader));
    msg::Heartbeat h;
    h.service("test-detector@here");
    for (int i = 0; i < 10; ++i) {  // 1 s of beats at 10 Hz
        h.count(static_cast<std::uint64_t>(i));
        ASSERT_TRUE(writer->write(h));
        std::this_thread::sleep_for(100ms);
    }
    ASSERT_TRUE(beats.wait_for(5, 1s));
    // Then silence: the 500 ms lease runs out.
    const auto silent_at = std::chrono::steady_clock::now();
    bool lost = false;
    while (!lost && std::chrono::steady_clock::now() - silent_at < 3s) {
        std::this_thread::sleep_for(20ms);
        std::lock_guard l(m);
        for (const auto& c : changes) {
            lost = lost || !c.alive;
        }
    }
    EXPECT_TRUE(lost);
    EXPECT_LT(std::chrono::steady_clock::now() - silent_at, 1500ms);
    // The writer's own lease timer is not the reader's: its callback may come a little later.
    const auto reader_saw = std::chrono::steady_clock::now();
    while (pub->counters().liveliness_lost.load() == 0 &&
           std::chrono::steady_clock::now() - reader_saw < 1s) {
        std::this_thread::sleep_for(10ms);
    }
    EXPECT_GT(pub->counters().liveliness_lost.load(), 0u);
}

TEST(Dds, BadSettingsAreSentences) {
    ParticipantOptions o;
    o.service = "t";
    o.domain = 45;
    o.qos_file = "/nonexistent/qos.xml";
    auto p = Participant::create(o);
    ASSERT_TRUE(std::holds_alternative<std::string>(p));
    EXPECT_NE(std::get<std::string>(p).find("/nonexistent/qos.xml"), std::string::npos);
    o.qos_file.reset();
    o.participant_profile = "no_such_profile";
    p = Participant::create(o);
    ASSERT_TRUE(std::holds_alternative<std::string>(p));
    EXPECT_NE(std::get<std::string>(p).find("no_such_profile"), std::string::npos);
    o.participant_profile = "cfguard_participant_udp";
    o.domain = 300;
    p = Participant::create(o);
    ASSERT_TRUE(std::holds_alternative<std::string>(p));
    auto ok = make("t", 45);
    ASSERT_TRUE(ok);
    auto w = ok->writer<msg::State>(topic::kState, "no_such_writer");
    ASSERT_TRUE(std::holds_alternative<std::string>(w));
    EXPECT_NE(std::get<std::string>(w).find("no_such_writer"), std::string::npos);
}

TEST(Dds, BadDiscoveryServerSettingsAreSentences) {
    ParticipantOptions o;
    o.service = "t";
    o.domain = 45;
    o.participant_profile = "cfguard_participant_udp";
    const auto refused = [&](const char* what) {
        auto p = Participant::create(o);
        if (!std::holds_alternative<std::string>(p)) {
            return std::string("accepted");
        }
        const std::string e = std::get<std::string>(p);
        return e.find(what) != std::string::npos ? std::string() : e;
    };
    // IP literals only: a host name would be looked up.
    for (const char* bad : {"[::1]:11811", "300.1.1.1:11811", "127.0.0.1:x"}) {
        o.discovery_servers = bad;
        EXPECT_EQ(refused("cannot use the discovery servers"), "") << bad;
    }
    o.discovery_servers.clear();
    o.serve_discovery = ParticipantOptions::Server{256, "127.0.0.1:11811"};
    EXPECT_EQ(refused("outside 0..255"), "");
    o.serve_discovery = ParticipantOptions::Server{0, "300.1.1.1:11811"};
    EXPECT_EQ(refused("cannot listen for discovery"), "");
    o.serve_discovery = ParticipantOptions::Server{0, ""};
    EXPECT_EQ(refused("cannot listen for discovery"), "");
}

/// Threads of this process whose scheduling policy is SCHED_BATCH (/proc: field 41 of stat).
int batch_threads() {
    int n = 0;
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
        std::ifstream in(task.path() / "stat");
        std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const auto close = stat.rfind(')');
        if (close == std::string::npos) {
            continue;
        }
        std::istringstream fields(stat.substr(close + 2));  // from field 3 on
        std::string f;
        for (int i = 3; i <= 41 && fields >> f; ++i) {
        }
        n += f == std::to_string(SCHED_BATCH) ? 1 : 0;
    }
    return n;
}

TEST(Dds, BatchSchedulingReachesTheParticipantsOwnThreads) {
    ASSERT_EQ(batch_threads(), 0);
    int in_thread = -1;
    int with_participant = 0;
    std::thread t([&] {  // its own thread: the policy stays out of the other tests
        ParticipantOptions o;
        o.service = "t";
        o.domain = 45;
        o.participant_profile = "cfguard_participant_udp";
        o.batch_scheduling = true;
        auto p = Participant::create(o);
        ASSERT_TRUE(std::holds_alternative<std::unique_ptr<Participant>>(p));
        in_thread = ::sched_getscheduler(0);
        with_participant = batch_threads();
    });
    t.join();
    EXPECT_EQ(in_thread, SCHED_BATCH);
    // The calling thread and the receive and event threads Fast DDS started for it.
    EXPECT_GE(with_participant, 3);
    EXPECT_EQ(batch_threads(), 0);  // all gone with the participant
}

}  // namespace
}  // namespace cfguard::dds
