// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: any bytes as the files a lab writes besides the detectors config: a
// scenario (config/scenarios/), a suite (its cells' scenarios found from config/suites/, so
// that a fuzzed suite reaches the shipped scenarios), and a lab file (`cfguard up`, relative
// paths from config/). Each is accepted or refused with a reason; nothing else may happen, and
// what is accepted keeps the ranges the loaders promise.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include "cfguard/evaluate/suite.hpp"
#include "cfguard/sim/scenario.hpp"
#include "lab_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const std::string config = CFGUARD_SOURCE_DIR "/config";

    const auto scenario = cfguard::gateway::sim::parse_scenario(text);
    if (!scenario.scenario && scenario.error.reason.empty()) {
        __builtin_trap();  // a refusal says why
    }
    if (scenario.scenario && !(scenario.scenario->duration_s > 0.0)) {
        __builtin_trap();
    }

    const auto suite = cfguard::evaluate::parse_suite(text, config + "/suites");
    if (!suite.suite && suite.error.reason.empty()) {
        __builtin_trap();
    }
    if (suite.suite && suite.suite->cells.empty()) {
        __builtin_trap();  // a suite flies something
    }

    const auto lab = cfguard::svc::parse_lab(text, config);
    if (const auto* why = std::get_if<std::string>(&lab); why != nullptr && why->empty()) {
        __builtin_trap();
    }
    if (const auto* l = std::get_if<cfguard::svc::LabConfig>(&lab);
        l != nullptr && (l->domain < 0 || l->domain > 232)) {
        __builtin_trap();
    }
    return 0;
}
