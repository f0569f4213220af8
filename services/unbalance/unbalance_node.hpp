// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::svc {

/// `cfguard-unbalance`: the UnbalanceAdapter on the IMU reader, its health, fault and heartbeat
/// writers. Returns the exit code.
int run_unbalance_node(int argc, char** argv);

}  // namespace cfguard::svc
