// SPDX-License-Identifier: Apache-2.0
#include "event_output.hpp"

#include <gtest/gtest.h>

namespace cfguard::svc {
namespace {

using core::DetectionEvent;
using core::Detector;
using core::EventType;
using core::FaultKind;

TEST(EventOutput, ViolationLineHasTheContractFields) {
    const DetectionEvent e{1250,
                           "cf1",
                           Detector::kResidual,
                           "sweep",
                           EventType::kViolation,
                           FaultKind::kRunTest,
                           true,
                           45.5,
                           33.25,
                           false};
    EXPECT_EQ(event_to_json(e),
              R"({"t_us":1250,"vehicle":"cf1","detector":"residual","channel":"sweep",)"
              R"("event":"violation","g":45.5,"h":33.25})");
}

TEST(EventOutput, FaultLines) {
    EXPECT_EQ(event_to_json({2000, "cf1", Detector::kResidual, "sweep", EventType::kFault,
                             FaultKind::kRunTest, true, 40.0, 30.0, false}),
              R"({"t_us":2000,"vehicle":"cf1","detector":"residual","channel":"sweep",)"
              R"("event":"fault","kind":"run_test","active":true,"g":40.0,"h":30.0})");
    EXPECT_EQ(event_to_json({1100000, "cf2", Detector::kOutage, "sweep", EventType::kFault,
                             FaultKind::kScalarFreq, true, 1.1, 1.1, false}),
              R"({"t_us":1100000,"vehicle":"cf2","detector":"outage","channel":"sweep",)"
              R"("event":"fault","kind":"scalar_freq","active":true,"silent_s":1.1,)"
              R"("timeout_s":1.1})");
    EXPECT_EQ(event_to_json({5, "cf1", Detector::kDeck, "ow", EventType::kFault, FaultKind::kOw,
                             true, 1.0, 2.0, false}),
              R"({"t_us":5,"vehicle":"cf1","detector":"deck","channel":"ow","event":"fault",)"
              R"("kind":"ow","active":true,"count":1,"boot_count":2})");
    EXPECT_EQ(event_to_json({5, "cf1", Detector::kUser, "hot", EventType::kFault, FaultKind::kUser,
                             false, 59.0, 60.0, false}),
              R"({"t_us":5,"vehicle":"cf1","detector":"user","channel":"hot","event":"fault",)"
              R"("kind":"user","active":false,"statistic":59.0,"threshold":60.0})");
}

TEST(EventOutput, AResidualFaultCarriesItsConfigurationsArl0WhenMeasured) {
    const DetectionEvent fault{2000,
                               "cf1",
                               Detector::kResidual,
                               "sweep",
                               EventType::kFault,
                               FaultKind::kRunTest,
                               true,
                               40.0,
                               30.0,
                               false};
    EXPECT_EQ(event_to_json(fault, 3948.5),
              R"({"t_us":2000,"vehicle":"cf1","detector":"residual","channel":"sweep",)"
              R"("event":"fault","kind":"run_test","active":true,"g":40.0,"h":30.0,)"
              R"("arl0_s":3948.5})");
    const DetectionEvent violation{2000,
                                   "cf1",
                                   Detector::kResidual,
                                   "sweep",
                                   EventType::kViolation,
                                   FaultKind::kRunTest,
                                   true,
                                   40.0,
                                   30.0,
                                   false};
    EXPECT_EQ(event_to_json(violation, 3948.5).find("arl0"), std::string::npos);
}

TEST(EventOutput, RebootLines) {
    EXPECT_EQ(event_to_json({100, "cf1", Detector::kVehicle, "", EventType::kReboot,
                             FaultKind::kRunTest, false, 5.0, 0.0, false}),
              R"({"t_us":100,"vehicle":"cf1","detector":"vehicle","event":"reboot",)"
              R"("previous_t_us":5000000})");
    EXPECT_EQ(event_to_json({100, "cf1", Detector::kDeck, "ow", EventType::kFault, FaultKind::kOw,
                             false, 0.0, 2.0, true}),
              R"({"t_us":100,"vehicle":"cf1","detector":"deck","channel":"ow","event":"fault",)"
              R"("kind":"ow","active":false,"reason":"reboot"})");
}

TEST(EventOutput, TableRowsForFaultsOnly) {
    const DetectionEvent v{1250,
                           "cf1",
                           Detector::kResidual,
                           "sweep",
                           EventType::kViolation,
                           FaultKind::kRunTest,
                           true,
                           45.5,
                           33.25,
                           false};
    EXPECT_TRUE(TimelineTable::row(v).empty());
    const std::string row =
        TimelineTable::row({3215000, "cf1", Detector::kResidual, "sweep", EventType::kFault,
                            FaultKind::kRunTest, true, 45.2, 33.1, false});
    EXPECT_EQ(row,
              "     3.215  cf1          residual  sweep         START   run_test     "
              "CUSUM g=45.2 > h=33.1\n");
}

}  // namespace
}  // namespace cfguard::svc
