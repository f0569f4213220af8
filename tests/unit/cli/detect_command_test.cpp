// SPDX-License-Identifier: Apache-2.0
#include "detect_command.hpp"

#include <nlohmann/json.hpp>

#include "cfguard/core/config_json.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace cfguard::svc {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kSource = CFGUARD_SOURCE_DIR;

fs::path temp_file(const std::string& name, const std::string& content) {
    const fs::path dir =
        fs::temp_directory_path() / ("cfguard_cli_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path p = dir / name;
    std::ofstream(p) << content;
    return p;
}

TEST(DetectCommand, ShippedConfigEqualsBuiltInDefaults) {
    const auto loaded = load_config(kSource + "/config/detectors.json");
    ASSERT_TRUE(std::holds_alternative<core::Config>(loaded)) << std::get<std::string>(loaded);
    EXPECT_TRUE(std::get<core::Config>(loaded) == core::default_config());
}

TEST(DetectCommand, ConfigErrorNamesFilePointerAndReason) {
    const auto path = temp_file("bad.json", R"({"residual": {"clear_after_ms": -5}})");
    const auto loaded = load_config(path.string());
    ASSERT_TRUE(std::holds_alternative<std::string>(loaded));
    const auto& msg = std::get<std::string>(loaded);
    EXPECT_THAT(msg, HasSubstr(path.string()));
    EXPECT_THAT(msg, HasSubstr("/residual/clear_after_ms"));
    EXPECT_THAT(msg, HasSubstr("must be in [0, 3600000]"));
}

TEST(DetectCommand, BadConfigExitsTwoAndMissingInputExitsOne) {
    std::ostringstream err;
    DetectOptions o;
    o.config_path = temp_file("syntax.json", "{").string();
    EXPECT_EQ(run_detect(o, err), 2);
    EXPECT_THAT(err.str(), HasSubstr("syntax error"));
    o.config_path.clear();
    o.input_path = "/nonexistent/input.jsonl";
    EXPECT_EQ(run_detect(o, err), 1);
    EXPECT_THAT(err.str(), HasSubstr("cannot read input /nonexistent/input.jsonl"));
}

TEST(DetectCommand, StreamWritesEventsAndCountsBadLines) {
    core::DetectorEngine engine(core::default_detector_config());
    // Default sweep channel: lambda = 0.95, v = 4, h = 30 at rest. A NIS of 100 after a quiet
    // start gives s = 0.95 * 100 = 95, g = 91 > 30: one violation each.
    std::istringstream in(
        R"({"t_us":0,"vehicle":"cf1","type":"state","vel":[0,0,0],"flying":true})"
        "\n"
        R"({"t_us":1000,"vehicle":"cf1","type":"update","channel":"sweep","nis":100})"
        "\n"
        "\n"
        "not json\n"
        R"({"t_us":2000,"vehicle":"cf1","type":"update","channel":"sweep","innovation":1,"variance":0})"
        "\n"
        R"({"t_us":500,"vehicle":"cf1","type":"decks","count":1})"
        "\n");
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    detect_stream(engine, in, out, OutputFormat::kJsonl, err, summary);
    EXPECT_EQ(out.str(), R"({"t_us":1000,"vehicle":"cf1","detector":"residual","channel":"sweep",)"
                         R"("event":"violation","g":91.0,"h":30.0})"
                         "\n");
    EXPECT_EQ(summary.lines, 6u);
    EXPECT_EQ(summary.blank, 1u);
    EXPECT_EQ(summary.input_errors[static_cast<std::size_t>(InputError::kMalformedJson)], 1u);
    EXPECT_EQ(summary.written, 1u);
    EXPECT_THAT(err.str(), HasSubstr("line 4: malformed_json"));
    EXPECT_EQ(engine.rejected(core::RejectReason::kBadVariance), 1u);
    EXPECT_EQ(engine.rejected(core::RejectReason::kTimeBackwards), 1u);
    EXPECT_EQ(format_summary("detect", summary, CoreCounts::of(engine), "events"),
              "cfguard detect: 6 lines read, 2 samples accepted, 3 rejected (malformed_json 1, "
              "bad_variance 1, time_backwards 1), 1 vehicles, 0 reboots, 1 events written");
}

TEST(DetectCommand, AStockVehiclesStateLinesCarryItsLighthouseOutage) {
    // bs_active 3 until 1.0 s, then 0: the lighthouse channel silent for 1.1 s at 2.1 s.
    core::DetectorEngine engine(core::default_detector_config());
    std::string lines;
    for (int t_ms = 0; t_ms <= 2200; t_ms += 100) {
        lines += R"({"t_us":)" + std::to_string(t_ms * 1000) +
                 R"(,"vehicle":"cf1","type":"state","vel":[0,0,0],"flying":true,"bs_active":)" +
                 (t_ms <= 1000 ? "3" : "0") + "}\n";
    }
    std::istringstream in(lines);
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    detect_stream(engine, in, out, OutputFormat::kJsonl, err, summary);
    EXPECT_EQ(out.str(), R"({"t_us":2100000,"vehicle":"cf1","detector":"outage","channel":)"
                         R"("lighthouse","event":"fault","kind":"scalar_freq","active":true,)"
                         R"("silent_s":1.1,"timeout_s":1.1})"
                         "\n");
}

TEST(DetectCommand, TableFormatListsFaultsAndSummarisesViolations) {
    core::DetectorEngine engine(core::default_detector_config());
    std::istringstream in(
        R"({"t_us":0,"vehicle":"cf1","type":"decks","count":2})"
        "\n"
        R"({"t_us":1000000,"vehicle":"cf1","type":"decks","count":1})"
        "\n"
        R"({"t_us":1000100,"vehicle":"cf1","type":"update","channel":"sweep","nis":100})"
        "\n");
    std::ostringstream out;
    std::ostringstream err;
    RunSummary summary;
    detect_stream(engine, in, out, OutputFormat::kTable, err, summary);
    EXPECT_THAT(out.str(),
                HasSubstr("     1.000  cf1          deck      ow            START   ow"));
    EXPECT_THAT(out.str(), HasSubstr("CUSUM violations:  cf1/sweep 1"));
}

}  // namespace
}  // namespace cfguard::svc

namespace cfguard::svc {
namespace {

// Every key the schema documents is one the parser knows, and the parser accepts the defaults
// the schema states: the two cannot drift apart silently.
TEST(DetectCommand, SchemaKeysAndDefaultsAreAcceptedByTheParser) {
    std::ifstream f(kSource + "/config/detectors.schema.json");
    const auto schema = nlohmann::json::parse(f);
    int checked = 0;
    for (const auto& [section, spec] : schema["properties"].items()) {
        if (section == "$schema") {
            continue;
        }
        if (spec.contains("default")) {
            const nlohmann::json doc{{section, spec["default"]}};
            const auto r = core::parse_config(doc.dump());
            EXPECT_TRUE(r.config) << doc.dump() << ": " << r.error.pointer << " " << r.error.reason;
            ++checked;
        }
        if (!spec.contains("properties")) {
            continue;
        }
        for (const auto& [key, sub] : spec["properties"].items()) {
            const nlohmann::json value =
                sub.contains("default") ? sub["default"] : nlohmann::json::object();
            const nlohmann::json doc{{section, {{key, value}}}};
            const auto r = core::parse_config(doc.dump());
            EXPECT_TRUE(r.config) << doc.dump() << ": " << r.error.pointer << " " << r.error.reason;
            ++checked;
        }
    }
    EXPECT_GE(checked, 10);
}

}  // namespace
}  // namespace cfguard::svc
