// SPDX-License-Identifier: Apache-2.0
#pragma once

// DDS-Security for a lab (docs/security.md): Fast DDS' built-in plugins, PKI-DH authentication,
// access control and AES-GCM encryption, from a directory that `cfguard security init` makes.
// Who may write which topic is one table of roles; every role may read every cfguard topic.
// No Fast DDS here: the participant (services/dds) asks check_identity() for its files.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace cfguard::security {

/// What a process may publish. A topic is a DDS-Security topic expression (fnmatch).
struct Role {
    std::string_view name;
    std::span<const std::string_view> publish;
    std::string_view who;  // for --help and the docs
};

namespace detail {
inline constexpr std::array<std::string_view, 2> kGateway{"cfguard/telemetry/*",
                                                          "cfguard/override/ack"};
inline constexpr std::array<std::string_view, 3> kDetector{
    "cfguard/fault/event", "cfguard/health/*", "cfguard/service/heartbeat"};
inline constexpr std::array<std::string_view, 4> kArbiter{
    "cfguard/override/command", "cfguard/fault/event", "cfguard/fault/fleet",
    "cfguard/service/heartbeat"};
inline constexpr std::array<std::string_view, 1> kDashboard{"cfguard/operator/request"};
inline constexpr std::array<std::string_view, 5> kReplay{
    "cfguard/telemetry/*", "cfguard/fault/event", "cfguard/health/*", "cfguard/override/command",
    "cfguard/override/ack"};
}  // namespace detail

inline constexpr std::array<Role, 7> kRoles{{
    {"gateway", detail::kGateway, "cfguard-gateway: telemetry and acks"},
    {"detector", detail::kDetector,
     "cfguard-residual, -outage, -deck, -unbalance: fault events and health"},
    {"arbiter", detail::kArbiter,
     "cfguard-arbiter: overrides (the only role that may), its own and the fleet's faults"},
    {"dashboard", detail::kDashboard, "cfguard-dashboard: operator requests only"},
    {"recorder", {}, "cfguard-recorder: reads, writes nothing"},
    {"replay", detail::kReplay, "cfguard replay: what a recording holds (keep it off a live lab)"},
    {"tools", {}, "cfguard echo, watch, topics and the discovery server: read only"},
}};

/// The role of a lab service: by its program, and for `cfguard` by its subcommand.
const Role& role_of(std::string_view program, std::span<const std::string> args = {});

/// The identity a program takes when none is named: a service's short name (cfguard-gateway:
/// gateway), `replay` for cfguard-replay, `tools` for every other cfguard tool.
std::string default_identity(std::string_view service);

/// An identity's name: a directory of the security directory and the certificate's CN.
std::optional<std::string> check_identity_name(std::string_view name);

/// The signed documents' text (DDS-Security 1.1 XML).
std::string governance_xml();
std::string permissions_xml(std::string_view identity, const Role& role, std::int64_t not_before_s,
                            std::int64_t not_after_s);

struct Identity {
    std::string name;
    const Role* role;
};

struct InitOptions {
    std::string dir;
    std::vector<Identity> identities;
    int days = 365;          // validity of the certificates and permissions
    std::int64_t now_s = 0;  // Unix time the validity starts from
};

/// Creates the lab's CA (or reuses the one in `dir`), the signed governance, and per identity
/// a key, a certificate and signed permissions; an identity that exists is kept. Returns the
/// identities it made, or the error.
std::variant<std::vector<std::string>, std::string> init(const InitOptions& o);

/// The files a participant needs, checked: present, readable, the certificate signed by the
/// lab's CA, valid at `now_s`, its key its own, and the permissions granted to its subject.
struct IdentityFiles {
    std::string ca;
    std::string certificate;
    std::string private_key;
    std::string governance;
    std::string permissions;
    std::string role;  // from the permissions' grant
};
std::variant<IdentityFiles, std::string> check_identity(const std::string& dir,
                                                        const std::string& identity,
                                                        std::int64_t now_s);

}  // namespace cfguard::security
