// SPDX-License-Identifier: Apache-2.0
#include "cfguard/evaluate/suite.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <limits>
#include <sstream>

#include "cfguard/core/json_reader.hpp"

namespace cfguard::evaluate {
namespace {

using core::JsonReader;
using gateway::sim::FaultInjection;
using json = JsonReader::json;

constexpr std::array<std::pair<core::Strategy, std::string_view>, 4> kStrategyLabels{{
    {core::Strategy::kKalman, "kalman"},
    {core::Strategy::kAcceleration, "acceleration"},
    {core::Strategy::kAccelerationZero, "acceleration-zero"},
    {core::Strategy::kPwm, "velocity-pwm"},
}};

constexpr std::array<std::string_view, 5> kDetectKinds{"run_test", "scalar_freq", "ow", "user",
                                                       "unbalance"};
constexpr std::array<std::pair<Plot, std::string_view>, 4> kPlots{{
    {Plot::kNone, "none"},
    {Plot::kNis, "nis"},
    {Plot::kPath, "path"},
    {Plot::kUnbalance, "unbalance"},
}};

std::optional<std::string> read_text(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        return std::nullopt;
    }
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void parse_target(JsonReader& r, const json& j, const std::string& ptr, Target& t) {
    if (!r.object(j, ptr,
                  {"max_triggers", "min_trigger_fraction", "max_false_alarms", "max_ttd_mean_s",
                   "max_ground_distance_m", "max_crashes"})) {
        return;
    }
    const auto count = [&](const char* key, std::optional<int>& out) {
        std::int64_t v = -1;
        if (r.integer(j, ptr, key, v, 0, 1000000) && v >= 0) {
            out = static_cast<int>(v);
        }
    };
    const auto number = [&](const char* key, std::optional<double>& out, double hi) {
        double v = -1.0;
        if (r.number(j, ptr, key, v, 0.0, hi) && v >= 0.0) {
            out = v;
        }
    };
    count("max_triggers", t.max_triggers);
    count("max_false_alarms", t.max_false_alarms);
    count("max_crashes", t.max_crashes);
    number("min_trigger_fraction", t.min_trigger_fraction, 1.0);
    number("max_ttd_mean_s", t.max_ttd_mean_s, 3600.0);
    number("max_ground_distance_m", t.max_ground_distance_m, 1000.0);
}

void parse_cell(JsonReader& r, const json& j, const std::string& ptr,
                const std::filesystem::path& directory, const std::string& detect, Cell& c) {
    if (!r.object(j, ptr,
                  {"name", "scenario", "strategy", "detect", "nominal", "damaged", "thesis",
                   "target", "description"})) {
        return;
    }
    r.name(j, ptr, "name", c.name, true);
    std::string scenario;
    r.name(j, ptr, "scenario", scenario, true);
    c.detect = detect;
    r.one_of(j, ptr, "detect", c.detect, kDetectKinds);
    r.choice(j, ptr, "strategy", c.strategy, kStrategyLabels);
    std::int64_t damaged = 0;
    if (r.integer(j, ptr, "damaged", damaged, 0, 4)) {
        c.damaged = static_cast<int>(damaged);
    }
    if (const auto it = j.find("thesis"); it != j.end() && r.ok()) {
        if (!it->is_object()) {
            r.fail(ptr + "/thesis",
                   "expected an object of numbers, got " + core::describe_json(*it));
        }
        for (const auto& [key, value] : it->items()) {
            if (!value.is_number()) {
                r.fail(core::json_pointer_append(ptr + "/thesis", key),
                       "expected a number, got " + core::describe_json(value));
                break;
            }
            c.thesis.emplace_back(key, value.get<double>());
        }
    }
    if (const auto it = j.find("target"); it != j.end() && r.ok()) {
        parse_target(r, *it, ptr + "/target", c.target);
    }
    if (!r.ok()) {
        return;
    }
    c.scenario_path = directory / scenario;
    const auto text = read_text(c.scenario_path);
    if (!text) {
        r.fail(ptr + "/scenario", "cannot read " + c.scenario_path.string());
        return;
    }
    auto parsed = gateway::sim::parse_scenario(*text);
    if (!parsed.scenario) {
        r.fail(ptr + "/scenario",
               c.scenario_path.string() + ": " +
                   (parsed.error.pointer.empty() ? "" : parsed.error.pointer + ": ") +
                   parsed.error.reason);
        return;
    }
    c.scenario = std::move(*parsed.scenario);
    c.nominal = std::none_of(
        c.scenario.faults.begin(), c.scenario.faults.end(),
        [](const FaultInjection& f) { return f.type != FaultInjection::Type::kOverride; });
    r.boolean(j, ptr, "nominal", c.nominal);
}

}  // namespace

std::string_view strategy_label(core::Strategy s) {
    for (const auto& [strategy, label] : kStrategyLabels) {
        if (strategy == s) {
            return label;
        }
    }
    return "unknown";
}

std::optional<core::Strategy> parse_strategy_label(std::string_view s) {
    for (const auto& [strategy, label] : kStrategyLabels) {
        if (label == s) {
            return strategy;
        }
    }
    return std::nullopt;
}

SuiteResult parse_suite(std::string_view text, const std::filesystem::path& directory) {
    SuiteResult result;
    auto doc = JsonReader::parse(text, result.error);
    if (!doc) {
        return result;
    }
    JsonReader r;
    Suite s;
    std::string detect = "run_test";
    if (r.object(*doc, "",
                 {"$schema", "suite", "description", "detect", "plot", "unbalance", "cells"})) {
        r.name(*doc, "", "suite", s.name, true);
        if (const auto it = doc->find("description"); it != doc->end() && it->is_string()) {
            s.description = it->get<std::string>();
        }
        r.one_of(*doc, "", "detect", detect, kDetectKinds);
        r.choice(*doc, "", "plot", s.plot, kPlots);
        r.boolean(*doc, "", "unbalance", s.unbalance);
        const auto cells = doc->find("cells");
        if (r.ok() && (cells == doc->end() || !cells->is_array() || cells->empty())) {
            r.fail("/cells", "expected a non-empty array of cells");
        }
        for (std::size_t i = 0; r.ok() && i < cells->size(); ++i) {
            const std::string ptr = "/cells/" + std::to_string(i);
            Cell c;
            parse_cell(r, (*cells)[i], ptr, directory, detect, c);
            const auto same = [&](const Cell& o) { return o.name == c.name; };
            if (r.ok() && std::any_of(s.cells.begin(), s.cells.end(), same)) {
                r.fail(ptr + "/name", "duplicate cell name \"" + c.name + "\"");
            }
            if (r.ok() && c.detect == "unbalance") {
                s.unbalance = true;
            }
            s.cells.push_back(std::move(c));
        }
    }
    if (!r.ok()) {
        result.error = r.error();
        return result;
    }
    result.suite = std::move(s);
    return result;
}

SuiteResult load_suite(const std::filesystem::path& file) {
    const auto text = read_text(file);
    if (!text) {
        return {std::nullopt, {"", "cannot read suite file " + file.string()}};
    }
    SuiteResult r = parse_suite(*text, file.parent_path());
    if (!r.suite) {
        r.error.reason = file.string() + ": " + r.error.reason;
    }
    return r;
}

std::filesystem::path resolve_suite(std::string_view name_or_path,
                                    const std::filesystem::path& suites_dir) {
    const std::filesystem::path p(name_or_path);
    if (p.extension() == ".json" || p.has_parent_path()) {
        return p;
    }
    return suites_dir / (std::string(name_or_path) + ".json");
}

}  // namespace cfguard::evaluate
