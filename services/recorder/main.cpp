// SPDX-License-Identifier: Apache-2.0
#include "recorder_node.hpp"
#include "runtime.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::svc::run_recorder_node(argc, argv));
}
