// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::gateway::app {

/// `cfguard-gateway`: the vehicles' CRTP sessions on DDS. One VehicleBridge per --uri, stepped
/// by one Ticker; publishes each vehicle's telemetry (cfguard/telemetry/*), executes the
/// arbiter's overrides (cfguard/override/command) and publishes an ack for each
/// (cfguard/override/ack). Returns the exit code.
int run_gateway_node(int argc, char** argv);

}  // namespace cfguard::gateway::app
