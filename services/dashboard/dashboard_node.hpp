// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::dash {

/// cfguard-dashboard: options, participant, readers of every topic a page shows, the operator
/// request writer and the web server, until SIGINT/SIGTERM or --duration.
int run_dashboard_node(int argc, char** argv);

}  // namespace cfguard::dash
