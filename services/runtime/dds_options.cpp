// SPDX-License-Identifier: Apache-2.0
#include "dds_options.hpp"

#include <CLI/CLI.hpp>

namespace cfguard::svc {

void add_dds_options(CLI::App& app, dds::ParticipantOptions& o) {
    app.add_option("--domain", o.domain, "DDS domain id (default $CFGUARD_DOMAIN or 0)")
        ->check(CLI::Range(0, 232));
    app.add_option("--qos", o.qos_file,
                   "QoS profile file (default $FASTRTPS_DEFAULT_PROFILES_FILE or "
                   "config/qos/cfguard.xml)");
    app.add_option("--partition", o.partitions, "DDS partition; repeatable");
    app.add_option("--discovery-server", o.discovery_servers,
                   "Discover through these Fast DDS discovery servers instead of multicast: "
                   "ADDR:PORT, several separated by ';' (the i-th has id i); default "
                   "$CFGUARD_DISCOVERY_SERVER, else simple discovery");
    app.add_option("--security", o.security_dir,
                   "DDS-Security: the directory cfguard security init made (default "
                   "$CFGUARD_SECURITY_DIR; without either, security is off)");
    app.add_option("--identity", o.identity,
                   "DDS-Security identity in that directory (default $CFGUARD_SECURITY_IDENTITY, "
                   "else this program's own: gateway, arbiter, ..., tools for the cfguard tools)");
}

}  // namespace cfguard::svc
