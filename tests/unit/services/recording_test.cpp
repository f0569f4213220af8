// SPDX-License-Identifier: Apache-2.0
// Recordings: what goes in comes out, in order; bad files are refused with a reason; a writer
// killed with SIGKILL loses at most its last flush interval and leaves a clean file; and the
// CDR bytes a recording keeps decode to the sample that was recorded.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cfguard/dds/dds.hpp"
#include "cfguard/recorder/recording.hpp"
#include "recorder_node.hpp"

namespace cfguard::recorder {
namespace {

namespace fs = std::filesystem;

class Recording : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("cfguard_recording_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const char* name) const { return (dir_ / name).string(); }
    fs::path dir_;
};

RecordedSample sample(const std::string& topic, const std::string& vehicle,
                      std::optional<std::int64_t> t_us, std::uint8_t fill) {
    return {topic, vehicle, t_us, 1000 + t_us.value_or(0), 7, std::vector<std::uint8_t>(5, fill)};
}

std::unique_ptr<RecordingWriter> create(const std::string& p, WriterOptions o = {}) {
    auto w = RecordingWriter::create(p, {{"recorder", "test"}}, o);
    if (auto* e = std::get_if<std::string>(&w)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<RecordingWriter>>(w));
}

std::unique_ptr<RecordingReader> open(const std::string& p) {
    auto r = RecordingReader::open(p);
    if (auto* e = std::get_if<std::string>(&r)) {
        ADD_FAILURE() << *e;
        return nullptr;
    }
    return std::move(std::get<std::unique_ptr<RecordingReader>>(r));
}

std::vector<RecordedSample> all(const RecordingReader& r, const std::string& vehicle = {}) {
    std::vector<RecordedSample> out;
    EXPECT_FALSE(r.for_each(
        [&](const RecordedSample& s) {
            out.push_back(s);
            return true;
        },
        vehicle));
    return out;
}

TEST_F(Recording, WhatGoesInComesOutInOrder) {
    auto w = create(path("a.sqlite"));
    ASSERT_TRUE(w);
    w->push(sample("cfguard/telemetry/state", "cf1", 100, 1));
    w->push(sample("cfguard/service/heartbeat", "", std::nullopt, 2));
    w->push(sample("cfguard/telemetry/state", "cf2", 50, 3));
    w->push(sample("cfguard/telemetry/imu", "cf1", 120, 4));
    w->close();
    EXPECT_EQ(w->stats().written, 4U);
    EXPECT_EQ(w->stats().failed, 0U);
    auto r = open(path("a.sqlite"));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->meta().at("recorder"), "test");
    EXPECT_EQ(r->meta().at("format"), kFormat);
    const auto got = all(*r);
    ASSERT_EQ(got.size(), 4U);
    EXPECT_EQ(got[0].topic, "cfguard/telemetry/state");
    EXPECT_EQ(got[0].vehicle, "cf1");
    EXPECT_EQ(got[0].t_us, 100);
    EXPECT_EQ(got[0].received_ns, 1100);
    EXPECT_EQ(got[0].source_ns, 7);
    EXPECT_EQ(got[0].cdr, std::vector<std::uint8_t>(5, 1));
    EXPECT_EQ(got[1].vehicle, "");
    EXPECT_FALSE(got[1].t_us);
    EXPECT_EQ(got[2].vehicle, "cf2");
    EXPECT_EQ(got[3].cdr, std::vector<std::uint8_t>(5, 4));
    // One vehicle: its samples and those of no vehicle, still in order.
    const auto cf1 = all(*r, "cf1");
    ASSERT_EQ(cf1.size(), 3U);
    EXPECT_EQ(cf1[0].t_us, 100);
    EXPECT_FALSE(cf1[1].t_us);
    EXPECT_EQ(cf1[2].t_us, 120);
    const auto counts = r->counts();
    EXPECT_EQ(counts.at("cfguard/telemetry/state"), 2U);
    EXPECT_EQ(counts.at("cfguard/telemetry/imu"), 1U);
}

TEST_F(Recording, ManyThreadsPushingLoseNothing) {
    auto w = create(path("b.sqlite"), WriterOptions{20, 1000000});
    ASSERT_TRUE(w);
    std::vector<std::thread> threads;
    for (int k = 0; k < 4; ++k) {
        threads.emplace_back([&, k] {
            for (int i = 0; i < 5000; ++i) {
                w->push(sample("t", "cf" + std::to_string(k), i, static_cast<std::uint8_t>(k)));
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
    w->close();
    EXPECT_EQ(w->stats().written, 20000U);
    EXPECT_GT(w->stats().transactions, 0U);
    auto r = open(path("b.sqlite"));
    ASSERT_TRUE(r);
    const auto got = all(*r, "cf2");
    ASSERT_EQ(got.size(), 5000U);
    for (std::size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i].t_us, static_cast<std::int64_t>(i));  // each thread's order is kept
    }
}

TEST_F(Recording, AFullQueueDropsAndCountsInsteadOfGrowing) {
    auto w = create(path("c.sqlite"), WriterOptions{1000, 10});
    ASSERT_TRUE(w);
    for (int i = 0; i < 25; ++i) {
        w->push(sample("t", "cf1", i, 0));
    }
    w->close();
    const auto s = w->stats();
    EXPECT_EQ(s.written + s.dropped, 25U);
    EXPECT_GE(s.dropped, 15U);  // the writer may have taken one batch while we pushed
}

TEST_F(Recording, NeverOverwritesAndRefusesWhatIsNotARecording) {
    std::ofstream(path("exists.sqlite")) << "something precious";
    auto w = RecordingWriter::create(path("exists.sqlite"), {});
    ASSERT_TRUE(std::holds_alternative<std::string>(w));
    EXPECT_NE(std::get<std::string>(w).find("never overwritten"), std::string::npos);
    std::ifstream in(path("exists.sqlite"));
    std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(content, "something precious");

    const auto refused = [](const std::string& p) {
        auto r = RecordingReader::open(p);
        return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : std::string();
    };
    EXPECT_NE(refused(path("missing.sqlite")).find("no recording"), std::string::npos);
    EXPECT_NE(refused(path("exists.sqlite")), "");  // text, not SQLite
    // A SQLite file of something else.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path("other.sqlite").c_str(), &db), SQLITE_OK);
    sqlite3_exec(db, "CREATE TABLE meta(key TEXT, value TEXT)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    EXPECT_NE(refused(path("other.sqlite")).find("not a cfguard recording"), std::string::npos);
    // A newer format, and version 1, whose State samples lack the thrust.
    for (const char* version : {"99", "1"}) {
        const std::string file = path((std::string("v") + version + ".sqlite").c_str());
        auto v = create(file);
        ASSERT_TRUE(v);
        v->close();
        ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
        const std::string sql =
            std::string("UPDATE meta SET value = '") + version + "' WHERE key = 'format_version'";
        sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr);
        sqlite3_close(db);
        EXPECT_NE(refused(file).find(std::string("format version ") + version), std::string::npos);
    }
    // A bad flush interval.
    EXPECT_TRUE(std::holds_alternative<std::string>(
        RecordingWriter::create(path("d.sqlite"), {}, WriterOptions{0, 10})));
    EXPECT_FALSE(fs::exists(path("d.sqlite")));
}

TEST_F(Recording, SigkillLosesAtMostTheLastFlushIntervalAndLeavesACleanFile) {
    // The child records one sample per millisecond (t_us = its index * 1000) with a 100 ms
    // flush interval and kills itself with SIGKILL after 600 samples: everything up to about
    // 500 ms must be in the file, and the file must be sound.
    const std::string p = path("killed.sqlite");
    const pid_t child = fork();
    ASSERT_NE(child, -1);
    if (child == 0) {
        auto w = RecordingWriter::create(p, {}, WriterOptions{100, 1000000});
        if (!std::holds_alternative<std::unique_ptr<RecordingWriter>>(w)) {
            _exit(3);
        }
        auto& writer = std::get<std::unique_ptr<RecordingWriter>>(w);
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < 600; ++i) {
            std::this_thread::sleep_until(start + std::chrono::milliseconds(i));
            writer->push(sample("t", "cf1", i * 1000, 9));
        }
        ::kill(::getpid(), SIGKILL);
        _exit(4);
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), SIGKILL);

    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "ok");
    sqlite3_finalize(st);
    sqlite3_close(db);

    auto r = open(p);
    ASSERT_TRUE(r);
    const auto got = all(*r);
    ASSERT_FALSE(got.empty());
    // Lost: at most what was queued since the last commit, 100 ms plus one commit's time.
    EXPECT_GE(*got.back().t_us, 599 * 1000 - 250 * 1000);
    for (std::size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i].t_us, static_cast<std::int64_t>(i) * 1000);  // no hole, no duplicate
    }
}

// ---- the bytes a recording keeps ------------------------------------------------------------

TEST(Cdr, EveryTypeRoundTripsAndTheKeyFollowsTheSample) {
    msg::State s;
    s.vehicle("cf7");
    s.t_us(123456789);
    s.pos_m({1.5F, -2.25F, 0.75F});
    s.flying(true);
    s.received_ns(42);
    const auto bytes = dds::to_cdr(s);
    ASSERT_GT(bytes.size(), 4U);
    msg::State back;
    ASSERT_TRUE(dds::from_cdr(bytes.data(), bytes.size(), back));
    EXPECT_EQ(back, s);
    EXPECT_EQ(svc::key_of(back).vehicle, "cf7");
    EXPECT_EQ(svc::key_of(back).t_us, 123456789);

    msg::InnovationBatch b;
    b.vehicle("cf1");
    for (int i = 0; i < 5; ++i) {
        msg::Innovation u;
        u.t_us(1000 + i);
        u.channel(msg::Channel::CHANNEL_HEADING);
        u.nis(0.5F * static_cast<float>(i));
        b.updates().push_back(u);
    }
    const auto bb = dds::to_cdr(b);
    msg::InnovationBatch bback;
    ASSERT_TRUE(dds::from_cdr(bb.data(), bb.size(), bback));
    EXPECT_EQ(bback, b);
    EXPECT_EQ(svc::key_of(bback).t_us, 1000);  // a batch is filed at its first update

    msg::Heartbeat h;
    h.service("cfguard-outage@host");
    h.vehicles().push_back("cf1");
    const auto hb = dds::to_cdr(h);
    msg::Heartbeat hback;
    ASSERT_TRUE(dds::from_cdr(hb.data(), hb.size(), hback));
    EXPECT_EQ(hback, h);
    EXPECT_EQ(svc::key_of(hback).vehicle, "");
    EXPECT_FALSE(svc::key_of(hback).t_us);
}

TEST(Cdr, TruncatedOrGarbageBytesAreRefusedAndLeaveTheSampleAlone) {
    msg::FaultEvent f;
    f.vehicle("cf1");
    f.kind("run_test");
    f.t_us(5);
    const auto bytes = dds::to_cdr(f);
    msg::FaultEvent out;
    out.kind("untouched");
    for (std::size_t n = 0; n < bytes.size(); n += 3) {
        EXPECT_FALSE(dds::from_cdr(bytes.data(), n, out)) << n << " of " << bytes.size();
    }
    EXPECT_STREQ(out.kind().c_str(), "untouched");
    // A sequence length far beyond its bound and the buffer.
    msg::InnovationBatch b;
    b.vehicle("cf1");
    auto bb = dds::to_cdr(b);
    // Encapsulation (4 bytes), the key string "cf1" (length 4 + 4 bytes), then the sequence
    // length, little-endian.
    constexpr std::size_t kLengthAt = 4 + 4 + 4;
    {
        msg::InnovationBatch one = b;
        one.updates().push_back(msg::Innovation{});
        const auto ob = dds::to_cdr(one);
        ASSERT_GT(ob.size(), kLengthAt);
        ASSERT_EQ(ob[kLengthAt], 1);  // the offset is where the length lives
    }
    bb[kLengthAt + 2] = 0xFF;
    msg::InnovationBatch bout;
    EXPECT_FALSE(dds::from_cdr(bb.data(), bb.size(), bout));
    EXPECT_FALSE(dds::from_cdr(nullptr, 0, bout));
}

}  // namespace
}  // namespace cfguard::recorder
