// SPDX-License-Identifier: Apache-2.0
// One detector service; CFGUARD_DETECTOR (set by CMake) says which.
#include "detector_node.hpp"
#include "runtime.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::svc::run_detector_node(
        cfguard::svc::DetectorService::CFGUARD_DETECTOR, argc, argv));
}
