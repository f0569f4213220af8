// SPDX-License-Identifier: Apache-2.0
#include "dashboard_node.hpp"
#include "runtime.hpp"

int main(int argc, char** argv) {
    return cfguard::svc::exit_code(cfguard::dash::run_dashboard_node(argc, argv));
}
