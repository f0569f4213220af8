// SPDX-License-Identifier: Apache-2.0
#include "lab_file.hpp"

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "cfguard/core/json_reader.hpp"

namespace cfguard::svc {

using core::JsonReader;
using json = JsonReader::json;

namespace {

constexpr std::array<std::pair<RestartPolicy, std::string_view>, 3> kRestart{{
    {RestartPolicy::kNever, "never"},
    {RestartPolicy::kOnFailure, "on-failure"},
    {RestartPolicy::kAlways, "always"},
}};

/// "HOST:PORT" items separated by ';' (an empty item skips a server id), as the services take
/// them; the address itself is checked by each service when it starts.
bool valid_server_list(const std::string& list) {
    bool any = false;
    std::size_t start = 0;
    while (start <= list.size()) {
        const std::size_t end = std::min(list.find(';', start), list.size());
        const std::string item = list.substr(start, end - start);
        start = end + 1;
        if (item.empty()) {
            continue;
        }
        const auto colon = item.rfind(':');
        if (colon == 0 || colon == std::string::npos || colon + 1 == item.size() ||
            item.find_first_of(" \t") != std::string::npos) {
            return false;
        }
        const std::string port = item.substr(colon + 1);
        if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
            std::stoi(port) < 1 || std::stoi(port) > 65535) {
            return false;
        }
        any = true;
    }
    return any;
}

/// "{lab}" stands for the lab file's directory, so that a lab names its own files wherever it
/// is started from.
void expand_lab_dir(std::string& arg, const std::string& base_dir) {
    for (auto pos = arg.find("{lab}"); pos != std::string::npos;
         pos = arg.find("{lab}", pos + base_dir.size())) {
        arg.replace(pos, 5, base_dir);
    }
}

// A path the lab file names: relative ones are from the lab file's directory.
std::filesystem::path from_lab_dir(const std::string& path, const std::string& base_dir) {
    const std::filesystem::path p(path);
    return p.is_relative() ? std::filesystem::path(base_dir) / p : p;
}

void parse_vehicle(JsonReader& r, const json& v, const std::string& at, const std::string& base_dir,
                   LabConfig& lab) {
    if (!r.object(v, at, {"$schema", "description", "name", "scenario", "relay_port"})) {
        return;
    }
    LabVehicle lv;
    std::int64_t relay = 0;
    if (!r.text(v, at, "name", lv.name, true) || !r.text(v, at, "scenario", lv.scenario, true) ||
        !r.integer(v, at, "relay_port", relay, 1, 65535)) {
        return;
    }
    lv.relay_port = static_cast<int>(relay);
    if (lv.name.size() > 11) {
        r.fail(at + "/name", "at most 11 characters (the DDS key)");
        return;
    }
    const std::filesystem::path p = from_lab_dir(lv.scenario, base_dir);
    if (!std::filesystem::exists(p)) {
        r.fail(at + "/scenario", "no such file: " + p.string());
        return;
    }
    lv.scenario = p.string();
    lab.vehicles.push_back(std::move(lv));
}

void parse_simulator(JsonReader& r, const json& s, const std::string& base_dir, LabConfig& lab) {
    const std::string at = "/simulator";
    if (!r.object(s, at, {"$schema", "description", "port", "speed", "args", "vehicles"})) {
        return;
    }
    std::int64_t port = lab.sim_port;
    r.integer(s, at, "port", port, 1, 65000);
    lab.sim_port = static_cast<int>(port);
    r.number(s, at, "speed", lab.sim_speed, 0.01, 100);
    r.texts(s, at, "args", lab.sim_args);
    if (const json* vehicles = r.ok() ? r.items(s, at, "vehicles") : nullptr) {
        for (std::size_t i = 0; i < vehicles->size() && r.ok(); ++i) {
            parse_vehicle(r, (*vehicles)[i], at + "/vehicles/" + std::to_string(i), base_dir, lab);
        }
    }
}

void parse_service(JsonReader& r, const json& s, const std::string& at, const std::string& base_dir,
                   LabConfig& lab) {
    if (!r.object(s, at, {"$schema", "description", "name", "program", "args", "restart"})) {
        return;
    }
    LabService svc;
    if (!r.text(s, at, "program", svc.program, true) || !r.text(s, at, "name", svc.name) ||
        !r.texts(s, at, "args", svc.args) || !r.choice(s, at, "restart", svc.restart, kRestart)) {
        return;
    }
    if (svc.name.empty()) {
        svc.name = svc.program;
    }
    for (auto& a : svc.args) {
        expand_lab_dir(a, base_dir);
    }
    lab.services.push_back(std::move(svc));
}

}  // namespace

std::variant<LabConfig, std::string> load_lab(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        return "cannot read " + path;
    }
    std::stringstream text;
    text << f.rdbuf();
    const auto base = std::filesystem::path(path).parent_path();
    auto parsed = parse_lab(text.str(), base.empty() ? "." : base.string());
    if (auto* e = std::get_if<std::string>(&parsed)) {
        return path + ": " + *e;
    }
    return parsed;
}

RestartDelay restart_delay(int failures, std::chrono::milliseconds ran) {
    if (ran > std::chrono::seconds(30)) {
        failures = 0;
    }
    return {std::chrono::milliseconds(500 << std::min(failures, 4)), failures + 1};
}

LabPlan plan_lab(const LabConfig& lab, const std::string& bin_dir) {
    LabPlan plan;
    plan.environment.emplace_back("CFGUARD_DOMAIN", std::to_string(lab.domain));
    if (!lab.participant_profile.empty()) {
        plan.environment.emplace_back("CFGUARD_PARTICIPANT_PROFILE", lab.participant_profile);
    }
    if (lab.qos_file) {
        plan.environment.emplace_back("FASTRTPS_DEFAULT_PROFILES_FILE", *lab.qos_file);
    }
    if (!lab.discovery_server.empty()) {
        plan.environment.emplace_back("CFGUARD_DISCOVERY_SERVER", lab.discovery_server);
    }
    if (!lab.security_dir.empty()) {
        plan.environment.emplace_back("CFGUARD_SECURITY_DIR", lab.security_dir);
    }
    std::vector<std::string> uris;
    std::vector<std::string> relays;
    if (!lab.vehicles.empty()) {
        LabService sim{"sim",
                       "cfguard-sim",
                       {"serve", "--port", std::to_string(lab.sim_port)},
                       RestartPolicy::kNever};
        std::ostringstream speed;
        speed << lab.sim_speed;
        sim.args.insert(sim.args.end(), {"--speed", speed.str()});
        for (std::size_t i = 0; i < lab.vehicles.size(); ++i) {
            sim.args.insert(sim.args.end(), {"--scenario", lab.vehicles[i].scenario});
            uris.push_back(lab.vehicles[i].name + "=udp://127.0.0.1:" +
                           std::to_string(lab.sim_port + static_cast<int>(i)));
            if (lab.vehicles[i].relay_port > 0) {
                relays.push_back(lab.vehicles[i].name + "=" +
                                 std::to_string(lab.vehicles[i].relay_port));
            }
        }
        sim.args.insert(sim.args.end(), lab.sim_args.begin(), lab.sim_args.end());
        plan.processes.push_back({std::move(sim), {}, {}});
    }
    for (const auto& s : lab.services) {
        LabProcess p{s, {}, {}};
        if (s.program.rfind("cfguard-", 0) == 0 && s.program != "cfguard-sim") {
            for (const auto& partition : lab.partitions) {
                p.service.args.insert(p.service.args.end(), {"--partition", partition});
            }
        }
        if (s.program == "cfguard-gateway") {
            for (const auto& u : uris) {
                p.service.args.insert(p.service.args.end(), {"--uri", u});
            }
            for (const auto& r : relays) {
                p.service.args.insert(p.service.args.end(), {"--relay", r});
            }
        }
        if (!lab.security_dir.empty()) {
            p.environment.emplace_back("CFGUARD_SECURITY_IDENTITY", s.name);
        }
        plan.processes.push_back(std::move(p));
    }
    for (auto& p : plan.processes) {
        p.path = p.service.program.find('/') == std::string::npos
                     ? (std::filesystem::path(bin_dir) / p.service.program).string()
                     : p.service.program;
    }
    return plan;
}

std::variant<const LabProcess*, std::string> find_process(const LabPlan& plan,
                                                          const std::string& name) {
    std::vector<const LabProcess*> by_program;
    std::string names;
    for (const auto& p : plan.processes) {
        if (p.service.name == name) {
            return &p;
        }
        if (p.service.program == name) {
            by_program.push_back(&p);
        }
        names += (names.empty() ? "" : ", ") + p.service.name;
    }
    if (by_program.size() == 1) {
        return by_program.front();
    }
    if (by_program.empty()) {
        return "no process named " + name + " in this lab (it has " + names + ")";
    }
    return std::to_string(by_program.size()) + " processes run " + name + ": name one of " + names;
}

std::variant<LabConfig, std::string> parse_lab(const std::string& text,
                                               const std::string& base_dir) {
    const auto report = [](const core::ConfigError& e) {
        return (e.pointer.empty() ? std::string("/") : e.pointer) + ": " + e.reason;
    };
    core::ConfigError syntax;
    const auto doc = JsonReader::parse(text, syntax);
    if (!doc) {
        return report(syntax);
    }
    const json& j = *doc;
    JsonReader r;
    LabConfig lab;
    if (r.object(j, "",
                 {"$schema", "description", "domain", "qos_file", "participant_profile",
                  "discovery_server", "partitions", "security", "simulator", "services"})) {
        std::int64_t domain = lab.domain;
        r.integer(j, "", "domain", domain, 0, 232);
        lab.domain = static_cast<int>(domain);
        std::string qos;
        if (r.text(j, "", "qos_file", qos) && !qos.empty()) {
            lab.qos_file = qos;
        }
        r.text(j, "", "participant_profile", lab.participant_profile);
        if (r.text(j, "", "discovery_server", lab.discovery_server) &&
            !lab.discovery_server.empty() && !valid_server_list(lab.discovery_server)) {
            r.fail("/discovery_server", "must be ADDR:PORT, several separated by ';'");
        }
        r.texts(j, "", "partitions", lab.partitions);
        std::string security;
        if (r.text(j, "", "security", security) && !security.empty()) {
            lab.security_dir = from_lab_dir(security, base_dir).string();
        }
        if (const auto s = j.find("simulator"); r.ok() && s != j.end()) {
            parse_simulator(r, *s, base_dir, lab);
        }
        if (const json* services = r.ok() ? r.items(j, "", "services") : nullptr) {
            for (std::size_t i = 0; i < services->size() && r.ok(); ++i) {
                parse_service(r, (*services)[i], "/services/" + std::to_string(i), base_dir, lab);
            }
        }
    }
    if (!r.ok()) {
        return report(r.error());
    }
    return lab;
}

}  // namespace cfguard::svc
