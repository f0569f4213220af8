// SPDX-License-Identifier: Apache-2.0
#include "runtime.hpp"
#include "unbalance_node.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::svc::run_unbalance_node(argc, argv));
}
