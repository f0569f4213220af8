// SPDX-License-Identifier: Apache-2.0
#include "gateway_node.hpp"
#include "runtime.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::gateway::app::run_gateway_node(argc, argv));
}
