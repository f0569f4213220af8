// SPDX-License-Identifier: Apache-2.0
#include "arbiter_node.hpp"
#include "runtime.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::svc::run_arbiter_node(argc, argv));
}
