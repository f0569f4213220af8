// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "detector_adapter.hpp"

namespace cfguard::svc {

/// `cfguard-residual`, `cfguard-outage`, `cfguard-deck`: the DetectorAdapter on its readers
/// (state, innovations, decks, values), its fault and heartbeat writers and its timer (the
/// held samples, the reports). Returns the exit code.
int run_detector_node(DetectorService which, int argc, char** argv);

}  // namespace cfguard::svc
