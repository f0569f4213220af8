// SPDX-License-Identifier: Apache-2.0
#include "security_command.hpp"

#include <algorithm>
#include <array>
#include <ctime>
#include <ostream>

#include "lab_file.hpp"
#include "security.hpp"

namespace cfguard::svc {

namespace {

// Without a lab file: one identity per program, as the programs take them by default.
const std::vector<std::pair<std::string, std::string>> kDefaultIdentities{
    {"gateway", "cfguard-gateway"},     {"residual", "cfguard-residual"},
    {"outage", "cfguard-outage"},       {"deck", "cfguard-deck"},
    {"unbalance", "cfguard-unbalance"}, {"arbiter", "cfguard-arbiter"},
    {"recorder", "cfguard-recorder"},   {"dashboard", "cfguard-dashboard"}};

}  // namespace

int run_security_init(const SecurityInitOptions& o, std::ostream& out, std::ostream& err) {
    security::InitOptions init;
    init.dir = o.dir;
    init.days = o.days;
    init.now_s = static_cast<std::int64_t>(std::time(nullptr));
    if (o.lab.empty()) {
        for (const auto& [name, program] : kDefaultIdentities) {
            init.identities.push_back({name, &security::role_of(program)});
        }
        const std::array<std::string, 1> replay{"replay"};
        init.identities.push_back({"replay", &security::role_of("cfguard", replay)});
    } else {
        const auto parsed = load_lab(o.lab);
        if (const auto* e = std::get_if<std::string>(&parsed)) {
            err << "cfguard security init: " << *e << '\n';
            return 2;
        }
        for (const auto& s : std::get<LabConfig>(parsed).services) {
            init.identities.push_back({s.name, &security::role_of(s.program, s.args)});
        }
    }
    bool tools = false;
    for (const auto& id : init.identities) {
        tools = tools || id.name == "tools";
    }
    if (!tools) {  // cfguard echo, watch and topics on the lab's domain
        init.identities.push_back({"tools", &security::role_of("cfguard")});
    }
    const auto made = security::init(init);
    if (const auto* e = std::get_if<std::string>(&made)) {
        err << "cfguard security init: " << *e << '\n';
        return 1;
    }
    const auto& names = std::get<std::vector<std::string>>(made);
    out << "cfguard security init: " << o.dir << ": CA ca.pem (its key private/ca.key signs; keep "
        << "it off the lab's machines), governance.p7s, and per identity cert.pem, key.pem, "
        << "permissions.p7s, valid " << o.days << " days\n";
    for (const auto& id : init.identities) {
        const bool is_new = std::find(names.begin(), names.end(), id.name) != names.end();
        out << "  " << id.name << ": role " << id.role->name << " (" << id.role->who << ")"
            << (is_new ? "" : ", kept as it was") << '\n';
    }
    return 0;
}

}  // namespace cfguard::svc
