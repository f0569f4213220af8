// SPDX-License-Identifier: Apache-2.0
// cfguard tune on a recording: each vehicle's states and innovations are one nominal flight.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "cfguard/dds/dds.hpp"
#include "cfguard/recorder/recording.hpp"
#include "tune_command.hpp"

namespace cfguard::svc {
namespace {

namespace fs = std::filesystem;

TEST(TuneCommand, ARecordingCountsAsOneNominalFlightPerVehicle) {
    const fs::path dir = fs::temp_directory_path() / ("cfguard_tune_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string path = (dir / "nominal.sqlite").string();
    {
        auto created = recorder::RecordingWriter::create(path, {});
        ASSERT_TRUE(std::holds_alternative<std::unique_ptr<recorder::RecordingWriter>>(created));
        auto& w = std::get<std::unique_ptr<recorder::RecordingWriter>>(created);
        // Two vehicles, 10 s flying each, states at 100 Hz, one sweep update of NIS 1 per 10 ms.
        for (const char* v : {"a", "b"}) {
            for (std::int64_t t = 0; t < 10000000; t += 10000) {
                msg::State s;
                s.vehicle(v);
                s.t_us(t);
                s.flying(true);
                w->push({dds::topic::kState, v, t, t, 0, dds::to_cdr(s)});
                msg::InnovationBatch b;
                b.vehicle(v);
                msg::Innovation u;
                u.t_us(t);
                u.nis(1.0F);
                b.updates().push_back(u);
                w->push({dds::topic::kInnovation, v, t, t, 0, dds::to_cdr(b)});
            }
        }
        w->close();
    }
    TuneCommandOptions o;
    o.recordings = {path};
    o.flights = 0;
    o.delay_runs = 1;
    o.progress = false;
    std::ostringstream out;
    std::ostringstream err;
    ASSERT_EQ(run_tune(o, out, err), 0) << err.str();
    // 2 x 1000 updates of NIS 1: every percentile is 1; 2 x 999 intervals of 10 ms flown.
    EXPECT_NE(out.str().find("sweep        2000 updates  NIS mean 1.00  97/98/98.5/99th 1.00 / "
                             "1.00 / 1.00 / 1.00"),
              std::string::npos)
        << out.str();
    EXPECT_NE(out.str().find("false alarms in 20 s"), std::string::npos) << out.str();
    EXPECT_EQ(err.str().find("warning"), std::string::npos) << err.str();

    o.recordings = {(dir / "missing.sqlite").string()};
    EXPECT_EQ(run_tune(o, out, err), 1);
    o.recordings.clear();
    EXPECT_EQ(run_tune(o, out, err), 2);  // nothing to tune on
    fs::remove_all(dir);
}

}  // namespace
}  // namespace cfguard::svc
