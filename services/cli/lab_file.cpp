// SPDX-License-Identifier: Apache-2.0
#include "lab_file.hpp"

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace cfguard::svc {

using json = nlohmann::json;

namespace {

struct LabError {
    std::string pointer;
    std::string reason;
};

void check_keys(const json& j, const std::string& at, std::initializer_list<const char*> keys) {
    for (const auto& [k, v] : j.items()) {
        bool known = k == "$schema" || k == "description";
        for (const char* key : keys) {
            known = known || k == key;
        }
        if (!known) {
            throw LabError{at + "/" + k, "unknown key"};
        }
    }
}

std::string string_at(const json& j, const std::string& at) {
    if (!j.is_string() || j.get<std::string>().empty()) {
        throw LabError{at, "must be a non-empty string"};
    }
    return j.get<std::string>();
}

std::vector<std::string> strings_at(const json& j, const std::string& at) {
    if (!j.is_array()) {
        throw LabError{at, "must be an array of strings"};
    }
    std::vector<std::string> out;
    for (std::size_t i = 0; i < j.size(); ++i) {
        if (!j[i].is_string()) {
            throw LabError{at + "/" + std::to_string(i), "must be a string"};
        }
        out.push_back(j[i].get<std::string>());
    }
    return out;
}

double number_at(const json& j, const std::string& at, double lo, double hi) {
    if (!j.is_number() || j.get<double>() < lo || j.get<double>() > hi) {
        char range[64];
        std::snprintf(range, sizeof range, "must be a number in %g..%g", lo, hi);
        throw LabError{at, range};
    }
    return j.get<double>();
}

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

}  // namespace

std::variant<LabConfig, std::string> parse_lab(const std::string& text,
                                               const std::string& base_dir) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
        return std::string("not a JSON object");
    }
    LabConfig lab;
    try {
        check_keys(j, "",
                   {"domain", "qos_file", "participant_profile", "discovery_server", "partitions",
                    "simulator", "services"});
        if (j.contains("domain")) {
            lab.domain = static_cast<int>(number_at(j["domain"], "/domain", 0, 232));
        }
        if (j.contains("qos_file")) {
            lab.qos_file = string_at(j["qos_file"], "/qos_file");
        }
        if (j.contains("participant_profile")) {
            lab.participant_profile = string_at(j["participant_profile"], "/participant_profile");
        }
        if (j.contains("discovery_server")) {
            lab.discovery_server = string_at(j["discovery_server"], "/discovery_server");
            if (!valid_server_list(lab.discovery_server)) {
                throw LabError{"/discovery_server", "must be ADDR:PORT, several separated by ';'"};
            }
        }
        if (j.contains("partitions")) {
            lab.partitions = strings_at(j["partitions"], "/partitions");
        }
        if (j.contains("simulator")) {
            const json& s = j["simulator"];
            if (!s.is_object()) {
                throw LabError{"/simulator", "must be an object"};
            }
            check_keys(s, "/simulator", {"port", "speed", "args", "vehicles"});
            if (s.contains("port")) {
                lab.sim_port = static_cast<int>(number_at(s["port"], "/simulator/port", 1, 65000));
            }
            if (s.contains("speed")) {
                lab.sim_speed = number_at(s["speed"], "/simulator/speed", 0.01, 100);
            }
            if (s.contains("args")) {
                lab.sim_args = strings_at(s["args"], "/simulator/args");
            }
            if (!s.contains("vehicles") || !s["vehicles"].is_array() || s["vehicles"].empty()) {
                throw LabError{"/simulator/vehicles", "must be a non-empty array"};
            }
            for (std::size_t i = 0; i < s["vehicles"].size(); ++i) {
                const std::string at = "/simulator/vehicles/" + std::to_string(i);
                const json& v = s["vehicles"][i];
                if (!v.is_object()) {
                    throw LabError{at, "must be an object"};
                }
                check_keys(v, at, {"name", "scenario", "relay_port"});
                LabVehicle lv{string_at(v.value("name", json()), at + "/name"),
                              string_at(v.value("scenario", json()), at + "/scenario")};
                if (v.contains("relay_port")) {
                    lv.relay_port =
                        static_cast<int>(number_at(v["relay_port"], at + "/relay_port", 1, 65535));
                }
                if (lv.name.size() > 11) {
                    throw LabError{at + "/name", "at most 11 characters (the DDS key)"};
                }
                std::filesystem::path p(lv.scenario);
                if (p.is_relative()) {
                    p = std::filesystem::path(base_dir) / p;
                }
                if (!std::filesystem::exists(p)) {
                    throw LabError{at + "/scenario", "no such file: " + p.string()};
                }
                lv.scenario = p.string();
                lab.vehicles.push_back(std::move(lv));
            }
        }
        if (!j.contains("services") || !j["services"].is_array() || j["services"].empty()) {
            throw LabError{"/services", "must be a non-empty array"};
        }
        for (std::size_t i = 0; i < j["services"].size(); ++i) {
            const std::string at = "/services/" + std::to_string(i);
            const json& s = j["services"][i];
            if (!s.is_object()) {
                throw LabError{at, "must be an object"};
            }
            check_keys(s, at, {"name", "program", "args", "restart"});
            LabService svc;
            svc.program = string_at(s.value("program", json()), at + "/program");
            svc.name = s.contains("name") ? string_at(s["name"], at + "/name") : svc.program;
            if (s.contains("args")) {
                svc.args = strings_at(s["args"], at + "/args");
                // "{lab}" stands for the lab file's directory, so that a lab names its own
                // files wherever it is started from.
                for (auto& a : svc.args) {
                    for (auto pos = a.find("{lab}"); pos != std::string::npos;
                         pos = a.find("{lab}", pos + base_dir.size())) {
                        a.replace(pos, 5, base_dir);
                    }
                }
            }
            if (s.contains("restart")) {
                const std::string r = string_at(s["restart"], at + "/restart");
                if (r == "never") {
                    svc.restart = RestartPolicy::kNever;
                } else if (r == "on-failure") {
                    svc.restart = RestartPolicy::kOnFailure;
                } else if (r == "always") {
                    svc.restart = RestartPolicy::kAlways;
                } else {
                    throw LabError{at + "/restart", "must be never, on-failure or always"};
                }
            }
            lab.services.push_back(std::move(svc));
        }
    } catch (const LabError& e) {
        return (e.pointer.empty() ? std::string("/") : e.pointer) + ": " + e.reason;
    }
    return lab;
}

}  // namespace cfguard::svc
