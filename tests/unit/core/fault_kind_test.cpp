// SPDX-License-Identifier: Apache-2.0
// The names are the arbiter config's keys and the IDL's kind strings (docs/arbiter.md,
// docs/dds.md), written out by hand.
#include <gtest/gtest.h>

#include "cfguard/core/fault_kind.hpp"

namespace cfguard::core {
namespace {

TEST(FaultKind, EveryNameReadsBackAsItsKind) {
    const std::array<std::pair<std::string_view, FaultKind>, 20> expected{{
        {"run_test", FaultKind::kRunTest},
        {"scalar_freq", FaultKind::kScalarFreq},
        {"ow", FaultKind::kOw},
        {"user", FaultKind::kUser},
        {"station_lost", FaultKind::kStationLost},
        {"unbalance", FaultKind::kUnbalance},
        {"detector_lost", FaultKind::kDetectorLost},
        {"operator_land", FaultKind::kOperatorLand},
        {"operator_stop", FaultKind::kOperatorStop},
        {"tumble", FaultKind::kTumble},
        {"reboot", FaultKind::kReboot},
        {"station_down", FaultKind::kStationDown},
        {"link_lost", FaultKind::kLinkLost},
        {"radio_down", FaultKind::kRadioDown},
        {"make_room", FaultKind::kMakeRoom},
        {"fleet_hold", FaultKind::kFleetHold},
        {"station_noise", FaultKind::kStationNoise},
        {"station_degraded", FaultKind::kStationDegraded},
        {"link_silent", FaultKind::kLinkSilent},
        {"gateway_down", FaultKind::kGatewayDown},
    }};
    for (const auto& [name, kind] : expected) {
        EXPECT_EQ(to_string(kind), name);
        EXPECT_EQ(fault_kind(name), kind) << name;
    }
}

TEST(FaultKind, ALabsOwnKindIsOutsideTheVocabulary) {
    EXPECT_FALSE(fault_kind("battery"));
    EXPECT_FALSE(fault_kind(""));
    EXPECT_FALSE(fault_kind("Run_Test"));  // names are exact
}

}  // namespace
}  // namespace cfguard::core
