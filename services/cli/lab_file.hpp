// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <utility>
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
    /// DDS-Security's directory (`cfguard security init`), from the lab file's directory; empty:
    /// off. Each service then takes the identity of its name.
    std::string security_dir;
    std::vector<LabService> services;
    /// Simulated vehicles: `cfguard-sim serve` is started first and every cfguard-gateway gets
    /// their URIs.
    std::vector<LabVehicle> vehicles;
    int sim_port = 19850;
    double sim_speed = 1.0;
    std::vector<std::string> sim_args;
};

/// The wait before a failed process of a lab starts again: 0.5 s doubling to 8 s, back to
/// 0.5 s after a run of 30 s. `failures` counts the failed runs in a row before this one, `ran`
/// is how long the last one ran; it returns the wait and the count to keep.
struct RestartDelay {
    std::chrono::milliseconds wait;
    int failures;
};
RestartDelay restart_delay(int failures, std::chrono::milliseconds ran);

/// One process of a lab, as `cfguard up` starts it and a systemd unit runs it
/// (`cfguard up --exec`): the service with its complete arguments (the lab's partitions, the
/// simulated vehicles' URIs and relays) and its program's path.
struct LabProcess {
    LabService service;
    std::string path;  // beside `bin_dir` unless the program names a path
    /// Its own environment beside the lab's: its DDS-Security identity.
    std::vector<std::pair<std::string, std::string>> environment;
};

/// Everything a lab starts: the environment every process gets (the domain and the DDS
/// profile) and the processes, the simulator first when the lab has simulated vehicles.
struct LabPlan {
    std::vector<std::pair<std::string, std::string>> environment;
    std::vector<LabProcess> processes;
};

LabPlan plan_lab(const LabConfig& lab, const std::string& bin_dir);

/// The process that `name` names: the one whose service has that name, else the only one
/// running a program of that name. An error lists the lab's names.
std::variant<const LabProcess*, std::string> find_process(const LabPlan& plan,
                                                          const std::string& name);

/// Reads and parses the lab file at `path` (its scenarios and security directory from its own
/// directory); the error names the file.
std::variant<LabConfig, std::string> load_lab(const std::string& path);

/// Parses a lab file strictly: unknown keys, wrong types and bad values are errors naming the
/// JSON pointer. Relative scenario paths are taken from `base_dir` (the lab file's directory).
std::variant<LabConfig, std::string> parse_lab(const std::string& text,
                                               const std::string& base_dir);

}  // namespace cfguard::svc
