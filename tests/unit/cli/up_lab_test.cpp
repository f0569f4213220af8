// SPDX-License-Identifier: Apache-2.0
// Lab files for cfguard up: the shipped one, and the errors a typo gives.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "lab_file.hpp"

namespace cfguard::svc {
namespace {

std::string read(const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

std::string error_of(const std::string& text) {
    auto r = parse_lab(text, CFGUARD_SOURCE_DIR "/config");
    return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "";
}

TEST(LabFile, TheShippedDemoLabParses) {
    auto r =
        parse_lab(read(CFGUARD_SOURCE_DIR "/config/lab-sim.json"), CFGUARD_SOURCE_DIR "/config");
    ASSERT_TRUE(std::holds_alternative<LabConfig>(r)) << std::get<std::string>(r);
    const auto& lab = std::get<LabConfig>(r);
    EXPECT_EQ(lab.domain, 0);
    ASSERT_EQ(lab.vehicles.size(), 3u);
    EXPECT_EQ(lab.vehicles[0].name, "nominal");
    EXPECT_EQ(lab.vehicles[1].scenario, CFGUARD_SOURCE_DIR "/config/scenarios/noise-hover.json");
    ASSERT_EQ(lab.services.size(), 6u);
    EXPECT_EQ(lab.services[4].program, "cfguard-gateway");
    EXPECT_EQ(lab.services[5].program, "cfguard-dashboard");
    // {lab}: the lab file's directory.
    EXPECT_EQ(lab.services[3].args, (std::vector<std::string>{"--config", CFGUARD_SOURCE_DIR
                                                              "/config/arbiter-sim.json"}));
    EXPECT_EQ(lab.services[4].restart, RestartPolicy::kOnFailure);
    EXPECT_EQ(lab.sim_port, 19850);
}

TEST(LabFile, DefaultsWhenOnlyServicesAreGiven) {
    auto r = parse_lab(R"({"services": [{"program": "cfguard-arbiter"}]})", ".");
    ASSERT_TRUE(std::holds_alternative<LabConfig>(r));
    const auto& lab = std::get<LabConfig>(r);
    EXPECT_EQ(lab.domain, 0);
    EXPECT_TRUE(lab.vehicles.empty());
    EXPECT_EQ(lab.services[0].name, "cfguard-arbiter");
    EXPECT_TRUE(lab.services[0].args.empty());
}

TEST(LabFile, DiscoveryServersAreAListOfAddressesAndPorts) {
    auto r = parse_lab(
        R"({"discovery_server": "127.0.0.1:11811;10.0.0.2:11812", "services": [{"program": "a"}]})",
        ".");
    ASSERT_TRUE(std::holds_alternative<LabConfig>(r)) << std::get<std::string>(r);
    EXPECT_EQ(std::get<LabConfig>(r).discovery_server, "127.0.0.1:11811;10.0.0.2:11812");
    // An empty position skips a server id, as in ROS_DISCOVERY_SERVER.
    EXPECT_EQ(
        error_of(R"({"discovery_server": ";127.0.0.1:11812", "services": [{"program": "a"}]})"),
        "");
    EXPECT_EQ(error_of(R"({"discovery_server": "", "services": [{"program": "a"}]})"),
              R"(/discovery_server: expected a non-empty string, got string "")");
    for (const char* bad :
         {"127.0.0.1", "127.0.0.1:", ":11811", "127.0.0.1:70000", "127.0.0.1:11a", "a b:1", ";;"}) {
        EXPECT_EQ(error_of(std::string(R"({"discovery_server": ")") + bad +
                           R"(", "services": [{"program": "a"}]})"),
                  "/discovery_server: must be ADDR:PORT, several separated by ';'")
            << bad;
    }
}

TEST(LabFile, AVehiclesRelayPortIsReadAndChecked) {
    auto r = parse_lab(R"({"services": [{"program": "a"}], "simulator": {"vehicles": [
                            {"name": "cf1", "scenario": "scenarios/commanded.json",
                             "relay_port": 19900},
                            {"name": "cf2", "scenario": "scenarios/hover.json"}]}})",
                       CFGUARD_SOURCE_DIR "/config");
    ASSERT_TRUE(std::holds_alternative<LabConfig>(r)) << std::get<std::string>(r);
    EXPECT_EQ(std::get<LabConfig>(r).vehicles[0].relay_port, 19900);
    EXPECT_EQ(std::get<LabConfig>(r).vehicles[1].relay_port, 0) << "none unless asked";
    EXPECT_EQ(error_of(R"({"services": [{"program": "a"}], "simulator": {"vehicles": [
                           {"name": "cf1", "scenario": "scenarios/hover.json",
                            "relay_port": 70000}]}})"),
              "/simulator/vehicles/0/relay_port: must be in [1, 65535], got 70000");
}

TEST(LabFile, ErrorsNameThePointerAndTheReason) {
    EXPECT_EQ(error_of("[1]"), "/: expected an object, got array [1]");
    EXPECT_EQ(
        error_of("{\n  \"services\": [,]}").rfind("/: syntax error at line 2, column 16: ", 0), 0u)
        << error_of("{\n  \"services\": [,]}");
    EXPECT_EQ(error_of("{}"), R"(/services: missing required key "services")");
    EXPECT_EQ(error_of(R"({"services": []})"),
              "/services: expected a non-empty array, got array []");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a"}], "domain": 1.5})"),
              "/domain: expected an integer, got number 1.5");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a"}], "domain": 300})"),
              "/domain: must be in [0, 232], got 300");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a", "args": [1]}]})"),
              "/services/0/args/0: expected a string, got number 1");
    EXPECT_EQ(error_of(R"({"services": [{"program": ""}]})"),
              R"(/services/0/program: expected a non-empty string, got string "")");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a"}], "simulator": {"vehicles": []}})"),
              "/simulator/vehicles: expected a non-empty array, got array []");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a"}],
                           "simulator": {"vehicles": [{"name": "twelve_chars", "scenario": "x"}]}})"),
              "/simulator/vehicles/0/name: at most 11 characters (the DDS key)");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a", "restart": "sometimes"}]})"),
              "/services/0/restart: must be one of never, on-failure, always, got string "
              "\"sometimes\"");
    EXPECT_EQ(error_of(R"({"services": [{"program": "a", "retry": 3}]})"),
              "/services/0/retry: unknown key \"retry\" (allowed: $schema, description, name, "
              "program, args, restart)");
    EXPECT_NE(error_of(R"({"services": [{"program": "a"}],
                           "simulator": {"vehicles": [{"name": "cf1", "scenario": "nope.json"}]}})")
                  .find("/simulator/vehicles/0/scenario: no such file"),
              std::string::npos);
}

TEST(LabFile, TheRadioExampleParsesWithItsInstalledPaths) {
    auto r = parse_lab(read(CFGUARD_SOURCE_DIR "/config/examples/lab-radio.json"),
                       CFGUARD_SOURCE_DIR "/config/examples");
    ASSERT_TRUE(std::holds_alternative<LabConfig>(r)) << std::get<std::string>(r);
    const auto& lab = std::get<LabConfig>(r);
    EXPECT_TRUE(lab.vehicles.empty()) << "real vehicles: no simulator";
    ASSERT_EQ(lab.services.size(), 8u);
    EXPECT_EQ(lab.services[0].program, "cfguard-gateway");
    EXPECT_EQ(lab.services[0].args[1], "cf1=radio://0/80/2M/E7E7E7E701");
    EXPECT_EQ(lab.services[6].args,
              (std::vector<std::string>{"--dir", "/var/lib/cfguard/recordings"}));
}

// What cfguard up starts and a unit's --exec becomes: the same plan.
LabPlan plan_of(const std::string& text) {
    auto r = parse_lab(text, CFGUARD_SOURCE_DIR "/config");
    EXPECT_TRUE(std::holds_alternative<LabConfig>(r)) << std::get<std::string>(r);
    return plan_lab(std::get<LabConfig>(r), "/opt/bin");
}

TEST(LabPlan, TheSimulatorComesFirstAndTheGatewayGetsItsVehicles) {
    const LabPlan plan = plan_of(R"({"domain": 7, "partitions": ["room1"],
        "simulator": {"port": 20000, "speed": 2, "vehicles": [
            {"name": "a", "scenario": "scenarios/hover.json", "relay_port": 20100},
            {"name": "b", "scenario": "scenarios/hover.json"}]},
        "services": [{"name": "gw", "program": "cfguard-gateway", "args": ["--tick-ms", "5"]},
                     {"program": "cfguard", "args": ["watch"]},
                     {"program": "/usr/local/bin/mine"}]})");
    EXPECT_EQ(plan.environment,
              (std::vector<std::pair<std::string, std::string>>{{"CFGUARD_DOMAIN", "7"}}));
    ASSERT_EQ(plan.processes.size(), 4u);
    const std::string hover = CFGUARD_SOURCE_DIR "/config/scenarios/hover.json";
    EXPECT_EQ(plan.processes[0].path, "/opt/bin/cfguard-sim");
    EXPECT_EQ(plan.processes[0].service.args,
              (std::vector<std::string>{"serve", "--port", "20000", "--speed", "2", "--scenario",
                                        hover, "--scenario", hover}));
    EXPECT_EQ(plan.processes[1].path, "/opt/bin/cfguard-gateway");
    EXPECT_EQ(plan.processes[1].service.args,
              (std::vector<std::string>{"--tick-ms", "5", "--partition", "room1", "--uri",
                                        "a=udp://127.0.0.1:20000", "--uri",
                                        "b=udp://127.0.0.1:20001", "--relay", "a=20100"}));
    // The partition is a cfguard-* service's option: the cfguard tool and others get none.
    EXPECT_EQ(plan.processes[2].service.args, (std::vector<std::string>{"watch"}));
    EXPECT_EQ(plan.processes[3].path, "/usr/local/bin/mine");
}

TEST(LabPlan, TheEnvironmentCarriesTheLabsDdsSettings) {
    const LabPlan plan = plan_of(R"({"qos_file": "/etc/q.xml", "participant_profile": "p",
        "discovery_server": "127.0.0.1:11811", "services": [{"program": "cfguard-arbiter"}]})");
    EXPECT_EQ(plan.environment, (std::vector<std::pair<std::string, std::string>>{
                                    {"CFGUARD_DOMAIN", "0"},
                                    {"CFGUARD_PARTICIPANT_PROFILE", "p"},
                                    {"FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/q.xml"},
                                    {"CFGUARD_DISCOVERY_SERVER", "127.0.0.1:11811"}}));
}

TEST(LabPlan, ASecuredLabGivesEveryServiceTheIdentityOfItsName) {
    const LabPlan plan = plan_of(R"({"security": "sec",
        "simulator": {"vehicles": [{"name": "a", "scenario": "scenarios/hover.json"}]},
        "services": [{"name": "gw", "program": "cfguard-gateway"},
                     {"program": "cfguard-arbiter"}]})");
    EXPECT_EQ(plan.environment.back(),
              (std::pair<std::string, std::string>{"CFGUARD_SECURITY_DIR",
                                                   CFGUARD_SOURCE_DIR "/config/sec"}));
    ASSERT_EQ(plan.processes.size(), 3u);
    EXPECT_TRUE(plan.processes[0].environment.empty()) << "the simulator is not on DDS";
    using Env = std::vector<std::pair<std::string, std::string>>;
    EXPECT_EQ(plan.processes[1].environment, (Env{{"CFGUARD_SECURITY_IDENTITY", "gw"}}));
    EXPECT_EQ(plan.processes[2].environment,
              (Env{{"CFGUARD_SECURITY_IDENTITY", "cfguard-arbiter"}}));
    EXPECT_TRUE(plan_of(R"({"services": [{"program": "x"}]})").processes[0].environment.empty())
        << "security is off unless the lab names its directory";
}

std::string found_name(const LabPlan& plan, const std::string& name) {
    const auto f = find_process(plan, name);
    return std::holds_alternative<std::string>(f) ? "error: " + std::get<std::string>(f)
                                                  : std::get<const LabProcess*>(f)->service.name;
}

TEST(LabPlan, ExecFindsAServiceByNameOrByItsOnlyProgram) {
    const LabPlan plan = plan_of(R"({"services": [
        {"name": "gateway", "program": "cfguard-gateway"},
        {"name": "d1", "program": "cfguard-deck"}, {"name": "d2", "program": "cfguard-deck"},
        {"name": "discovery-server", "program": "cfguard", "args": ["discovery-server"]}]})");
    EXPECT_EQ(found_name(plan, "gateway"), "gateway");
    EXPECT_EQ(found_name(plan, "cfguard-gateway"), "gateway");
    EXPECT_EQ(found_name(plan, "discovery-server"), "discovery-server");
    EXPECT_EQ(found_name(plan, "d2"), "d2");
    EXPECT_EQ(found_name(plan, "cfguard-deck"),
              "error: 2 processes run cfguard-deck: name one of gateway, d1, d2, discovery-server");
    EXPECT_EQ(found_name(plan, "cfguard-arbiter"),
              "error: no process named cfguard-arbiter in this lab (it has gateway, d1, d2, "
              "discovery-server)");
}

TEST(LabPlan, ARestartWaitsHalfASecondDoublingToEightAndAThirtySecondRunResetsIt) {
    using std::chrono::milliseconds;
    const auto wait = [](int failures, int ran_ms) {
        const auto d = restart_delay(failures, milliseconds(ran_ms));
        return std::pair{d.wait.count(), d.failures};
    };
    EXPECT_EQ(wait(0, 1000), (std::pair<long, int>{500, 1}));
    EXPECT_EQ(wait(1, 1000), (std::pair<long, int>{1000, 2}));
    EXPECT_EQ(wait(3, 1000), (std::pair<long, int>{4000, 4}));
    EXPECT_EQ(wait(4, 1000), (std::pair<long, int>{8000, 5}));
    EXPECT_EQ(wait(12, 29000), (std::pair<long, int>{8000, 13})) << "at most 8 s";
    EXPECT_EQ(wait(12, 31000), (std::pair<long, int>{500, 1})) << "a long run starts over";
}

}  // namespace
}  // namespace cfguard::svc
