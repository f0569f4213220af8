// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "cfguard/dds/dds.hpp"

namespace CLI {
class App;
}

namespace cfguard::svc {

/// The DDS options of every program that joins the domain (services, the gateway, the tools):
/// --domain, --qos, --partition, --discovery-server.
void add_dds_options(CLI::App& app, dds::ParticipantOptions& o);

}  // namespace cfguard::svc
