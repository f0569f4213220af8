// SPDX-License-Identifier: Apache-2.0
// cfguard evaluate: suite files, the closed loop, the columns of Tables 5.1/5.3, determinism.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cfguard/evaluate/evaluate.hpp"
#include "cfguard/evaluate/plot.hpp"

namespace cfguard::evaluate {
namespace {

namespace fs = std::filesystem;
using gateway::sim::FaultInjection;
using gateway::sim::Scenario;

const fs::path kScenarios = fs::path(CFGUARD_SOURCE_DIR) / "config" / "scenarios";
const fs::path kSuites = fs::path(CFGUARD_SOURCE_DIR) / "config" / "suites";

Scenario hover(double duration_s) {
    Scenario s;
    s.duration_s = duration_s;
    s.strategy.base_thrust = 44600.0;
    s.trajectory.type = gateway::sim::TrajectoryConfig::Type::kHover;
    return s;
}

// ---- suite files ----------------------------------------------------------------------------

SuiteResult parse(const std::string& text) { return parse_suite(text, kSuites); }

TEST(Suite, ShippedSuitesAllParse) {
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(kSuites)) {
        if (e.path().extension() != ".json") {
            continue;
        }
        const std::string name = e.path().stem().string();
        const SuiteResult r = load_suite(resolve_suite(name, kSuites));
        ASSERT_TRUE(r.suite) << name << ": " << r.error.pointer << " " << r.error.reason;
        EXPECT_EQ(r.suite->name, name);
        ++n;
    }
    EXPECT_GE(n, 6u) << "config/suites/ read";
}

TEST(Suite, CellNamesOfTheThesisSuitesAreTheOnesChecksRead) {
    const auto t51 = load_suite(resolve_suite("thesis-5.1", kSuites));
    ASSERT_TRUE(t51.suite);
    std::vector<std::string> names;
    for (const auto& c : t51.suite->cells) {
        names.push_back(c.name);
    }
    const std::vector<std::string> expected{
        "nominal-default", "nominal-highspeed", "4sigma-default", "4sigma-highspeed",
        "6sigma-default",  "6sigma-highspeed",  "8sigma-default", "8sigma-highspeed"};
    EXPECT_EQ(names, expected);
    const auto t53 = load_suite(resolve_suite("thesis-5.3", kSuites));
    ASSERT_TRUE(t53.suite);
    ASSERT_EQ(t53.suite->cells.size(), 12U);
    EXPECT_EQ(t53.suite->cells[1].name, "1ms-acceleration");
    EXPECT_EQ(t53.suite->cells[1].strategy, core::Strategy::kAcceleration);
    EXPECT_EQ(t53.suite->cells[11].name, "3ms-velocity-pwm");
    EXPECT_EQ(t53.suite->cells[11].strategy, core::Strategy::kPwm);
    EXPECT_FALSE(t53.suite->cells[0].nominal);  // the outage is an injected fault
    EXPECT_TRUE(t51.suite->cells[0].nominal);
}

TEST(Suite, NameOrPath) {
    EXPECT_EQ(resolve_suite("thesis-5.1", "/s"), fs::path("/s/thesis-5.1.json"));
    EXPECT_EQ(resolve_suite("my.json", "/s"), fs::path("my.json"));
    EXPECT_EQ(resolve_suite("dir/x", "/s"), fs::path("dir/x"));
}

TEST(Suite, BadInputNamesWhereAndWhy) {
    const std::string cell = R"({"name":"a","scenario":"../scenarios/hover.json"})";
    struct Case {
        std::string text;
        std::string pointer;
        std::string reason_part;
    };
    const std::vector<Case> cases{
        {"{", "", "syntax error"},
        {R"({"cells":[)" + cell + "]}", "/suite", "missing"},
        {R"({"suite":"s","cells":[]})", "/cells", "non-empty"},
        {R"({"suite":"s","colour":1,"cells":[)" + cell + "]}", "/colour", "unknown key"},
        {R"({"suite":"s","detect":"nis","cells":[)" + cell + "]}", "/detect", "one of"},
        {R"({"suite":"s","cells":[{"name":"a"}]})", "/cells/0/scenario", "missing"},
        {R"({"suite":"s","cells":[{"name":"a","scenario":"nope.json"}]})", "/cells/0/scenario",
         "cannot read"},
        {R"({"suite":"s","cells":[{"name":"a","scenario":"../scenarios/hover.json",)"
         R"("strategy":"fast"}]})",
         "/cells/0/strategy", "velocity-pwm"},
        {R"({"suite":"s","cells":[)" + cell + "," + cell + "]}", "/cells/1/name", "duplicate"},
        {R"({"suite":"s","cells":[{"name":"a","scenario":"../scenarios/hover.json",)"
         R"("target":{"max_triggers":-1}}]})",
         "/cells/0/target/max_triggers", "must be in"},
        {R"({"suite":"s","cells":[{"name":"a","scenario":"../scenarios/hover.json",)"
         R"("thesis":{"runs":"five"}}]})",
         "/cells/0/thesis/runs", "number"},
        {R"({"suite":"s","cells":[{"name":"a","scenario":"../scenarios/hover.json",)"
         R"("damaged":5}]})",
         "/cells/0/damaged", "must be in"},
    };
    for (const Case& c : cases) {
        const SuiteResult r = parse(c.text);
        EXPECT_FALSE(r.suite) << c.text;
        EXPECT_EQ(r.error.pointer, c.pointer) << c.text << ": " << r.error.reason;
        EXPECT_NE(r.error.reason.find(c.reason_part), std::string::npos)
            << c.text << ": " << r.error.reason;
    }
}

TEST(Suite, ABadScenarioFileIsReportedWithItsOwnPointer) {
    const fs::path dir = fs::temp_directory_path() / "cfguard_suite_test";
    fs::create_directories(dir);
    std::ofstream(dir / "bad.json") << R"({"duration_s": -1})";
    const SuiteResult r =
        parse_suite(R"({"suite":"s","cells":[{"name":"a","scenario":"bad.json"}]})", dir);
    ASSERT_FALSE(r.suite);
    EXPECT_EQ(r.error.pointer, "/cells/0/scenario");
    EXPECT_NE(r.error.reason.find("/duration_s"), std::string::npos) << r.error.reason;
}

// ---- the columns ----------------------------------------------------------------------------

RunResult detected_run(double onset, double detected) {
    RunResult r;
    r.onset_s = onset;
    r.detected_s = detected;
    r.detect_kind_s = detected;
    r.first_fault_s = detected;
    r.first_fault_kind = "run_test";
    return r;
}

TEST(Summarise, TriggersTimesAndPercentileByHand) {
    Cell cell;
    cell.name = "c";
    cell.detect = "run_test";
    cell.nominal = false;
    std::vector<RunResult> runs;
    // Delays 0.1 ... 1.0 s: mean 0.55, nearest-rank p90 = the 9th of 10 = 0.9.
    for (int i = 1; i <= 10; ++i) {
        runs.push_back(detected_run(5.0, 5.0 + 0.1 * i));
    }
    RunResult missed;
    missed.onset_s = 5.0;
    runs.push_back(missed);
    RunResult early = detected_run(5.0, 6.0);
    early.false_alarm = true;  // a fault at 4 s, before the onset
    early.first_fault_s = 4.0;
    runs.push_back(early);
    const CellResult c = summarise(cell, runs);
    EXPECT_EQ(c.runs, 12);
    EXPECT_EQ(c.triggers, 11);
    EXPECT_EQ(c.false_alarms, 1);
    ASSERT_TRUE(c.ttd_mean_s);
    EXPECT_NEAR(*c.ttd_mean_s, (5.5 + 1.0) / 11.0, 1e-9);
    ASSERT_TRUE(c.ttd_p90_s);
    // Sorted delays 0.1..1.0 and 1.0: rank ceil(0.9 * 11) = 10 -> 1.0.
    EXPECT_NEAR(*c.ttd_p90_s, 1.0, 1e-9);
}

TEST(Summarise, NominalCellCountsEveryFaultAsFalseAlarm) {
    Cell cell;
    cell.detect = "run_test";
    cell.nominal = true;
    RunResult quiet;
    RunResult other;
    other.first_fault_s = 3.0;
    other.first_fault_kind = "scalar_freq";
    RunResult run_test;
    run_test.first_fault_s = 3.0;
    run_test.detect_kind_s = 3.0;
    const CellResult c = summarise(cell, {quiet, other, run_test});
    EXPECT_EQ(c.triggers, 1);
    EXPECT_EQ(c.false_alarms, 2);
    EXPECT_FALSE(c.ttd_mean_s);
}

TEST(Summarise, GroundDistanceLeveloutVelocitiesAndTargets) {
    Cell cell;
    cell.detect = "scalar_freq";
    cell.nominal = false;
    cell.target.max_ground_distance_m = 1.0;
    cell.target.max_crashes = 0;
    cell.target.min_trigger_fraction = 1.0;
    RunResult a = detected_run(12.0, 13.1);
    a.ground_distance_m = 0.5;
    a.levelout_end_s = 14.0;
    a.v_true_levelout_mps = 0.4;
    a.v_est_levelout_mps = 0.1;
    RunResult b = detected_run(12.0, 13.1);
    b.ground_distance_m = 2.5;
    b.crashed = true;
    b.levelout_end_s = 14.0;
    b.v_true_levelout_mps = 0.6;
    b.v_est_levelout_mps = 0.3;
    const CellResult c = summarise(cell, {a, b});
    EXPECT_NEAR(*c.ground_distance_m, 1.5, 1e-12);
    EXPECT_NEAR(*c.v_true_levelout_mps, 0.5, 1e-12);
    EXPECT_NEAR(*c.v_est_levelout_mps, 0.2, 1e-12);
    EXPECT_EQ(c.crashes, 1);
    ASSERT_EQ(c.missed.size(), 2U);  // crashes and distance; both runs triggered
    EXPECT_NE(c.missed[0].find("crashes"), std::string::npos);
    EXPECT_NE(c.missed[1].find("ground distance 1.50 m > 1.00 m"), std::string::npos);
}

TEST(Summarise, UnbalanceVerdicts) {
    Cell cell;
    cell.detect = "unbalance";
    cell.damaged = 2;
    cell.nominal = false;
    RunResult right;
    right.unbalance_damaged = 2;
    RunResult wrong;
    wrong.unbalance_damaged = 4;
    RunResult none;
    const CellResult c = summarise(cell, {right, wrong, none});
    EXPECT_EQ(c.triggers, 1);
    EXPECT_EQ(c.false_alarms, 1);
}

// ---- the closed loop ------------------------------------------------------------------------

TEST(ClosedLoop, NominalHoverRaisesNothingAndKeepsFlying) {
    const RunResult r = run_closed_loop(hover(20.0), 7, core::default_config(), {});
    EXPECT_FALSE(r.first_fault_s) << r.first_fault_kind;
    EXPECT_FALSE(r.override_s);
    EXPECT_FALSE(r.landed_s);
    EXPECT_NEAR(r.end_s, 20.0, 1e-9);
}

TEST(ClosedLoop, DeckDetachIsDetectedWithinOneDeckSampleAndLandsTheVehicle) {
    Scenario s = hover(30.0);
    FaultInjection f;
    f.type = FaultInjection::Type::kDeckDetach;
    f.at_s = 8.2;
    s.faults.push_back(f);
    LoopOptions o;
    o.detect = "ow";
    const RunResult r = run_closed_loop(s, 3, core::default_config(), o);
    ASSERT_TRUE(r.onset_s);
    EXPECT_NEAR(*r.onset_s, 8.2, 1e-9);
    ASSERT_TRUE(r.detected_s);
    // Decks are sampled at 2 Hz (every 500 ms of vehicle time): the next sample is at 8.5 s.
    EXPECT_NEAR(*r.detected_s, 8.5, 1e-9);
    EXPECT_FALSE(r.false_alarm);
    ASSERT_TRUE(r.override_s);
    EXPECT_EQ(r.override_action, "descent");  // the default action for ow
    EXPECT_EQ(r.override_reason, "ow");
    ASSERT_TRUE(r.landed_s);
    EXPECT_FALSE(r.crashed);
    // Descent from a 1 m hover with roll/pitch held: it lands where it was, within a metre.
    ASSERT_TRUE(r.ground_distance_m);
    EXPECT_LT(*r.ground_distance_m, 1.0);
    EXPECT_LT(r.end_s, 30.0);  // the flight ends half a second after touchdown
}

TEST(ClosedLoop, TotalOutageIsDetectedAfterTheTimeoutAndScriptedOverridesAreIgnored) {
    Scenario s = hover(30.0);
    FaultInjection outage;
    outage.type = FaultInjection::Type::kLighthouseOutage;
    outage.at_s = 8.0;
    FaultInjection scripted;  // would descend at 8.5 s if the loop obeyed it
    scripted.type = FaultInjection::Type::kOverride;
    scripted.at_s = 8.5;
    s.faults = {outage, scripted};
    LoopOptions o;
    o.detect = "scalar_freq";
    const RunResult r = run_closed_loop(s, 3, core::default_config(), o);
    ASSERT_TRUE(r.detected_s);
    // The last sweep update came at or before 8.0 s; the 1.1 s timeout is evaluated at 20 Hz.
    EXPECT_GE(*r.detected_s - 8.0, 1.05);
    EXPECT_LE(*r.detected_s - 8.0, 1.1 + 0.05 + 1e-9);
    ASSERT_TRUE(r.override_s);
    EXPECT_GE(*r.override_s, *r.detected_s);
    EXPECT_TRUE(r.landed_s);
}

// Watched as stock firmware: no innovation stream. A total outage is then seen from the stations
// in use and their logged angles, and 8 sigma_R of sweep noise from the predicted angles; a
// nominal hover raises nothing.
TEST(ClosedLoop, StockModeSeesOutagesFromTheStationsInUseAndNoiseFromPredictedAngles) {
    LoopOptions o;
    o.stock = true;
    const RunResult nominal = run_closed_loop(hover(20.0), 7, core::default_config(), o);
    EXPECT_FALSE(nominal.first_fault_s) << nominal.first_fault_kind;

    Scenario dark = hover(30.0);
    FaultInjection outage;
    outage.type = FaultInjection::Type::kLighthouseOutage;
    outage.at_s = 8.0;
    dark.faults = {outage};
    o.detect = "scalar_freq";
    const RunResult r = run_closed_loop(dark, 3, core::default_config(), o);
    ASSERT_TRUE(r.detected_s);
    // The last result came at or before 8.0 s (every 20 ms); bsActive holds it 100 ms, but the
    // logged angles stop at once: the 1.1 s count from the last one that moved (evaluated at
    // 20 Hz and on the 100 Hz state samples).
    EXPECT_GE(*r.detected_s - 8.0, 1.1 - 0.02 - 1e-9);
    EXPECT_LE(*r.detected_s - 8.0, 1.1 + 0.05 + 1e-9);
    EXPECT_TRUE(r.landed_s);

    Scenario noisy = hover(20.0);
    FaultInjection noise;
    noise.type = FaultInjection::Type::kSweepNoise;
    noise.at_s = 8.0;
    noise.sigma_multiple = 8.0;
    noisy.faults = {noise};
    o.detect = "run_test";
    const RunResult n = run_closed_loop(noisy, 3, core::default_config(), o);
    ASSERT_TRUE(n.detected_s);
    EXPECT_FALSE(n.false_alarm);
    EXPECT_LT(*n.detected_s - 8.0, 3.0);
    // Without the stream the extension's own updates never reach the engine: the same flight
    // with them is caught sooner.
    o.stock = false;
    const RunResult with = run_closed_loop(noisy, 3, core::default_config(), o);
    ASSERT_TRUE(with.detected_s);
    EXPECT_LT(*with.detected_s, *n.detected_s);
}

// Stock firmware, both decks lost at 8 s: the Flow deck's ranger stands still (ow after 1 s of
// it, at the next 10 Hz sample) and the Lighthouse deck's station map freezes at both stations:
// only its logged angles standing still make it an outage, 1.1 s after the last that moved.
TEST(ClosedLoop, StockModeSeesALostDeckStackByItsRangerAndItsAngles) {
    Scenario s = hover(20.0);
    FaultInjection detach;
    detach.type = FaultInjection::Type::kDeckDetach;
    detach.at_s = 8.0;
    s.faults = {detach, detach};
    LoopOptions o;
    o.stock = true;
    o.detect = "scalar_freq";
    const RunResult r = run_closed_loop(s, 3, core::default_config(), o);
    ASSERT_TRUE(r.detected_s);
    EXPECT_GE(*r.detected_s - 8.0, 1.1 - 0.02 - 1e-9);
    EXPECT_LE(*r.detected_s - 8.0, 1.1 + 0.05 + 1e-9);
    EXPECT_FALSE(r.false_alarm);
    o.detect = "ow";
    const RunResult d = run_closed_loop(s, 3, core::default_config(), o);
    ASSERT_TRUE(d.detected_s);
    // The last reading before 8.0 s was sampled at 7.9 or 8.0 s; still for 1 s.
    EXPECT_GE(*d.detected_s, 8.9 - 1e-9);
    EXPECT_LE(*d.detected_s, 9.1 + 1e-9);
    EXPECT_EQ(d.first_fault_kind, "ow");
}

TEST(ClosedLoop, TheDragObserverStopsTheVehicleTheDriftingEstimateCannot) {
    std::ifstream in(kScenarios / "thesis-5.3-circle-2ms.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto parsed = gateway::sim::parse_scenario(text);
    ASSERT_TRUE(parsed.scenario) << parsed.error.pointer << ": " << parsed.error.reason;
    LoopOptions o;
    o.detect = "scalar_freq";
    core::Config with = core::default_config();
    with.arbiter.strategy.strategy = core::Strategy::kKalman;
    with.arbiter.strategy.base_thrust = parsed.scenario->strategy.base_thrust;
    Scenario s = *parsed.scenario;
    s.strategy = with.arbiter.strategy;
    core::Config without = with;
    without.velocity_observer.enabled = false;
    const RunResult corrected = run_closed_loop(s, 5, with, o);
    const RunResult drifting = run_closed_loop(s, 5, without, o);
    ASSERT_TRUE(corrected.ground_distance_m && drifting.ground_distance_m);
    EXPECT_FALSE(corrected.crashed);
    // The outage leaves the estimate about 1 m/s off by the override (docs/evaluation.md): the
    // levelout on it leaves that speed to carry the vehicle metres; corrected, it stops.
    EXPECT_GT(*drifting.ground_distance_m, 2.0);
    EXPECT_LT(*corrected.ground_distance_m, 0.8);
}

TEST(ClosedLoop, PositionsBackDuringTheOverrideEndTheCorrection) {
    std::ifstream in(kScenarios / "thesis-5.3-circle-2ms.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto parsed = gateway::sim::parse_scenario(text);
    ASSERT_TRUE(parsed.scenario) << parsed.error.pointer << ": " << parsed.error.reason;
    Scenario s = *parsed.scenario;
    for (FaultInjection& f : s.faults) {
        if (f.type == FaultInjection::Type::kLighthouseOutage) {
            f.duration_s = 1.5;  // from 12 s; detected at 13.1 s: back in the levelout
        }
    }
    LoopOptions o;
    o.detect = "scalar_freq";
    core::Config c = core::default_config();
    c.arbiter.strategy.strategy = core::Strategy::kKalman;
    c.arbiter.strategy.base_thrust = s.strategy.base_thrust;
    s.strategy = c.arbiter.strategy;
    const RunResult r = run_closed_loop(s, 5, c, o);
    ASSERT_TRUE(r.override_s && r.ground_distance_m);
    EXPECT_FALSE(r.crashed);
    // Kept, the correction made for the drifted estimate (about 1 m/s) would fly the vehicle,
    // whose estimate the positions have put right, away at that speed until it lands: 2.9 m.
    // Restored, 0.88-1.02 m over seeds 1-20 (the levelout began on the drifted estimate).
    EXPECT_LT(*r.ground_distance_m, 1.5);
}

// ---- the whole evaluation -------------------------------------------------------------------

TEST(Evaluate, SameSeedSameJsonForAnyNumberOfJobs) {
    const auto suite = load_suite(resolve_suite("deck", kSuites));
    ASSERT_TRUE(suite.suite);
    EvaluationOptions o;
    o.runs = 2;
    o.seed = 11;
    o.jobs = 1;
    const std::string one =
        to_json(*suite.suite, evaluate(*suite.suite, core::default_config(), o));
    o.jobs = 3;
    const std::string three =
        to_json(*suite.suite, evaluate(*suite.suite, core::default_config(), o));
    EXPECT_EQ(one, three);
    const auto j = nlohmann::json::parse(one);
    EXPECT_EQ(j["suite"], "deck");
    ASSERT_EQ(j["cells"].size(), 2U);
    EXPECT_EQ(j["cells"][0]["name"], "hover-nominal");
    EXPECT_EQ(j["cells"][0]["triggers"], 0);
    EXPECT_EQ(j["cells"][1]["name"], "detach");
    EXPECT_EQ(j["cells"][1]["triggers"], 2);
    EXPECT_EQ(j["cells"][1]["per_run"][1]["seed"], 12);
    o.seed = 12;  // another seed: other noise, other numbers
    const std::string other =
        to_json(*suite.suite, evaluate(*suite.suite, core::default_config(), o));
    EXPECT_NE(one, other);
}

TEST(Evaluate, StopSkipsTheRemainingRunsAndSaysSo) {
    const auto suite = load_suite(resolve_suite("deck", kSuites));
    ASSERT_TRUE(suite.suite);
    std::atomic<bool> stop{true};
    EvaluationOptions o;
    o.runs = 3;
    o.stop = &stop;
    const Evaluation e = evaluate(*suite.suite, core::default_config(), o);
    EXPECT_FALSE(e.complete);
    EXPECT_EQ(e.cells[0].runs, 0);
}

TEST(Evaluate, CellConfigTakesTheVehiclesStrategyConstants) {
    Cell cell;
    cell.scenario.strategy.base_thrust = 44600.0;
    cell.scenario.strategy.descent_timeout_us = 9000000;
    cell.scenario.strategy.descent_timeout_margin = 3.0;  // not a vehicle constant: ignored
    cell.strategy = core::Strategy::kPwm;
    core::Config config = core::default_config();
    config.arbiter.strategy.descent_timeout_margin = 0.25;
    const core::Config c = cell_config(config, cell);
    EXPECT_EQ(c.arbiter.strategy.base_thrust, 44600.0);
    EXPECT_EQ(c.arbiter.strategy.descent_timeout_us, 9000000);
    EXPECT_EQ(c.arbiter.strategy.descent_timeout_margin, 0.25);
    EXPECT_EQ(c.arbiter.strategy.strategy, core::Strategy::kPwm);
    EXPECT_EQ(c.arbiter.actions, core::default_config().arbiter.actions);
}

// ---- plots ----------------------------------------------------------------------------------

TEST(Plot, SvgHasItsSeriesMarksAndEscapedText) {
    Chart c;
    c.title = "a < b & c";
    c.series.push_back({"line", "#000", {{0.0, 1.0}, {1.0, 2.0}, {2.0, 4.0}}, false});
    c.series.push_back({"dots", "#f00", {{0.5, 1.5}}, true});
    c.marks.emplace_back(1.0, "onset");
    const std::string svg = render_svg(c);
    EXPECT_EQ(svg.rfind("<svg", 0), 0U);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_NE(svg.find("a &lt; b &amp; c"), std::string::npos);
    EXPECT_NE(svg.find("<polyline"), std::string::npos);
    EXPECT_NE(svg.find("<circle"), std::string::npos);
    EXPECT_NE(svg.find(">onset<"), std::string::npos);
    EXPECT_EQ(svg.find('<', svg.find("a &lt;")), svg.find("</text>", svg.find("a &lt;")));
}

TEST(Plot, LogAxisLeavesOutNonPositivePointsAndEmptyChartsStillRender) {
    Chart c;
    c.log_y = true;
    c.series.push_back({"nis", "#000", {{0.0, 0.0}, {1.0, -1.0}}, false});
    const std::string svg = render_svg(c);
    EXPECT_EQ(svg.find("<polyline"), std::string::npos);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

}  // namespace
}  // namespace cfguard::evaluate
