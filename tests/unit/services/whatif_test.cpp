// SPDX-License-Identifier: Apache-2.0
// cfguard whatif on a synthetic recording: a vehicle hovering with one sweep update every
// 20 ms until 8.000 s, then silence; states at 100 Hz to 15 s. With the defaults the outage
// detector fires at 9.100 s (1.1 s of silence, on its 20 Hz grid); with a 2 s timeout at
// 10.000 s; with the outage detector off never.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cfguard/dds/dds.hpp"
#include "whatif_command.hpp"

namespace cfguard::svc {
namespace {

namespace fs = std::filesystem;

class Whatif : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = fs::temp_directory_path() / ("cfguard_whatif_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        recording_ = (dir_ / "flight.sqlite").string();
        auto created = recorder::RecordingWriter::create(recording_, {});
        ASSERT_TRUE(std::holds_alternative<std::unique_ptr<recorder::RecordingWriter>>(created));
        auto& w = std::get<std::unique_ptr<recorder::RecordingWriter>>(created);
        for (std::int64_t t = 0; t <= 15000000; t += 10000) {
            if (t % 20000 == 0 && t <= 8000000) {
                msg::InnovationBatch b;
                b.vehicle("cf1");
                msg::Innovation u;
                u.t_us(t);
                u.channel(msg::Channel::CHANNEL_SWEEP);
                u.nis(1.0F);
                b.updates().push_back(u);
                w->push({dds::topic::kInnovation, "cf1", t, t * 1000, 0, dds::to_cdr(b)});
            }
            msg::State s;
            s.vehicle("cf1");
            s.t_us(t);
            s.pos_m({0.0F, 0.0F, 1.0F});
            s.flying(t >= 1000000);
            w->push({dds::topic::kState, "cf1", t, t * 1000 + 1, 0, dds::to_cdr(s)});
        }
        w->close();
        ASSERT_EQ(w->stats().written, 1501U + 401U);
    }
    static void TearDownTestSuite() { fs::remove_all(dir_); }

    static std::unique_ptr<recorder::RecordingReader> reader() {
        auto r = recorder::RecordingReader::open(recording_);
        return std::move(std::get<std::unique_ptr<recorder::RecordingReader>>(r));
    }
    static std::string config_file(const char* name, const char* text) {
        const auto p = (dir_ / name).string();
        std::ofstream(p) << text;
        return p;
    }

    static fs::path dir_;
    static std::string recording_;
};
fs::path Whatif::dir_;
std::string Whatif::recording_;

std::vector<Outcome> decided(const recorder::RecordingReader& r, const core::Config& c) {
    std::vector<Outcome> out;
    EXPECT_FALSE(decide(r, c, "", out));
    return out;
}

TEST_F(Whatif, TheDefaultsSeeTheOutageAfterItsTimeoutAndDescend) {
    const auto out = decided(*reader(), core::default_config());
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out[0], (Outcome{"cf1", "fault", "scalar_freq sweep start", 9100000}));
    EXPECT_EQ(out[1], (Outcome{"cf1", "action", "descent (scalar_freq) levelout", 9100000}));
}

TEST_F(Whatif, ALongerTimeoutMovesTheFaultAndTheAction) {
    core::Config longer = core::default_config();
    longer.detect.outage.timeout_us = 2000000;
    const auto changes =
        compare(decided(*reader(), core::default_config()), decided(*reader(), longer));
    int moved = 0;
    for (const auto& c : changes) {
        const bool ours = c.base.detail == "scalar_freq sweep start" ||
                          c.base.detail == "descent (scalar_freq) levelout";
        if (c.kind == OutcomeChange::Kind::kMoved && ours) {
            EXPECT_EQ(c.base.t_us, 9100000);
            EXPECT_EQ(c.other.t_us, 10000000);
            ++moved;
        }
    }
    EXPECT_EQ(moved, 2);
}

TEST_F(Whatif, WithoutTheOutageDetectorEverythingIsLostAndTheCommandSaysSo) {
    const std::string off = config_file("off.json", R"({"outage": {"enabled": false}})");
    std::ostringstream out;
    std::ostringstream err;
    WhatifOptions o;
    o.recording = recording_;
    o.config_path = off;
    ASSERT_EQ(run_whatif(o, out, err), 0) << err.str();
    const std::string text = out.str();
    EXPECT_NE(text.find("0 gained"), std::string::npos) << text;
    EXPECT_NE(text.find("lost    cf1         fault  scalar_freq sweep start"), std::string::npos)
        << text;
    EXPECT_EQ(text.find("moved"), text.find("moved, "));  // no moved line, only the count
    o.json = true;
    std::ostringstream js;
    ASSERT_EQ(run_whatif(o, js, err), 0);
    EXPECT_NE(js.str().find("\"change\": \"lost\""), std::string::npos);
    EXPECT_EQ(js.str().find("\"change\": \"gained\""), std::string::npos);
}

TEST_F(Whatif, SameConfigurationNothingChanges) {
    const auto a = decided(*reader(), core::default_config());
    const auto changes = compare(a, a);
    ASSERT_EQ(changes.size(), a.size());
    for (const auto& c : changes) {
        EXPECT_EQ(c.kind, OutcomeChange::Kind::kSame);
    }
}

TEST_F(Whatif, BadInputGetsAClearErrorAndExitCode) {
    std::ostringstream out;
    std::ostringstream err;
    WhatifOptions o;
    o.recording = recording_;
    o.config_path = config_file("bad.json", R"({"outage": {"timeout_ms": -5}})");
    EXPECT_EQ(run_whatif(o, out, err), 2);
    EXPECT_NE(err.str().find("/outage/timeout_ms"), std::string::npos) << err.str();
    err.str("");
    o.config_path = config_file("ok.json", "{}");
    o.recording = (dir_ / "nothing.sqlite").string();
    EXPECT_EQ(run_whatif(o, out, err), 1);
    EXPECT_NE(err.str().find("no recording"), std::string::npos) << err.str();
}

}  // namespace
}  // namespace cfguard::svc
