// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::svc {

/// `cfguard-arbiter`: the ArbiterAdapter on its readers (faults, states, heartbeats), its
/// writers (overrides, detector_lost faults, its heartbeat) and its 10 ms timer (the warm-up,
/// the reception watch). Returns the exit code.
int run_arbiter_node(int argc, char** argv);

}  // namespace cfguard::svc
