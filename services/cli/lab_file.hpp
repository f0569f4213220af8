// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace cfguard::svc {

enum class RestartPolicy { kNever, kOnFailure, kAlways };

struct LabService {
    std::string name;     // log prefix
    std::string program;  // looked up beside the cfguard binary unless it contains a '/'
    std::vector<std::string> args;
    RestartPolicy restart = RestartPolicy::kOnFailure;
};

struct LabVehicle {
    std::string name;
    std::string scenario;
    /// The gateway's CRTP relay for this vehicle (--relay NAME=PORT): where the lab's own
    /// clients connect, udp://127.0.0.1:PORT. 0: none.
    int relay_port = 0;
};

/// A lab file (config/lab-sim.json; schema config/lab.schema.json).
struct LabConfig {
    int domain = 0;
    std::optional<std::string> qos_file;
    std::string participant_profile;  // empty: the services' default
    /// Discovery servers for every process (CFGUARD_DISCOVERY_SERVER): "ADDR:PORT", several
    /// separated by ';'. Empty: simple discovery.
    std::string discovery_server;
    std::vector<std::string> partitions;
    std::vector<LabService> services;
    /// Simulated vehicles: `cfguard-sim serve` is started first and every cfguard-gateway gets
    /// their URIs.
    std::vector<LabVehicle> vehicles;
    int sim_port = 19850;
    double sim_speed = 1.0;
    std::vector<std::string> sim_args;
};

/// Parses a lab file strictly: unknown keys, wrong types and bad values are errors naming the
/// JSON pointer. Relative scenario paths are taken from `base_dir` (the lab file's directory).
std::variant<LabConfig, std::string> parse_lab(const std::string& text,
                                               const std::string& base_dir);

}  // namespace cfguard::svc
